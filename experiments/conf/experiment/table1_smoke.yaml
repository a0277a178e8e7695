# A quick pass over the whole pipeline (seconds of planning).
defaults:
  - table1
  - _self_
trials: 2
time_limit: 5.0
time_marks: [2, 5]
rollouts: 8
sst: false
progress: false
by_algorithm:
  robust:
    planner:
      particles: 32
