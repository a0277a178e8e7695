# Planning on the real T42 known from its recordings (docs/real_hand.md): models trained on the blue
# hand's v0 test paths but path 2 of each object (runs/t42/h2/, made by the commands there), the workspace
# fitted to that data's held positions. There is no true system: a plan is not rolled out (a real hand
# is needed), it carries its predicted validity and reach only.
env:
  goal_center: [40.0, 100.0]  # mm, camera frame: 16 mm along +x from the grasps' mean (24.7, 106.1)
  # the camera sees the grasp before a plan starts: b_0 narrow (sd 0.25 mm, 1 load unit) at the mean grasp of
  # the recorded paths, not the spread over grasps (sd 6 mm, wider than the goal; envs/t42 B0_COV)
  b0_mean: [24.68, 106.14, 84.66, -112.68]
  b0_cov: [[0.0625, 0, 0, 0], [0, 0.0625, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]]
planner:
  goal_radius: 7.0            # mm (the authors')
  dominance_radius: 0.5       # mm (and loads weighted by the env's dominance_scale: 10 units = 1 mm)
  selection_temperature: 5.0  # on cost + heuristic in mm
  action_repeats: [10, 40]    # macro-actions: a sideways step moves the object 0.08 mm (10 Hz samples)
transition: runs/t42/h2/bnn/model.msgpack
validity: runs/t42/h2/classifier/model.msgpack
workspace:
  data: data/t42/train_h2
  cell: 1.0                   # mm
  min_count: 2
  grow: 4
reach_radius: 7.0             # mm
rollouts: 0                   # none: no true system
