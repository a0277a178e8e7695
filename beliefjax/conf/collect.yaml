# python -m beliefjax.collect env=point2d transitions=500000 seed=0 out=data/point2d
# A system's data settings come with it: collecting/<env>.yaml sets what its documented dataset (the
# one its models and table are trained on) uses; an override on the command line wins.
defaults:
  - env: point2d
  - _self_
  - optional collecting@_global_: ${env}   # after _self_: the system's values win over the defaults below
transitions: 500000
seed: 0
out: ???
backend: jax            # jax (vmapped on the default devices); the hand also offers mjx and native
episodes_per_shard: 2048
episode_length: 100     # steps per episode at most; an episode also ends at its first failure
max_hold: 10            # a random action is held for 1..max_hold steps, as the authors collected
chunk: 0                # episodes per device at once (0: its whole share); fix it for MJX results that
                        # are bit-identical on any device count
precision: null         # float32 | float64 for the jax and mjx backends (null: the env's choice; the
                        # hand's MJX is float64, where it equals native MuJoCo: docs/hand.md, target 5)
progress: true
# Several processes, one dataset (README, "Collect across processes"): distributed=true calls
# jax.distributed.initialize with the three fields below; null leaves a field to JAX, which reads
# JAX_COORDINATOR_ADDRESS or detects a cluster (SLURM, Open MPI, Kubernetes, Cloud TPU).
distributed: false
coordinator_address: null   # host:port that process 0 listens on and every process connects to
num_processes: null
process_id: null            # 0 ... num_processes - 1; process 0 alone reads and writes out
