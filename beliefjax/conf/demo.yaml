# python -m beliefjax.demo [field=value ...]: collect, train, plan, roll out, table and figure (point2d).
# On the acrobot and the hand the planners run with the system's planning preset (conf/planning) and
# demoing/<env>.yaml sets the demo's sizes; the point2d fields below (particles ... classifier) are point2d's.
defaults:
  - env: point2d          # the env group of beliefjax/conf (env=point2d_authors, env.goal_radius=..., env=hand)
  - _self_
  - optional demoing@_global_: ${env}
transitions: 500000         # as in the paper; collected in seconds. With delta = 0.99 the classifier must tell
                            # 0.9975 from 0.97 near the start: 200,000 were measured too few for that.
seed: 0
out: runs/demo
algorithms: [standard, robust]
robust_time_limit: 60.0     # ROBUST usually exhausts its search (and stops) well before
standard_time_limit: 10.0
particles: 420
batch: 8                    # (node, action) pairs expanded per planner step, in one vmapped call
delta: null                 # null: 0.99 on point2d, 0.95 on point2d_authors
kappa: 0.9
goal_radius: 0.08           # planning; rollouts reach within reach_radius
rollouts: 100
reach_radius: 0.1
gp:                         # beliefjax.models.GPConfig fields
  k: 50                     # fewer neighbours than the experiment's 100, so that the anchors fit in ~1 minute
  hyper_mode: anchors       # per-anchor hyperparameters: the noise is local (0 outside the corridors)
  num_anchors: 5000         # 1,000 anchors were measured too coarse near the start (noise leaks from corridor 1)
  neighbor_mode: mean       # the authors' shortcut: neighbours and factors at the belief mean
classifier:                 # beliefjax.models.ClassifierConfig fields. delta = 0.99 needs p_s sharp near
  hidden: [256, 256, 256]   # the workspace edge and the start: the default 2 x 128 for 20 epochs was measured
  train:                    # at 0.987-0.992 there (true 1.0), which prunes every path
    max_epochs: 60
    patience: 6
progress: true
models: auto                # hand: the planning preset's checkpoints if present, else fitted here ("fit": always)
bnn: {}                     # hand, when fitting: BNNConfig fields on top of conf/model/bnn.yaml
delta_kappa: null           # acrobot and hand: [delta, kappa] for both planners; null: the planning preset's
