# Planning preset of env=acrobot_sparse_rrt: the acrobot's (acrobot.yaml), plus what makes these
# constants plannable, as env=acrobot has it: sampled control durations and Table 1's goal.
defaults:
  - acrobot@_here_
  - _self_
env:
  max_action_steps: 5
  goal_radius: 2.0
