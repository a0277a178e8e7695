# python -m beliefjax.plan [env=...] [planner=robust|mean_only|standard] [planner.<field>=...] ...
# A system's planning settings come with it: planning/<env>.yaml (every algorithm) and
# planning/by_algorithm/<env>_<planner>.yaml (one algorithm) set the planner, env and model fields that
# suit the system's units and dynamics, the same presets its table reads. An override on the command
# line (planner.dominance_radius=..., env.goal_radius=...) wins over both.
defaults:
  - env: point2d
  - planner: robust
  - _self_                  # first: the system's presets win over the defaults below
  - optional planning@_global_: ${env}
  - optional planning/by_algorithm@_global_: ${env}_${planner}
transition: analytic        # a transition-model checkpoint (python -m beliefjax.train), or analytic
validity: analytic          # a classifier checkpoint, or analytic (the env's true per-step success)
neighbor_mode: mean         # for a local GP: neighbours at the belief mean (the authors' shortcut) or per particle
num_moment_samples: 256     # the analytic transition model's draws behind its predictive mean
rollouts: 100
workspace: null            # {data: <dataset>, ...}: the env's workspace fitted to the dataset's held states
reach_radius: 0.1
out: null                   # a JSON file for the statistics, path and config
progress: true
