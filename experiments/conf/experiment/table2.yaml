# The settings of Table 2 (from the paper and the authors' code).
trials: 25
algorithms: [standard, mean_only, robust]
time_limit: 60.0             # seconds per plan; the solved rate is also reported at each time mark
time_marks: [10, 60]
rollouts: 25                 # per plan
reach_radius: 0.1            # rollouts reach the goal within 0.1; planning uses planners.*.goal_radius (0.08)
delta_by_env:                # delta of every planner, by env (it must separate the corridors' per-step success)
  point2d: 0.99              # 0.97 fails, 0.9975 passes
  point2d_authors: 0.95      # as the authors ran it: 0.8 fails, 0.99 passes
seed: 0                      # trial i plans with seed + i and rolls out with a key folded from it
progress: true
