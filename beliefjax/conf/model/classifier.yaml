# Failure classifier p_s(x, u): MLP, class-balanced loss with the prior shift corrected.
type: classifier
hidden: [128, 128]
balance: true
prior_correction: true
label_before: 0           # label the k steps before each failure as failed too (the authors used 2 for the hand)
train:
  batch_size: 1024
  learning_rate: 0.002
  weight_decay: 1.0e-05
  max_epochs: 20
  steps_per_epoch: 0
  patience: 3
  val_fraction: 0.05
  val_max: 20000
