# ROBUST on env=acrobot_swingup: as on the acrobot (acrobot_robust.yaml).
defaults:
  - acrobot_robust@_here_
  - _self_
