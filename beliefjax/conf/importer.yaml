# python -m beliefjax.importer source=recordings/ out=data/real_hand        (beliefjax/importer.py)
# importing=<preset> (importing/*.yaml) sets the fields of a known recorder, e.g. importing=t42 for a
# real T42's test paths (avishais/t42_autonomous_system); an override on the command line wins.
defaults:
  - env: hand
  - _self_
  - importing: null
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
output: transitions     # transitions: a dataset | executions: whole executions (start state, action sequence,
                        # recorded states) held out for multi-step prediction (layout=sequence)
action_set: null        # the recorder's actions where they are not the env's (a list of actions)
object: null            # the object recorded (a test-path pickle names its own; the two must agree)
paths: null             # of a pickle of several executions, those to import by index (null: all)
path_slack: 2           # a test path marked successful may be this many samples short of its action sequence
