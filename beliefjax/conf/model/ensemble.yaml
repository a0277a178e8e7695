# Deep ensemble of E heteroscedastic MLPs trained in one vmapped step; particle i uses member i mod E.
type: ensemble
hidden: [200, 200]
members: 5
use_failed: true
calibrate: null           # null: fit the noise-variance factor on validation rows for MC-dropout only (docs/models.md)
train:
  batch_size: 512
  learning_rate: 0.001
  weight_decay: 1.0e-05
  max_epochs: 30
  steps_per_epoch: 0
  patience: 4
  val_fraction: 0.05
  val_max: 20000
