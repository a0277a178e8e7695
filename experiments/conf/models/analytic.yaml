# The env's own stochastic dynamics and true per-step success as the planner's models: what the
# planner does with a perfect model (a reference for the learned one).
kind: analytic
num_moment_samples: 256      # draws behind the predictive mean used to order candidate actions
