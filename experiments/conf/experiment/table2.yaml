# The settings of Table 2 (from the paper and the authors' code).
trials: 25
algorithms: [standard, mean_only, robust]
time_limit: 60.0             # seconds per plan; the solved rate is also reported at each time mark
time_marks: [10, 60]
rollouts: 25                 # per plan
                             # reach_radius (0.1) and planner (K, delta): the planning preset of the env
seed: 0                      # trial i plans with seed + i and rolls out with a key folded from it
progress: true
