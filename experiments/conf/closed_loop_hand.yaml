# Closed-loop replanning on the hand among Table 3's obstacles, native MuJoCo as the true system:
#   python -m experiments.closed_loop --config-name closed_loop_hand
#   python -m experiments.closed_loop --config-name closed_loop_hand planner=mean_only hand.goal=[-42.0,94.0]
defaults:
  - env: hand                                # beliefjax/conf/env
  - models: hand_bnn                         # experiments/conf/models: the Table 3 checkpoints
  - planner@planner: standard                # beliefjax/conf/planner
  - _self_

out: runs/closed_loop/hand_${models.kind}_${planner.algorithm}
planner: {batch: 1, goal_radius: 7.0, dominance_radius: 0.5, selection_temperature: 5.0}  # K = 1 and mm, as Table 3
runs: 4
seed: 0
time_limit: 30.0             # seconds for the first plan (the open-loop plan)
reach_radius: 10.0           # mm, as Table 3's rollouts
hand:                        # the goal and obstacles (Table 3's goal 1 and its set), the planner's workspace
  goal: [-59.0, 90.0]
  obstacles: [[-38.0, 117.1, 4.0], [-33.0, 106.2, 4.0], [-52.5, 105.2, 4.0], [43.0, 111.5, 6.0],
              [59.0, 80.0, 3.0], [36.5, 94.0, 4.0]]
  obstacle_inflation: 1.15
  workspace: {cell: 1.0, min_count: 2, grow: 4, planner_validity: true}
loop:
  execute: 10
  max_steps: 250
  observation_sd: [0.5, 0.5, 0.01, 0.01]   # mm, mm, N m, N m
  replan_time_limit: 5.0
progress: true
