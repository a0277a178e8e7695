# Table 2 of the paper (Sec. 6.1.2): STANDARD, MEAN-ONLY and ROBUST on the 2D point system.
#   python -m experiments.table2                                   # env=point2d, local GP, 25 trials
#   python -m experiments.table2 env=point2d_authors experiment.trials=5 experiment.time_limit=30
#   python -m experiments.table2 models=analytic                   # the true model (a reference)
defaults:
  - env: point2d                             # beliefjax/conf/env
  - models: gp                               # experiments/conf/models: transition model + classifier
  - planner@planners.standard: standard      # beliefjax/conf/planner, one node per algorithm
  - planner@planners.mean_only: mean_only
  - planner@planners.robust: robust
  - planning@experiment: ${env}              # beliefjax/conf/planning: the system's preset (K, delta, reach)
  - experiment: table2                       # experiments/conf/experiment
  - _self_

# experiments/table2.py adds the package's configs (beliefjax/conf) to Hydra's search path.

out: runs/table2/${env.name}_${models.kind}

# K (PlannerConfig.batch, 6) and delta (0.99; point2d_authors 0.95) of every planner: the system's
# planning preset, placed at experiment.planner (experiment.planner.batch=1 runs Alg. 2 as written).
