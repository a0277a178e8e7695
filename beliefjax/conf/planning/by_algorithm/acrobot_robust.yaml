# ROBUST on the acrobot (docs/acrobot.md, "Table 1"), on top of planning/acrobot.yaml.
planner:
  particles: 50              # and 8 particles behind the candidate filter: 2.5x cheaper expansions
  filter_particles: 8
env:
  noiseless_candidate_fraction: 1.0   # candidate torques within the noiseless |u| <= noise_threshold tau_max
  quadrature_points: 1       # exact for those torques (p_s is one simulated step's 0/1): 8 points did 8x the work
num_moment_samples: 1        # a noiseless torque's draws are all equal: one gives the same predictive mean
