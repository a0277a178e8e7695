# Planning preset of the book acrobot (env=acrobot_book): the acrobot's (acrobot.yaml) with sampled
# control durations (with one 0.2 s step every child of the root was dominated; docs/acrobot.md).
defaults:
  - acrobot@_here_
  - _self_
env:
  max_action_steps: 5
