# The local GP on the hand (Sec. 4.1.1; the authors' hand model before the BNN) and the failure
# classifier, from checkpoints of python -m beliefjax.train (docs/hand.md, "Learned models on the hand").
kind: gp
checkpoint: runs/hand/gp/model.msgpack                    # python -m beliefjax.train model=gp data=data/hand_s0 out=runs/hand/gp
classifier_checkpoint: runs/hand/classifier/model.msgpack  # python -m beliefjax.train model=classifier ...
data: data/hand_s0           # the training transitions; the planner's workspace is fitted to their held positions
neighbor_mode: mean          # the authors' shortcut for a belief: neighbours and factors at its mean
