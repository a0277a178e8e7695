# The hand's dataset of Table 3 and its models (docs/hand.md): the paper's 2,400,000 transitions in
# native MuJoCo, random actions held 1-20 steps, episodes of up to 600 actions (about 9 minutes on a
# 2-core CPU). Shorter episodes or holds cover only the top of the arch.
transitions: 2400000
backend: native
max_hold: 20
episode_length: 600
episodes_per_shard: 512
