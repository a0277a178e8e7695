# The settings of Table 1 (the paper's delta and kappa; a 60 s limit on the 2-core CPU, 300 s in the paper).
trials: 25
algorithms: [standard, robust]
time_limit: 60.0             # seconds per plan; the solved rate is also reported at each time mark
time_marks: [10, 30, 60]
rollouts: 50                 # per solved plan, in the true noisy acrobot
reach_radius: null           # rollouts reach the goal within this (null: the env's goal radius)
seed: 0                      # trial i plans with seed + i; start belief and rollouts from split(key(seed + i))
sst: true                    # add SST's column (beliefjax.peers.sst) when it and ompl are installed
progress: true
planner:                     # shared by both planners, on top of their presets (docs/acrobot.md, "Table 1")
  delta: 0.8
  kappa: 0.7
  goal_radius: null          # the env's goal radius
  num_candidates: 8
  selection_uniform: 1.0     # uniform node selection (the cost + h softmax explored less, docs/acrobot.md) ...
  selection_voronoi: 1.0     # ... but every slot takes the node nearest a random state (RRT's Voronoi bias)
  dominance_radius: 0.3
  batch: 8
  stop_at_first_solution: true
env_by_algorithm:            # per-algorithm env overrides (the same system; the env's candidate sampler)
  robust:
    noiseless_candidate_fraction: 1.0   # ROBUST's candidate torques within the noiseless |u| <= 2 N m
    quadrature_points: 1     # exact for those torques (p_s is one simulated step's 0/1): 8 points did 8x the work
models_by_algorithm:         # per-algorithm overrides of the models node
  robust:
    num_moment_samples: 1    # a noiseless torque's draws are all equal: one gives the same predictive mean
planner_by_algorithm:        # per-algorithm overrides
  robust:
    particles: 50            # and 8 particles behind the candidate filter: 2.5x cheaper expansions (docs/acrobot.md)
    filter_particles: 8
