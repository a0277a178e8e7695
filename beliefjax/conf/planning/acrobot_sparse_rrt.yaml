# Planning preset of env=acrobot_sparse_rrt: the acrobot's (acrobot.yaml) with sampled control
# durations, and the loose goal Table 1 used before the reference goal test: the angle-wrapped state ball
# of radius 2 around the upright at rest (goal_metric "state"; it admits the arm near horizontal). ROBUST
# solves it within seconds; env=acrobot (Table 1's system) plans to the reference code's tip goal instead,
# which no planner here solves within 60 s yet (docs/acrobot.md).
defaults:
  - acrobot@_here_
  - _self_
env:
  max_action_steps: 5
  goal_metric: state
  goal_radius: 2.0
