# The acrobot of Table 1 (docs/acrobot.md, "Table 1"): the sparse_rrt / PRACSYS constants
# (acrobot_sparse_rrt.yaml; the book acrobot's +-1 N m swing-up found no solution within 60 s here),
# sampled control durations and the angle-wrapped state ball of radius 2 as the goal (Table 1's default
# goal is env=acrobot_swingup's, the reference code's tip test, issue 27). The book acrobot (the dataclass defaults,
# beliefjax.make("acrobot")) is env=acrobot_book. The registry name stays "acrobot", so checkpoints
# trained on this system stay valid.
#   python -m beliefjax.plan env=acrobot                 # with its planning preset, conf/planning/acrobot.yaml
#   python -m beliefjax.collect env=acrobot transitions=20000 seed=0 out=/tmp/acro
defaults:
  - acrobot_sparse_rrt
  - _self_
name: acrobot
max_action_steps: 5         # an action is (torque, duration of 1..5 env steps of 0.2 s)
goal_metric: state          # an angle-wrapped state ball around the upright at rest, of radius 2: it admits
goal_radius: 2.0            # the arm near horizontal. The reference code's tip goal: env=acrobot_swingup
