<!--
  A two-finger, tendon-driven, underactuated adaptive hand after the authors' Gazebo Model T42
  (avishais/gazebo_adaptive_hand_simulator: urdf/hand_T42.xacro, param/gripper.yaml, src/hand_node.py),
  manipulating a cylinder in the plane of the fingers (docs/hand.md).

  Frame: the authors' hand frame (their object_state_publisher): the origin is the hand's base link,
  x runs across the fingers, y away from the palm; the proximal joints sit 16.5 mm in front of the
  origin at x = -26 and +26 mm. The hand plane is z = 0; gravity is -z, normal to the plane, so only
  friction holds the object and a drop is the object falling out of the plane, as in their setup.

  Fingers: as in their URDF, a proximal joint at 0 rad points its finger sideways, away from the other
  finger, and flexion (0 to 3 rad) swings it forward and then inwards; the distal joint flexes 0 to
  1.57 rad. Springs rest at 0, so a grasp always works against them. Every geom that collides is a
  capsule (MJX's JAX backend has analytic capsule-capsule contacts and no cylinder-mesh ones); the
  links are capsules of the fingers' thickness (about 20 mm in their meshes) lying in the plane, the
  object a capsule of the cylinder's radius standing on the plane. Contacts are explicit pairs.

  Scale: the authors' numbers in Gazebo units times 0.1 (springs 7 and 14 -> 0.7 and 1.4 N m/rad,
  tendon force 200 x command -> 20 N m x command); ratios as theirs. The hand env sets the
  object's radius (HandConfig.object_radius) and the distal moment arm of the tendons
  (HandConfig.distal_tendon_ratio, default 0.7 as here; theirs 0.5) after loading.
-->
<!--
  Variant: pads (HandConfig.model_file = "adaptive_hand_pads.xml"; docs/hand.md, "Why the centre is shallow").
  Each distal link is two parallel capsules of radius 6 mm, 4 mm either side of the link's line, instead of
  one of radius 10 mm: the same 20 mm thickness and 48 mm to the tip, but a flat-ended tip whose two caps both
  touch an object pressed against it, so a squeeze meets a contact patch instead of a point on a round tip.
