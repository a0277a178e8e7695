# Planning on the hand (millimetres; Table 3 reads these too, docs/hand.md): the paper's MC-dropout
# BNN and the failure classifier trained on the hand's 2.4 M transitions (collect env=hand, then
# train model=bnn / model=classifier on data/hand_2m4), the workspace fitted to that data's held
# positions, 10 native-MuJoCo rollouts reached within 10 mm.
env:
  # the goal of `plan env=hand` and the hand's demo: on the arch's band at x = 50 mm (held positions
  # there: y 103 median, 77-108 at 1-99 %), 52 mm along the arch from the grasp at (0, 118). Table 3
  # sets its own goals; the paper's lie below the band of the simulated arch (docs/hand.md).
  goal_center: [50.0, 103.0]
planner:
  goal_radius: 7.0           # mm, planning (the authors')
  dominance_radius: 0.5      # mm (and loads weighted by the env's dominance_scale)
  selection_temperature: 5.0 # on cost + heuristic in mm
  # 8 steps in one compiled call: the hand's step costs about 2.4 ms, the call's dispatch about 1.6 ms more
  # (its params hold the MJX model); 1.48x the expansions/s of 1 step a call, trees identical bit for bit at
  # a budget divisible by 8 (docs/BENCHMARKS.md, 2026-12-21); time limits are checked every 8 x 8 steps
  iterations_per_call: 8
transition: runs/hand2m4/bnn/model.msgpack
validity: runs/hand2m4/classifier/model.msgpack
workspace:
  data: data/hand_2m4
  cell: 1.0                  # mm
  min_count: 2
  grow: 4                    # cells: goals 1, 3 and 4 of Table 3 lie 1.7-3.3 mm beyond the nearest held position
reach_radius: 10.0           # mm, rollouts
rollouts: 10                 # native MuJoCo executions from fresh grasps
