# Planning on the 2D point system (Table 2 reads it too, experiments/conf/table2.yaml): K = 6 (node,
# action) pairs expanded per step, the fastest first solution on the 2-core CPU with the learned GP
# (docs/planner.md); delta 0.99 (the planner's default: it must separate the corridors' per-step
# success, 0.97 fails, 0.9975 passes); planning goal radius 0.08 (conf/planner/robust.yaml), rollouts
# reached within 0.1.
planner:
  batch: 6
reach_radius: 0.1
