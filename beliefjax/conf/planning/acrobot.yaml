# Planning preset of the acrobot (every algorithm): python -m beliefjax.plan env=acrobot reads it, and
# so does Table 1 (experiments/conf/table1.yaml); docs/acrobot.md, "Table 1", says why each value.
# Per algorithm: by_algorithm/acrobot_<planner>.yaml. An explicit planner.<field>= override wins.
planner:
  goal_radius: null          # the env's goal radius
  num_candidates: 8
  selection_uniform: 1.0     # uniform node selection (the cost + h softmax explored less) ...
  selection_voronoi: 1.0     # ... but every slot takes the node nearest a random state (RRT's Voronoi bias)
  dominance_radius: 0.3      # state units; with sampled durations the root's children escape it
  batch: 8
num_moment_samples: 32       # analytic model: draws behind STANDARD's predictive mean and the candidate order
reach_radius: ${env.goal_radius}  # the plan CLI's rollouts reach the goal by the env's own test
