# python -m beliefjax.plan [env=...] [planner=robust|mean_only|standard] [planner.<field>=...] ...
defaults:
  - env: point2d
  - planner: robust
  - _self_
transition: analytic        # a transition-model checkpoint (python -m beliefjax.train), or analytic
validity: analytic          # a classifier checkpoint, or analytic (the env's true per-step success)
neighbor_mode: mean         # for a local GP: neighbours at the belief mean (the authors' shortcut) or per particle
rollouts: 100
reach_radius: 0.1
out: null                   # a JSON file for the statistics, path and config
progress: true
