# python -m beliefjax.train model=gp data=/work/data/point2d out=/work/runs/models/gp
defaults:
  - model: gp
  - _self_
data: ???          # dataset directory written by beliefjax.collect
out: ???           # output directory: model.msgpack, report.json, report.png, config.json
seed: 0
holdout: 0.1       # fraction of whole episodes held out for the report (never trained on)
eval_max: 20000    # held-out transitions evaluated at most
progress: true
plot: true
