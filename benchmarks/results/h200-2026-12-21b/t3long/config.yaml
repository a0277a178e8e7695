env:
  name: hand
  model_file: adaptive_hand.xml
  object_radius: 18.0
  distal_tendon_ratio: 0.7
  lam: 0.0005
  servo_noise: 0.0001
  substeps: 50
  grasp_target: 0.08
  grasp_target_std: 0.0007
  close_steps: 150
  settle_steps: 100
  release_steps: 150
  start_mean:
  - 0.0
  - 118.0
  start_jitter:
  - 2.0
  - 2.0
  load_max: 12.0
  command_range:
  - 0.003
  - 0.7
  prox_both: 1.5
  prox_one: 2.5
  drop_depth: 100.0
  plane_low:
  - -160.0
  - -20.0
  plane_high:
  - 160.0
  - 200.0
  b0_mean:
  - 0.01917720877
  - 118.2270782
  - 1.477842759
  - 1.477599047
  b0_cov:
  - - 1.859874924
    - -0.01469063421
    - 0.01146658904
    - -0.01170206047
  - - -0.01469063421
    - 1.573197971
    - -0.0007375894444
    - -0.0005624593537
  - - 0.01146658904
    - -0.0007375894444
    - 0.0001725761283
    - 2.970014491e-05
  - - -0.01170206047
    - -0.0005624593537
    - 2.970014491e-05
    - 0.0001755028934
  goal_center:
  - 40.0
  - 91.0
  goal_radius: 7.0
  obstacles: []
  native_threads: 0
  dominance_load_scale: 50.0
  calibration: null
models:
  kind: bnn
  checkpoint: runs/hand_long/bnn_ms32/model.msgpack
  classifier_checkpoint: runs/hand_long/classifier/model.msgpack
  data: .devsrc/held_long.npz
  sampling: null
  noise_scale: null
planners:
  standard:
    algorithm: standard
    particles: 1
    delta: 0.99
    kappa: 0.9
    goal_radius: 0.08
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
    action_repeats:
    - 1
    candidate_means: guide
    dominance_radius: 0.05
    dominance_slack: 0.005
    dominance_spread_slack: 0.05
    predict_dominance: true
    selection_temperature: 0.5
    selection_uniform: 0.05
    selection_cost_weight: 1.0
    selection_voronoi: 0.0
    mean_shift_bandwidth: null
    mean_shift_iterations: 20
    mean_shift_seeds: 8
    stop_at_first_solution: false
    seed: 0
  mean_only:
    algorithm: mean_only
    particles: 420
    delta: 0.99
    kappa: 0.9
    goal_radius: 0.08
    mean_only: true
    deterministic: false
    validity_threshold: null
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
    action_repeats:
    - 1
    candidate_means: guide
    dominance_radius: 0.05
    dominance_slack: 0.005
    dominance_spread_slack: 0.05
    predict_dominance: true
    selection_temperature: 0.5
    selection_uniform: 0.05
    selection_cost_weight: 1.0
    selection_voronoi: 0.0
    mean_shift_bandwidth: null
    mean_shift_iterations: 20
    mean_shift_seeds: 8
    stop_at_first_solution: false
    seed: 0
  robust:
    algorithm: robust
    particles: 420
    delta: 0.99
    kappa: 0.9
    goal_radius: 0.08
    mean_only: false
    deterministic: false
    validity_threshold: null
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
    action_repeats:
    - 1
    candidate_means: guide
    dominance_radius: 0.05
    dominance_slack: 0.005
    dominance_spread_slack: 0.05
    predict_dominance: true
    selection_temperature: 0.5
    selection_uniform: 0.05
    selection_cost_weight: 1.0
    selection_voronoi: 0.0
    mean_shift_bandwidth: null
    mean_shift_iterations: 20
    mean_shift_seeds: 8
    stop_at_first_solution: false
    seed: 0
experiment:
  env:
    goal_center:
    - 50.0
    - 103.0
  planner:
    goal_radius: 7.0
    dominance_radius: 0.5
    selection_temperature: 5.0
    iterations_per_call: 8
    delta: 0.8
    kappa: 0.7
    action_repeats:
    - 1
    - 8
    - 32
  transition: runs/hand2m4/bnn/model.msgpack
  validity: runs/hand2m4/classifier/model.msgpack
  workspace:
    data: data/hand_2m4
    cell: 1.0
    min_count: 2
    grow: 4
    planner_validity: true
  reach_radius: 10.0
  rollouts: 10
  goals:
  - center:
    - -59.0
    - 82.5
    obstacles: goals_1_3
  - center:
    - -42.0
    - 84.8
    obstacles: goals_1_3
  - center:
    - 53.0
    - 85.6
    obstacles: goals_1_3
  - center:
    - 40.0
    - 81.4
    obstacles: goals_4_6
  - center:
    - 75.0
    - 74.9
    obstacles: goals_4_6
  - center:
    - -38.0
    - 82.5
    obstacles: goals_4_6
  obstacle_sets:
    goals_1_3:
    - - -38.0
      - 107.6
      - 4.0
    - - -33.0
      - 96.8
      - 4.0
    - - -52.5
      - 97.9
      - 4.0
    - - 43.0
      - 102.6
      - 6.0
    - - 59.0
      - 72.6
      - 3.0
    - - 36.5
      - 84.6
      - 4.0
    goals_4_6:
    - - -47.0
      - 102.9
      - 5.0
    - - -22.0
      - 96.4
      - 4.0
    - - -60.0
      - 79.4
      - 4.0
    - - 50.0
      - 96.4
      - 3.0
    - - 61.0
      - 79.7
      - 3.0
    - - 32.0
      - 92.6
      - 6.0
  goal_indices:
  - 0
  - 1
  - 2
  runs_per_goal: 1
  algorithms:
  - robust
  time_limit: 60
  time_marks:
  - 10
  - 30
  - 60
  stop_at_first_solution: false
  goal_radius: 7.0
  heuristic: euclidean
  obstacle_inflation: 1.15
  seed: 0
  progress: false
out: /tmp/t3long
