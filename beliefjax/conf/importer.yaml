# python -m beliefjax.importer source=recordings/ out=data/real_hand        (beliefjax/importer.py)
defaults:
  - env: hand
  - _self_
source: ???             # a file or a directory of recordings, or a list of them
out: ???
format: auto            # auto (by suffix: .npz .csv .pkl/.pickle/.obj .mat) | npz | csv | pickle | mat
layout: transitions     # transitions: (x, u, x_next, failed) records | sequence: (x, u, done) samples in order
state_columns: null     # the recorded columns that are the env's state (null: the first n)
state_scale: null       # one factor per picked column (1000: metres to millimetres)
actions: recorded       # recorded | from_state: the change of action_columns over action_step, rounded
action_columns: []
action_step: 0.0
mat_key: D              # the matrix of a .mat file, rows [x, u, x_next]
shard_size: 500000
skip_invalid: false     # true: drop (and count) transitions with non-finite values or actions not the env's
