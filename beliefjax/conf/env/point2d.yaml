# The 2D point system with four noisy corridors, "paper" preset (docs/point2d.md explains the values).
name: point2d
preset: paper
workspace_low: [-1.1, -1.0]
workspace_high: [1.1, 1.0]
corridor_half_width: 0.8
# From the bottom: {high noise, low p_valid}, {high noise, high p_valid}, {low noise, low p_valid},
# {low noise, high p_valid}.
corridors:
  - {y_low: -1.0, y_high: -0.5, sigma: 0.05, p_success: 0.97}
  - {y_low: -0.5, y_high: 0.0, sigma: 0.05, p_success: 0.9975}
  - {y_low: 0.0, y_high: 0.5, sigma: 0.006, p_success: 0.97}
  - {y_low: 0.5, y_high: 1.0, sigma: 0.006, p_success: 0.9975}
step_scale: 0.1
start_mean: [-0.95, -0.9]
start_std: 0.02
goal_center: [0.95, -0.9]
goal_radius: 0.08
continuous: false
