# MC-dropout BNN (Sec. 4.1.2): ReLU MLP, heteroscedastic Gaussian head on the state change.
type: bnn
hidden: [200, 200]
dropout: 0.05
num_moment_samples: 64
use_failed: true
calibrate: null           # null: fit the noise-variance factor on validation rows for MC-dropout only (docs/models.md)
train:
  batch_size: 512
  learning_rate: 0.001
  weight_decay: 1.0e-05
  max_epochs: 30
  steps_per_epoch: 0        # 0: one pass over the training rows per epoch
  patience: 4
  val_fraction: 0.05
  val_max: 20000
