# The learned models of Table 2: a local GP of k = 100 neighbours and the failure classifier.
kind: gp
data: data/${env.name}       # python -m beliefjax.collect env=<env> transitions=500000 seed=0 out=data/<env>
transitions: 500000          # the first this many transitions of the dataset
checkpoint: null             # a transition-model checkpoint to load (beliefjax.models.load); null: fit here
                             # (and cache under <out>/models, reused by a re-run with the same model config)
classifier_checkpoint: null  # a classifier checkpoint to load; null: fit here
neighbor_mode: mean          # the authors' shortcut for a belief: neighbours and factors at its mean
gp:                          # beliefjax.models.GPConfig fields (when fitting)
  k: 100
  hyper_mode: anchors        # hyperparameters of the nearest of 10,000 anchors, as the authors precomputed
  num_anchors: 10000
classifier:                  # beliefjax.models.ClassifierConfig fields (when fitting). delta = 0.99 needs p_s
  hidden: [256, 256, 256]    # sharp near the start and the workspace edge: the default 2 x 128 for 20 epochs
  train:                     # was measured at 0.987-0.992 there (true 1.0), which prunes every path
    max_epochs: 60
    patience: 6
seed: 0
