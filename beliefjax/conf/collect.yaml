# python -m beliefjax.collect env=point2d transitions=500000 seed=0 out=data/point2d
defaults:
  - env: point2d
  - _self_
transitions: 500000
seed: 0
out: ???
backend: jax            # jax (vmapped on the default devices); the hand also offers mjx and native
episodes_per_shard: 2048
episode_length: 100     # steps per episode at most; an episode also ends at its first failure
max_hold: 10            # a random action is held for 1..max_hold steps, as the authors collected
chunk: 0                # episodes per device at once (0: its whole share); fix it for MJX results that
                        # are bit-identical on any device count
progress: true
distributed: false     # true: jax.distributed.initialize() first (several processes, one dataset)
