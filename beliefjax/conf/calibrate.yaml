# python -m beliefjax.calibrate data=<dataset> out=<directory>      (beliefjax/calibrate.py; docs/hand.md,
# "Calibration"). The authors' Gazebo executions: data=their set14_nn, holdout=their set21_nn (imported with
# beliefjax.importer), env.lam=0.00015 (their servo step), recorded_load=command load_scale=200.
defaults:
  - env: hand
  - _self_
data: ???               # the executions fitted: a dataset of the importer's format (python -m beliefjax.importer)
holdout: null           # a held-out dataset, replayed with the hand as it is and as calibrated
out: ???
free: [distal_ratio, prox_stiffness, dist_stiffness, prox_rest, dist_rest, finger_damping, friction,
       contact_timeconst, spin_damping, tendon_stiffness, servo_gain]   # see beliefjax.calibrate.PARAMETERS
bounds: {}              # name: [low, high] in SI units (default: PARAMETERS' box); +bounds.friction=[1,2]
start: {}               # name: SI start value (default: the hand's); +start.friction=1.3
recorded_load: tension  # tension: the env's load x load_scale | command: load_scale x the servo command (theirs)
load_scale: 1.0         # recorded load units per N m (tension) or per unit command (command; theirs 200)
load_weight: 1.0        # residual weight of one recorded load unit against 1 mm (tension mode only)
clip_mm: 20.0           # soft clip of a sample's position error, mm
executions: 24          # executions fitted, drawn with seed (0: all)
max_steps: 100          # replay horizon per execution, actions
seed: 0
rounds: 2               # grasp matching + fit, repeated with the grasps re-matched
max_iters: 15           # Gauss-Newton iterations a round
fd_step: 0.001          # finite-difference step of the unit-scaled variables
match_tol_mm: 0.5       # a first state no grasp reaches within this (mm; loads x 0.01 N m) is refused
match_iters: 12
threads: 0              # rollout threads (0: one per core)
report: true            # sysid's HTML report (out/sysid/report.html)
progress: true
