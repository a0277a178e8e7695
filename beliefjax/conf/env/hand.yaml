# The underactuated adaptive hand (MuJoCo/MJX), docs/hand.md explains the values.
#   python -m beliefjax.collect env=hand backend=native transitions=50000 seed=0 out=data/hand
name: hand
model_file: adaptive_hand.xml   # in models/, or a path
lam: 0.02                       # servo step of one action, rad
servo_noise: 0.002              # std of each servo's executed step, rad
substeps: 50                    # physics steps an action settles for (x 2 ms = 0.1 s)
grasp_target: 0.25              # servo angle the grasp closes to, rad
grasp_target_std: 0.01          # per-servo spread of that target, rad
close_steps: 150                # grasp: servo ramp
settle_steps: 100               # grasp: settling with the object supported
release_steps: 100              # grasp: settling after the support lets go
start_mean: [0.0, 85.0]         # where the object is placed for a grasp, mm
start_jitter: [2.0, 2.0]        # uniform offset half-widths, mm
load_max: 0.25                  # a servo overloads above this load, N m
drop_depth: 5.0                 # dropped: this far below the plane, mm
plane_low: [-50.0, 0.0]         # dropped: outside this in-plane box, mm
plane_high: [50.0, 130.0]
# b_0 fitted to 2,000 grasps (python experiments/hand/fit_belief.py)
b0_mean: [0.00711734, 84.3576, 0.0638668, 0.0638528]
b0_cov:
  - [0.254472, -0.0080143, 0.000226693, -0.000271658]
  - [-0.0080143, 1.39443, 0.00149685, 0.00151279]
  - [0.000226693, 0.00149685, 1.15721e-05, 1.11284e-05]
  - [-0.000271658, 0.00151279, 1.11284e-05, 1.16611e-05]
goal_center: [20.0, 80.0]       # mm, inside the workspace (docs/hand_workspace.png)
goal_radius: 2.0                # mm
native_threads: 0               # native backend threads; 0: one per available core
