# The "book" acrobot of Sutton & Barto (1998), Spong's constants: every field of
# beliefjax.envs.acrobot.AcrobotConfig at its default, i.e. beliefjax.make("acrobot") (docs/acrobot.md).
# Its registry name stays "acrobot" (the maker of the dataclass defaults).
#   python -m beliefjax.collect env=acrobot_book transitions=20000 seed=0 out=/tmp/acro_book
defaults:
  - /schema/env/acrobot@_here_
  - _self_
name: acrobot
