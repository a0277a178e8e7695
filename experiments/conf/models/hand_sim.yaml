# The control of Table 3: the planner's transition model is the hand's own physics (native MuJoCo,
# envs/hand/simulator.py), so a failure to plan is the search's, not a learned model's. Particles are real
# grasps carrying the whole simulator state; the failure rule is the simulator's own (no classifier).
#   python -m experiments.table3 models=hand_sim experiment.goal_indices=[0,2] experiment.algorithms=[robust] \
#       experiment.planner.particles=100 out=runs/table3/hand_sim
kind: simulator
data: data/hand_2m4          # the planner's workspace is fitted to these transitions' held positions
