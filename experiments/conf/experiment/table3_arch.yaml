# Table 3, geometry (b): the paper's goals and obstacles moved onto the arch of the simulated hand
# by one rule (docs/hand.md): x and radii unchanged, y - (U_theirs(x) - U_ours(x)), U the arches'
# upper edges (theirs: fidelity.THEIR_UPPER; ours: 99th percentile of held y in 2 mm bins of x).
# Written by: python experiments/hand/arch_geometry.py --data data/hand_2m4 --out <this file>
#   python -m experiments.table3 experiment=table3_arch
defaults: [table3, _self_]
goals:
- center: [-59.0, 82.5]
  obstacles: goals_1_3
- center: [-42.0, 84.8]
  obstacles: goals_1_3
- center: [53.0, 85.6]
  obstacles: goals_1_3
- center: [40.0, 81.4]
  obstacles: goals_4_6
- center: [75.0, 74.9]
  obstacles: goals_4_6
- center: [-38.0, 82.5]
  obstacles: goals_4_6
obstacle_sets:
  goals_1_3:
  - [-38.0, 107.6, 4.0]
  - [-33.0, 96.8, 4.0]
  - [-52.5, 97.9, 4.0]
  - [43.0, 102.6, 6.0]
  - [59.0, 72.6, 3.0]
  - [36.5, 84.6, 4.0]
  goals_4_6:
  - [-47.0, 102.9, 5.0]
  - [-22.0, 96.4, 4.0]
  - [-60.0, 79.4, 4.0]
  - [50.0, 96.4, 3.0]
  - [61.0, 79.7, 3.0]
  - [32.0, 92.6, 6.0]
