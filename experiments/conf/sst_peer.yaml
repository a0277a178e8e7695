# OMPL's SST on the acrobot (beliefjax.peers.sst): noiseless planning with the env's own dynamics,
# validity and goal; every solved plan rolled out in the noisy env. Needs the peers extra.
#   python -m experiments.acrobot.sst_peer                                  # Table 1's acrobot and goal, 25 seeds, 60 s
#   python -m experiments.acrobot.sst_peer env=acrobot_book trials=25 time_limit=10 out=runs/sst_peer/book_10s
#   python -m experiments.acrobot.sst_peer env=acrobot_sparse_rrt
defaults:
  - env: acrobot_swingup       # beliefjax/conf/env: Table 1's system and goal (acrobot: the state ball; acrobot_book)
  - _self_

env:
  max_action_steps: 1          # SST samples its own control durations (sst.*_control_steps) of one-step actions

sst:                           # beliefjax.peers.sst.SSTConfig (these are its defaults)
  goal_bias: 0.05
  selection_radius: 0.2
  pruning_radius: 0.1
  min_control_steps: 1         # control durations in env actions (0.2 s each on the book acrobot)
  max_control_steps: 5
  velocity_weight: 0.25
  stop_at_first_solution: false
  clock: wall                  # or process: CPU time, steadier on a shared machine

trials: 25                     # trial i plans with seed + i and rolls out with split(key(seed + i))[1]
seed: 0
time_limit: 60.0               # seconds per plan, on sst.clock
time_marks: [10, 30, 60]       # the solved rate is also reported at each
rollouts: 25                   # per solved plan, in the noisy env
out: runs/sst_peer/${env.name}_${env.goal_metric}
