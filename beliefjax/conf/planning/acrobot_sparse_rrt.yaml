# Planning preset of env=acrobot_sparse_rrt: the acrobot's (acrobot.yaml) with sampled control
# durations and env=acrobot's goal: the angle-wrapped state ball of radius 2 around the upright at rest
# (goal_metric "state"; it admits the arm near horizontal); env=acrobot_swingup plans to the reference
# code's tip goal, which no planner here solves within 60 s yet (docs/acrobot.md).
defaults:
  - acrobot@_here_
  - _self_
env:
  max_action_steps: 5
  goal_metric: state
  goal_radius: 2.0
