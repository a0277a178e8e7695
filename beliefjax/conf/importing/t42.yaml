# @package _global_
# A real Yale T42 hand's test paths (avishais/t42_autonomous_system, hand_control/data/dataset/
# testpaths_<object>_d_v<k>.pkl): states of 13 columns recorded at 10 Hz, of which the object's
# position (0, 1; mm, camera frame) and the two actuator loads (11, 12; their servos' raw units) are
# the hand's 4-number state; actions as they recorded them: increments of the two actuator angles in
# units of their finger_move_offset, one per sample. The dataset is labelled env=t42 (envs/t42, the real
# hand: its nine actions, b_0 and workspace), so that models trained on it plan on that env (a checkpoint
# records its dataset's env and the planner refuses another); env=hand on the command line still wins.
#   python -m beliefjax.importer importing=t42 "source=[testpaths_cyl35_d_v0.pkl]" out=data/t42_cyl35
defaults:
  - override /env: t42
format: pickle
layout: sequence
state_columns: [0, 1, 11, 12]
action_set: [[0, 0], [1, 1], [-1, -1], [1, -1], [-1, 1], [1.5, 0], [-1.5, 0], [0, 1.5], [0, -1.5]]
