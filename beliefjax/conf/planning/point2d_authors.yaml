# Planning on point2d_authors (per-step success 0.8 / 0.99): point2d's preset with delta 0.95, as the
# authors ran it (0.8 fails, 0.99 passes).
defaults:
  - point2d@_here_
  - _self_
planner:
  delta: 0.95
