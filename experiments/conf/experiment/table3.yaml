# The settings of Table 3 (Sec. 6.2.1; goals and obstacles from the authors' result sets).
goals:                       # (x, y) mm in the hand frame; each with the obstacle set it was planned among
  - {center: [-59.0, 90.0], obstacles: goals_1_3}
  - {center: [-42.0, 94.0], obstacles: goals_1_3}
  - {center: [53.0, 93.0], obstacles: goals_1_3}
  - {center: [40.0, 91.0], obstacles: goals_4_6}
  - {center: [75.0, 81.0], obstacles: goals_4_6}
  - {center: [-38.0, 92.0], obstacles: goals_4_6}
obstacle_sets:               # circles (x, y, r) mm on the object centre
  goals_1_3: [[-38.0, 117.1, 4.0], [-33.0, 106.2, 4.0], [-52.5, 105.2, 4.0], [43.0, 111.5, 6.0],
              [59.0, 80.0, 3.0], [36.5, 94.0, 4.0]]
  goals_4_6: [[-47.0, 111.0, 5.0], [-22.0, 107.0, 4.0], [-60.0, 87.0, 4.0], [50.0, 104.0, 3.0],
              [61.0, 87.0, 3.0], [32.0, 102.0, 6.0]]
goal_indices: null           # a subset of goals (0-based), e.g. [0]; null: all six
runs_per_goal: 2             # 6 goals x 2 = the paper's 12 trials
algorithms: [standard, mean_only, robust]
time_limit: 60.0             # seconds per plan (compilation excluded)
time_marks: [10, 30, 60]     # the solved rate is also reported at each
stop_at_first_solution: false
goal_radius: ${.planner.goal_radius}   # mm, planning (every planner; beliefjax/conf/planning/hand.yaml)
                             # reach_radius (10 mm), rollouts (10 per plan) and the workspace's cell,
                             # min_count and grow: the same preset; its data: models.data
heuristic: euclidean         # the planner's cost-to-go: the paper's straight line to the goal, or geodesic:
                             # the shortest path through the workspace around the inflated obstacles
obstacle_inflation: 1.15     # the planner sees the obstacles' radii times this (the authors used 1.1-1.2);
                             # rollouts fail inside their true radii
workspace:                   # occupancy workspace of the held positions of models.data (envs/hand/workspace.py):
  planner_validity: true     # goals outside it are refused; false: the planner's particles need not stay in it
seed: 0                      # goal g, run r plans with seed + 100 g + r; its rollouts are seeded with the same
progress: true
