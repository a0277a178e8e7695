<!--
  A two-finger, tendon-driven, underactuated adaptive hand in the spirit of the Yale OpenHand
  Model T42, manipulating a 19.2 mm cylinder in the horizontal plane (docs/hand.md).

  Frame: the hand plane is z = 0; x runs across the palm, y along the fingers (away from the palm);
  gravity is -z, normal to the plane, so friction alone holds the object.

  Every geom that collides is a capsule: MJX's JAX backend has capsule-capsule contacts (analytic,
  also in native MuJoCo), but no cylinder-box or cylinder-mesh ones, and its capsule-cylinder
  contact is an iterative SDF search. The object therefore collides as a capsule of the cylinder's
  radius standing on the plane: fingers (at z = 0) meet only its straight part, where a capsule and a
  cylinder have the same surface; the cylinder itself is a visual geom. Contacts are explicit pairs.
-->
<mujoco model="adaptive_hand">
  <compiler angle="radian" autolimits="true"/>

  <!-- warmstart off: a step then depends only on (qpos, qvel, ctrl), so MJX, native MuJoCo and
       mujoco.rollout's worker threads all compute the same step from the same state. -->
  <option timestep="0.002" integrator="implicitfast" solver="Newton" iterations="4" ls_iterations="10"
          tolerance="1e-6" gravity="0 0 -9.81" cone="elliptic" impratio="10">
    <flag warmstart="disable"/>
  </option>

  <visual>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="2048"/>
    <headlight ambient="0.25 0.25 0.25" diffuse="0.35 0.35 0.35" specular="0.05 0.05 0.05"/>
  </visual>

  <default>
    <geom contype="0" conaffinity="0"/>
    <!-- Finger joints: compliant, with light damping and the reflected inertia of the tendon drive
         (armature) so that a settling period of 0.1 s is quasi-static. -->
    <joint armature="1e-4" damping="0.02"/>
    <!-- High-friction pads (1.16); stiff contacts (5 ms) so that the grip does not creep. -->
    <pair condim="3" friction="1.16 1.16 0.005 0.0001 0.0001" solref="0.005 1" solimp="0.99 0.999 0.001"/>
    <default class="visual">
      <geom group="1" density="0"/>
      <default class="pad">
        <geom type="box" rgba="0.08 0.08 0.08 1"/>
      </default>
    </default>
    <default class="link">
      <geom type="capsule" size="0.008" rgba="0.85 0.55 0.2 1"/>
    </default>
  </default>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.85 0.88 0.92" rgb2="0.35 0.4 0.48" width="256"
             height="256"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.62 0.64 0.68" rgb2="0.52 0.54 0.58" width="256"
             height="256"/>
    <material name="grid" texture="grid" texrepeat="8 8"/>
  </asset>

  <worldbody>
    <light pos="0.1 0.0 0.5" dir="-0.2 0.12 -1" diffuse="0.55 0.55 0.55" specular="0.1 0.1 0.1"/>
    <light pos="-0.3 0.3 0.4" dir="0.5 -0.4 -0.6" diffuse="0.2 0.2 0.2" specular="0 0 0" castshadow="false"/>
    <!-- a backdrop below the hand plane, for pictures only (no contacts) -->
    <geom name="backdrop" class="visual" type="plane" size="0.2 0.2 0.01" pos="0 0.06 -0.08" material="grid"/>
    <camera name="top" pos="0 0.055 0.24" xyaxes="1 0 0 0 1 0"/>
    <camera name="oblique" pos="0.13 0.23 0.13" mode="targetbody" target="object"/>

    <!-- palm: the capsule's surface is the line y = 0 between the finger bases -->
    <geom name="palm" type="capsule" fromto="-0.045 -0.01 0 0.045 -0.01 0" size="0.01" rgba="0.3 0.3 0.35 1"/>
    <geom name="base" class="visual" type="box" pos="0 -0.035 0" size="0.05 0.02 0.016" rgba="0.25 0.25 0.3 1"/>

    <!-- Fingers: hinge axes chosen so that positive angles flex towards the object. Springs rest at
         the open pose (0); the proximal joint may be pushed open past it by the object. -->
    <body name="l_prox" pos="-0.026 0 0">
      <joint name="l_prox" type="hinge" axis="0 0 -1" stiffness="0.07" range="-0.6 1.8"/>
      <geom name="l_prox" class="link" fromto="0 0 0 0 0.0626 0" mass="0.01"/>
      <geom class="pad" pos="0.0075 0.031 0" size="0.001 0.024 0.006"/>
      <body name="l_dist" pos="0 0.0626 0">
        <joint name="l_dist" type="hinge" axis="0 0 -1" stiffness="0.14" range="0 1.8"/>
        <geom name="l_dist" class="link" fromto="0 0 0 0 0.048 0" mass="0.008"/>
        <geom class="pad" pos="0.0075 0.025 0" size="0.001 0.02 0.006"/>
      </body>
    </body>
    <body name="r_prox" pos="0.026 0 0">
      <joint name="r_prox" type="hinge" axis="0 0 1" stiffness="0.07" range="-0.6 1.8"/>
      <geom name="r_prox" class="link" fromto="0 0 0 0 0.0626 0" mass="0.01"/>
      <geom class="pad" pos="-0.0075 0.031 0" size="0.001 0.024 0.006"/>
      <body name="r_dist" pos="0 0.0626 0">
        <joint name="r_dist" type="hinge" axis="0 0 1" stiffness="0.14" range="0 1.8"/>
        <geom name="r_dist" class="link" fromto="0 0 0 0 0.048 0" mass="0.008"/>
        <geom class="pad" pos="-0.0075 0.025 0" size="0.001 0.02 0.006"/>
      </body>
    </body>

    <!-- The object: planar slides, a spin about its axis, and a slide out of the plane along which it
         falls when the grip is lost. The ranges only bound where a dropped object can go. -->
    <body name="object" pos="0 0.085 0">
      <joint name="obj_x" type="slide" axis="1 0 0" damping="0.02" armature="0" range="-0.08 0.08"/>
      <joint name="obj_y" type="slide" axis="0 1 0" damping="0.02" armature="0" range="-0.085 0.08"/>
      <joint name="obj_z" type="slide" axis="0 0 1" damping="0.02" armature="0" range="-0.05 0.05"/>
      <joint name="obj_spin" type="hinge" axis="0 0 1" damping="1e-5" armature="1e-6"/>
      <geom name="object" type="capsule" size="0.0096 0.02" mass="0.02" group="3" rgba="0.2 0.4 0.8 0.3"/>
      <geom name="object_visual" class="visual" type="cylinder" size="0.0096 0.025" rgba="0.2 0.45 0.85 1"/>
      <geom name="object_mark" class="visual" type="box" pos="0.005 0 0.0251" size="0.004 0.001 0.0002"
            rgba="1 1 1 1"/>
    </body>
  </worldbody>

  <contact>
    <pair geom1="object" geom2="l_prox"/>
    <pair geom1="object" geom2="l_dist"/>
    <pair geom1="object" geom2="r_prox"/>
    <pair geom1="object" geom2="r_dist"/>
    <pair geom1="object" geom2="palm"/>
    <pair geom1="l_dist" geom2="r_dist"/>
  </contact>

  <!-- One tendon per finger over both joints, moment arms 1 : 0.5 (relative to the servo spool, so a
       tendon's length is in radians of servo angle). -->
  <tendon>
    <fixed name="l_tendon">
      <joint joint="l_prox" coef="1"/>
      <joint joint="l_dist" coef="0.5"/>
    </fixed>
    <fixed name="r_tendon">
      <joint joint="r_prox" coef="1"/>
      <joint joint="r_dist" coef="0.5"/>
    </fixed>
  </tendon>

  <actuator>
    <!-- The servo pulls its tendon through an elastic element: force kp * (servo angle - tendon length),
         never pushing (a slack tendon carries nothing), saturating at the servo's torque. -->
    <position name="l_servo" tendon="l_tendon" kp="0.5" ctrlrange="0 1.5" forcerange="0 0.5"/>
    <position name="r_servo" tendon="r_tendon" kp="0.5" ctrlrange="0 1.5" forcerange="0 0.5"/>
    <!-- Holds the object up (ctrl = its weight, N) while the fingers close on it; 0 afterwards. -->
    <motor name="support" joint="obj_z" gear="1" ctrlrange="0 1"/>
  </actuator>

  <sensor>
    <actuatorfrc name="l_load" actuator="l_servo"/>
    <actuatorfrc name="r_load" actuator="r_servo"/>
  </sensor>
</mujoco>
