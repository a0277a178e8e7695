# A quick pass over the whole pipeline (minutes on a 2-core CPU).
trials: 2
algorithms: [standard, mean_only, robust]
time_limit: 20.0
time_marks: [10, 20]
rollouts: 25
reach_radius: 0.1
delta_by_env:
  point2d: 0.99
  point2d_authors: 0.95
seed: 0
progress: true
