# Closed-loop replanning (beliefjax.closed_loop): plan, execute `loop.execute` actions in the true system,
# update the belief from noisy observations with a particle filter, replan; against the same first plan
# executed open loop from the same true start with the same system noise (paired runs).
#   python -m experiments.closed_loop                                  # point2d, the true model, ROBUST
#   python -m experiments.closed_loop models=gp models.checkpoint=runs/models/gp/model.msgpack \
#       models.classifier_checkpoint=runs/models/classifier/model.msgpack
defaults:
  - env: point2d                             # beliefjax/conf/env
  - models: analytic                         # experiments/conf/models (as Table 2's)
  - planner@planner: robust                  # beliefjax/conf/planner
  - _self_

out: runs/closed_loop/${env.name}_${models.kind}_${planner.algorithm}
planner: {batch: 6}
runs: 20                     # paired runs (closed and open loop from the same start and noise)
seed: 0                      # run i uses key(seed + i)
time_limit: 10.0             # seconds for the first plan (the open-loop plan)
reach_radius: 0.1            # the true state must enter this ball around the goal
loop:                        # beliefjax.closed_loop.ClosedLoopConfig
  execute: 5                 # actions executed between plans
  max_steps: 150
  observation_sd: 0.01       # env units (point2d: the map is [0, 1]^2)
  replan_time_limit: 2.0     # seconds for every later plan
progress: true
