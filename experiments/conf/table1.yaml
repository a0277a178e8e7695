# Table 1 of the paper (Sec. 6.1.1): STANDARD and ROBUST on the noisy acrobot.
#   python experiments/table1.py                                 # the true (analytic) model, 25 trials
#   python experiments/table1.py models=acrobot_bnn              # MC-dropout BNN + failure classifier
#   python experiments/table1.py experiment=table1_smoke         # seconds: the whole pipeline
#   python experiments/table1.py env=acrobot                     # the state ball of radius 2 instead
# The system is env=acrobot_swingup (beliefjax/conf/env/acrobot_swingup.yaml): env=acrobot's system (the
# sparse_rrt constants, sampled control durations) with the reference code's goal test, the tip within 0.1
# link lengths of upright (goal_metric tip, radius 2; issue 27). env=acrobot: the same system with the
# angle-wrapped state ball of radius 2, which admits the arm near horizontal. Its planning settings are
# the preset the plan CLI reads too (beliefjax/conf/planning/<env>.yaml, by_algorithm/<env>_<algorithm>.yaml;
# acrobot_swingup's are acrobot's), placed at experiment. and
# experiment.by_algorithm.<algorithm>. (planner, env, num_moment_samples); the experiment file and the
# command line win over them.
defaults:
  - env: acrobot_swingup                     # beliefjax/conf/env (env=acrobot: the state ball)
  - models: analytic                         # experiments/conf/models: transition model + classifier
  - planner@planners.standard: standard      # beliefjax/conf/planner, one node per algorithm
  - planner@planners.robust: robust
  - planning@experiment: ${env}              # beliefjax/conf/planning: the system's preset
  - optional planning/by_algorithm@experiment.by_algorithm.standard: ${env}_standard
  - optional planning/by_algorithm@experiment.by_algorithm.robust: ${env}_robust
  - experiment: table1                       # experiments/conf/experiment
  - _self_

# experiments/table1.py adds the package's configs (beliefjax/conf) to Hydra's search path.
out: runs/table1/${env.name}_${env.goal_metric}_${models.kind}   # acrobot_tip_analytic; env=acrobot: acrobot_state_analytic
