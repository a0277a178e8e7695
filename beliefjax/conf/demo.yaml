# python -m beliefjax.demo [field=value ...]: collect, train, plan, roll out, table and figure (point2d).
defaults:
  - env: point2d          # the env group of beliefjax/conf (env=point2d_authors, env.goal_radius=...)
  - _self_
transitions: 50000          # a small dataset (the paper's experiment uses 500,000)
seed: 0
out: runs/demo
algorithms: [standard, robust]
robust_time_limit: 60.0
standard_time_limit: 10.0
particles: 420
delta: null                 # null: 0.99 on point2d, 0.95 on point2d_authors
kappa: 0.9
goal_radius: 0.08           # planning; rollouts reach within reach_radius
rollouts: 100
reach_radius: 0.1
gp:                         # beliefjax.models.GPConfig fields
  k: 100
  hyper_mode: global
  neighbor_mode: mean       # the authors' shortcut: neighbours and factors at the belief mean
classifier: {}              # beliefjax.models classifier config fields (defaults)
progress: true
