# Table 1 of the paper (Sec. 6.1.1): STANDARD and ROBUST on the noisy acrobot.
#   python experiments/table1.py                                 # the true (analytic) model, 25 trials
#   python experiments/table1.py models=acrobot_bnn              # MC-dropout BNN + failure classifier
#   python experiments/table1.py experiment=table1_smoke         # seconds: the whole pipeline
# The system is env=acrobot (beliefjax/conf/env/acrobot.yaml: the sparse_rrt constants, sampled control
# durations, the goal). Its planning settings are the preset the plan CLI reads too
# (beliefjax/conf/planning/<env>.yaml, by_algorithm/<env>_<algorithm>.yaml), placed at experiment. and
# experiment.by_algorithm.<algorithm>. (planner, env, num_moment_samples); the experiment file and the
# command line win over them.
defaults:
  - env: acrobot                             # beliefjax/conf/env
  - models: analytic                         # experiments/conf/models: transition model + classifier
  - planner@planners.standard: standard      # beliefjax/conf/planner, one node per algorithm
  - planner@planners.robust: robust
  - planning@experiment: ${env}              # beliefjax/conf/planning: the system's preset
  - optional planning/by_algorithm@experiment.by_algorithm.standard: ${env}_standard
  - optional planning/by_algorithm@experiment.by_algorithm.robust: ${env}_robust
  - experiment: table1                       # experiments/conf/experiment
  - _self_

# experiments/table1.py adds the package's configs (beliefjax/conf) to Hydra's search path.
out: runs/table1/${env.name}_${env.goal_metric}_${models.kind}   # env=acrobot_swingup: the tip goal
