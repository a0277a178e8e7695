# The acrobot dataset of its learned models (docs/acrobot.md, "Learned models"): 300,000 random
# transitions of the acrobot of Table 1 (torques held for sampled durations of 1..5 steps).
transitions: 300000
