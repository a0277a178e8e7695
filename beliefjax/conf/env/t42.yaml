# A real Yale T42 hand known only from its recordings (avishais/t42_autonomous_system; docs/real_hand.md):
# every field of beliefjax.envs.t42.T42Config at its default. No simulator: plan on learned models.
#   python -m beliefjax.importer importing=t42 "source=[testpaths_cyl35_d_v0.pkl]" out=data/t42_cyl35
defaults:
  - /schema/env/t42@_here_
  - _self_
name: t42
