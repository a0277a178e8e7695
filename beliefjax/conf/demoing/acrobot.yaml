# The acrobot's demo (python -m beliefjax.demo env=acrobot): Table 1's acrobot with its true model,
# STANDARD and ROBUST plans to its goal (env=acrobot: the state ball of radius 2; the acrobot's planning preset), 50 rollouts each.
robust_time_limit: 60.0
standard_time_limit: 60.0
rollouts: 50
out: runs/demo_acrobot
