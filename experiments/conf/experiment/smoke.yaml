# A quick pass over the whole pipeline (minutes on a 2-core CPU).
trials: 2
algorithms: [standard, mean_only, robust]
time_limit: 20.0
time_marks: [10, 20]
rollouts: 25
seed: 0
progress: true