-->
<mujoco model="adaptive_hand_t42_pads">
  <compiler angle="radian" autolimits="true"/>

  <!-- Newton converges within 8 iterations (tolerance 1e-8; median 2, 99.9 % within 6) over grasps,
       random-action episodes and drops (experiments/hand/solver_convergence.py); 12 leaves a margin. warmstart off: a step depends only on (qpos, qvel, ctrl), so MJX, native MuJoCo and
       mujoco.rollout's worker threads compute the same step from the same state. -->
  <option timestep="0.002" integrator="implicitfast" solver="Newton" iterations="12" ls_iterations="20"
          tolerance="1e-8" gravity="0 0 -9.81" cone="elliptic" impratio="10">
    <flag warmstart="disable"/>
  </option>

  <visual>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="2048"/>
    <headlight ambient="0.25 0.25 0.25" diffuse="0.35 0.35 0.35" specular="0.05 0.05 0.05"/>
  </visual>

  <default>
    <geom contype="0" conaffinity="0"/>
    <!-- Their joint damping is 7 (+6 while moving) against springs 7 and 14: a 1 s time constant. We
         keep their spring ratio and make the hand ten times faster (damping 0.07 on springs 0.7), so an
         action settles in 0.1 s; the held positions are equilibria and do not depend on damping. Stiff
         limits, as the contacts, so that a strong squeeze cannot push a joint far past its range. -->
    <joint armature="1e-4" damping="0.07" solreflimit="0.004 1" solimplimit="0.99 0.999 0.001"/>
    <!-- Rubber pads, friction 1.16 as theirs; stiff contacts (4 ms). -->
    <pair condim="3" friction="1.16 1.16 0.005 0.0001 0.0001" solref="0.004 1" solimp="0.99 0.999 0.001"/>
    <default class="visual">
      <geom group="1" density="0"/>
    </default>
    <default class="link">
      <geom type="capsule" size="0.010" rgba="0.16 0.16 0.16 1"/>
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
    <geom name="backdrop" class="visual" type="plane" size="0.25 0.25 0.01" pos="0 0.08 -0.1" material="grid"/>
    <camera name="top" pos="0 0.08 0.36" xyaxes="1 0 0 0 1 0"/>
    <camera name="oblique" pos="0.16 0.3 0.16" mode="targetbody" target="object"/>

    <!-- palm: the capsule's surface is the line y = 0 (the base link's face); their base has no collision
         mesh, and the object never comes near it -->
    <geom name="palm" type="capsule" fromto="-0.04 -0.01 0 0.04 -0.01 0" size="0.01" rgba="0.25 0.25 0.3 1"/>
    <geom name="base" class="visual" type="box" pos="0 -0.03 0" size="0.05 0.02 0.016" rgba="0.1 0.1 0.1 1"/>

    <!-- Fingers: proximal 62.55 mm, distal 48 mm to its rounded tip; link mass 0.1 kg as theirs. -->
    <body name="l_prox" pos="-0.026 0.0165 0">
      <joint name="l_prox" type="hinge" axis="0 0 -1" stiffness="0.7" range="0 3.0"/>
      <geom name="l_prox" class="link" fromto="0 0 0 -0.06255 0 0" mass="0.1"/>
      <body name="l_dist" pos="-0.06255 0 0">
        <joint name="l_dist" type="hinge" axis="0 0 -1" stiffness="1.4" range="0 1.57"/>
        <geom name="l_dist" class="link" fromto="0 -0.004 0 -0.042 -0.004 0" size="0.006" mass="0.05" rgba="0.11 0.23 0.63 1"/>
        <geom name="l_dist_b" class="link" fromto="0 0.004 0 -0.042 0.004 0" size="0.006" mass="0.05" rgba="0.11 0.23 0.63 1"/>
      </body>
    </body>
    <body name="r_prox" pos="0.026 0.0165 0">
      <joint name="r_prox" type="hinge" axis="0 0 1" stiffness="0.7" range="0 3.0"/>
      <geom name="r_prox" class="link" fromto="0 0 0 0.06255 0 0" mass="0.1"/>
      <body name="r_dist" pos="0.06255 0 0">
        <joint name="r_dist" type="hinge" axis="0 0 1" stiffness="1.4" range="0 1.57"/>
        <geom name="r_dist" class="link" fromto="0 -0.004 0 0.042 -0.004 0" size="0.006" mass="0.05" rgba="0.11 0.23 0.63 1"/>
        <geom name="r_dist_b" class="link" fromto="0 0.004 0 0.042 0.004 0" size="0.006" mass="0.05" rgba="0.11 0.23 0.63 1"/>
      </body>
    </body>

    <!-- The object (their cylinder: radius 18 mm, 90 mm long, 0.1 kg), placed where their world
         reset puts it, 118 mm in front of the origin. Planar slides, a spin about its axis, and a
         slide out of the plane along which it falls when the grip is lost. The spin is damped
         (0.1 N m s/rad; their cylinder resists spinning with an inertia of 0.1 kg m^2, 6,000 times
         a solid one's; nothing observes the spin): a fast, hard squeeze drives the distal joints
         to their limit around the object, and with the spin nearly free (1e-3) a 1e-7 m offset of
         the object grew to 6e-3 (peak 0.5) in qpos, 7.5e-5 with the damping. The open-loop arc
         stays within 0.5 mm; the sparse roll-ins of the object between the fingers go (docs/hand.md). -->
    <body name="object" pos="0 0.118 0">
      <joint name="obj_x" type="slide" axis="1 0 0" damping="0.02" armature="0" range="-0.2 0.2"/>
      <joint name="obj_y" type="slide" axis="0 1 0" damping="0.02" armature="0" range="-0.2 0.12"/>
      <joint name="obj_z" type="slide" axis="0 0 1" damping="0.02" armature="0" range="-0.15 0.05"/>
      <joint name="obj_spin" type="hinge" axis="0 0 1" damping="0.1" armature="1e-5"/>
      <geom name="object" type="capsule" size="0.018 0.027" mass="0.1" group="3" rgba="0.2 0.4 0.8 0.3"/>
      <geom name="object_visual" class="visual" type="cylinder" size="0.018 0.045" rgba="0.2 0.6 0.3 1"/>
      <geom name="object_mark" class="visual" type="box" pos="0.009 0 0.0451" size="0.007 0.0015 0.0002"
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
    <pair geom1="l_prox" geom2="r_prox"/>
    <pair geom1="l_dist" geom2="r_prox"/>
    <pair geom1="l_prox" geom2="r_dist"/>
    <pair geom1="object" geom2="l_dist_b"/>
    <pair geom1="object" geom2="r_dist_b"/>
    <pair geom1="l_dist_b" geom2="r_dist"/>
    <pair geom1="l_dist" geom2="r_dist_b"/>
    <pair geom1="l_dist_b" geom2="r_dist_b"/>
    <pair geom1="l_dist_b" geom2="r_prox"/>
    <pair geom1="l_prox" geom2="r_dist_b"/>
  </contact>

  <!-- One tendon per finger over both joints, moment arms 1 : 0.7 (their force distribution is 1 : 0.5;
       0.7 gives their arch's depth, docs/hand.md). -->
  <tendon>
    <fixed name="l_tendon">
      <joint joint="l_prox" coef="1"/>
      <joint joint="l_dist" coef="0.7"/>
    </fixed>
    <fixed name="r_tendon">
      <joint joint="r_prox" coef="1"/>
      <joint joint="r_dist" coef="0.7"/>
    </fixed>
  </tendon>

  <actuator>
    <!-- The servo command c in [0, 1] as theirs: they apply a tendon force 200 c (their max 200). Ours
         pulls with 20 c N m through a slightly elastic tendon, force 20 c - 0.07 (tendon length, rad),
         never pushing; the load we measure (actuatorfrc) is that tension, not the command. -->
    <general name="l_servo" tendon="l_tendon" gainprm="20" biastype="affine" biasprm="0 -0.07 0" ctrlrange="0 1"
             forcerange="0 20"/>
    <general name="r_servo" tendon="r_tendon" gainprm="20" biastype="affine" biasprm="0 -0.07 0" ctrlrange="0 1"
             forcerange="0 20"/>
    <!-- Holds the object up (ctrl = its weight, N) while the fingers close on it; 0 afterwards. -->
    <motor name="support" joint="obj_z" gear="1" ctrlrange="0 2"/>
  </actuator>

  <sensor>
    <actuatorfrc name="l_load" actuator="l_servo"/>
    <actuatorfrc name="r_load" actuator="r_servo"/>
  </sensor>
</mujoco>
