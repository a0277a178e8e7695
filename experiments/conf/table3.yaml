# Table 3 of the paper (Sec. 6.2.1): STANDARD, MEAN-ONLY and ROBUST on the simulated adaptive hand,
# each plan rolled out in native MuJoCo.
#   python -m experiments.table3                                          # 6 goals x 2 runs x 3 planners, 60 s
#   python -m experiments.table3 experiment.runs_per_goal=1 experiment.time_limit=20 out=runs/table3_small
#   python -m experiments.table3 models.checkpoint=/path/bnn/model.msgpack \
#       models.classifier_checkpoint=/path/classifier/model.msgpack models.data=/path/hand_s0
defaults:
  - env: hand                                # beliefjax/conf/env
  - models: hand_bnn                         # experiments/conf/models
  - planner@planners.standard: standard      # beliefjax/conf/planner, one node per algorithm
  - planner@planners.mean_only: mean_only
  - planner@planners.robust: robust
  - planning@experiment: hand                # beliefjax/conf/planning: the hand's planner settings, radii,
                                             # rollouts and workspace, shared with python -m beliefjax.plan env=hand
  - experiment: table3                       # experiments/conf/experiment
  - _self_

# experiments/table3.py adds the package's configs (beliefjax/conf) to Hydra's search path.

out: runs/table3/hand_${models.kind}
