# The hand's demo (python -m beliefjax.demo env=hand): without the 2.4 M-transition models of
# conf/planning/hand.yaml it collects 300,000 native transitions (the hand's data preset otherwise)
# and fits the BNN and the classifier on them in out; each plan has 60 s, 10 native rollouts.
transitions: 300000
robust_time_limit: 60.0
standard_time_limit: 30.0
rollouts: 10
out: runs/demo_hand
bnn:
  train:
    patience: 10             # the hand's noisy validation loss stops patience 4 after two epochs (docs/hand.md)
