# The acrobot with the constants of the sparse_rrt / PRACSYS code (beliefjax.envs.acrobot.SPARSE_RRT;
# docs/acrobot.md, "Second preset"): the book acrobot (acrobot_book.yaml) with what differs.
#   python -m beliefjax.collect env=acrobot_sparse_rrt transitions=20000 seed=0 out=/tmp/acro_srrt
defaults:
  - acrobot_book
  - _self_
name: acrobot_sparse_rrt
i1: 0.2                     # link moments of inertia about their centres of mass, kg m^2
i2: 1.0
b1: 0.1                     # viscous joint friction, N m s / rad
b2: 0.1
max_vel1: 6.0               # rad/s on both joints (sparse_rrt's bounds)
max_vel2: 6.0
tau_max: 4.0                # N m
noise_std: 0.8              # 20% of the limit, as for the book acrobot
