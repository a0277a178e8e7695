# Planning preset of env=acrobot_swingup: the acrobot's (acrobot.yaml).
defaults:
  - acrobot@_here_
  - _self_
