# The acrobot of Table 1 with the reference code's goal test (sparse_rrt's two_link_acrobot, its
# distance in src/systems/two_link_acrobot.cpp and its runs' radius 2): the goal distance is 20 x |tip -
# upright tip| of unit links, radius 2, i.e. the tip within 0.1 link lengths of upright, at any velocity
# (docs/acrobot.md). Table 1's default env (experiments/conf/table1.yaml, issue 27); no planner here
# solves it within 60 s yet.
#   python -m experiments.table1                       # env=acrobot: the state ball of radius 2 instead
defaults:
  - acrobot
  - _self_
goal_metric: tip
goal_radius: 2.0
