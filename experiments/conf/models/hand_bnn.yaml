# The paper's hand model (Sec. 6.2.1): an MC-dropout BNN, 2 x 200 ReLU, and the failure classifier,
# both loaded from checkpoints of python -m beliefjax.train, fitted on the paper's 2,400,000 transitions
# (docs/hand.md, "Learned models on the hand"):
#   python -m beliefjax.collect env=hand backend=native transitions=2400000 seed=0 max_hold=20 \
#       episode_length=600 episodes_per_shard=512 out=data/hand_2m4
#   python -m beliefjax.train model=bnn data=data/hand_2m4 out=runs/hand2m4/bnn
#   python -m beliefjax.train model=classifier data=data/hand_2m4 out=runs/hand2m4/classifier
kind: bnn
checkpoint: runs/hand2m4/bnn/model.msgpack
classifier_checkpoint: runs/hand2m4/classifier/model.msgpack
data: data/hand_2m4          # the training transitions; the planner's workspace is fitted to their held positions
sampling: null               # particle sampling of the BNN (step: a fresh dropout mask per step, the default;
                             # trajectory: one per particle; mean: none), docs/hand.md "The belief against the true hand"
noise_scale: null            # a factor on the sd of the noise particles draw (null: 1)
