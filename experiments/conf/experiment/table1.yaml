# The settings of Table 1 (the paper's delta and kappa; a 60 s limit on the 2-core CPU, 300 s in the paper).
# The acrobot's planning settings (candidates, selection, dominance radius, ROBUST's particles and
# noiseless candidates, ...) come from its preset, beliefjax/conf/planning/acrobot.yaml and
# by_algorithm/acrobot_robust.yaml, composed into this node (experiments/conf/table1.yaml); a key set
# here or on the command line (experiment.planner.dominance_radius=...,
# experiment.by_algorithm.robust.planner.particles=...) wins.
trials: 25
algorithms: [standard, robust]
time_limit: 60.0             # seconds per plan; the solved rate is also reported at each time mark
time_marks: [10, 30, 60]
rollouts: 50                 # per solved plan, in the true noisy acrobot
reach_radius: null           # rollouts reach the goal within this (null: the env's goal radius)
seed: 0                      # trial i plans with seed + i; start belief and rollouts from split(key(seed + i))
sst: true                    # add SST's column (beliefjax.peers.sst) when it and ompl are installed
progress: true
planner:                     # shared by both planners, on top of their presets and the system's
  delta: 0.8
  kappa: 0.7
  stop_at_first_solution: true
