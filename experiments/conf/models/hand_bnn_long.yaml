# The hand's BNN trained to plan the lower arch (docs/hand.md, "Planning the lower arch"): data with
# actions held up to 200 steps (random squeezes long enough to roll the object off the tips onto the
# lower arch, which the paper's 1-20-step holds almost never do), an MC-dropout BNN fitted on it and
# then fine-tuned against its 32-step rollout drift, and the failure classifier of the same data:
#   python -m beliefjax.collect env=hand transitions=1200000 max_hold=200 seed=11 out=data/hand_long
#   python -m beliefjax.train model=bnn data=data/hand_long out=runs/hand_long/bnn model.train.patience=10
#   python experiments/hand/multistep_finetune.py --model runs/hand_long/bnn --data data/hand_long \
#       --horizon 32 --weight 1000 --windows 100000 --out runs/hand_long/bnn_ms32
#   python -m beliefjax.train model=classifier data=data/hand_long out=runs/hand_long/classifier
kind: bnn
checkpoint: runs/hand_long/bnn_ms32/model.msgpack
classifier_checkpoint: runs/hand_long/classifier/model.msgpack
data: data/hand_long         # the training transitions; the planner's workspace is fitted to their held positions
sampling: null
noise_scale: null
