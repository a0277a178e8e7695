# STANDARD: one deterministic particle (the model mean), the classifier thresholded at 0.5 (Sec. 5.2).
# Every field of beliefjax.planner.PlannerConfig; docs/planner.md explains them.
algorithm: standard
particles: 1
delta: 0.99                 # minimum bottleneck p_valid (0.95 on point2d_authors, as the authors ran it)
kappa: 0.9                  # minimum bottleneck p_success, and the final goal fraction
goal_radius: 0.08           # planning goal radius (rollouts use a reaching radius of 0.1)
mean_only: false
deterministic: true
validity_threshold: 0.5
check_env_validity: true
filter_candidates: true
filter_particles: 32
time_limit: 60.0
max_iterations: null
capacity: 20000
batch: 1
iterations_per_call: 1
sync_every: 8
num_candidates: 8
dominance_radius: 0.05
dominance_slack: 0.005
dominance_spread_slack: 0.05
predict_dominance: true
selection_temperature: 0.5
selection_uniform: 0.05
mean_shift_bandwidth: null
mean_shift_iterations: 20
mean_shift_seeds: 8
stop_at_first_solution: false
seed: 0
