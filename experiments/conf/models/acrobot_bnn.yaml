# Learned models of the acrobot: an MC-dropout BNN and the failure classifier, both fitted with
#   python -m beliefjax.collect env=acrobot transitions=300000 seed=0 out=data/acrobot   # Table 1's acrobot
#   python -m beliefjax.train model=bnn data=data/acrobot out=runs/models/acrobot_bnn
#   python -m beliefjax.train model=classifier data=data/acrobot out=runs/models/acrobot_classifier
kind: checkpoint
transition: runs/models/acrobot_bnn/model.msgpack
validity: runs/models/acrobot_classifier/model.msgpack
