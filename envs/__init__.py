"""Systems shipped with beliefjax. Importing this package registers them with ``beliefjax.make``."""

from beliefjax.env import register
from envs.acrobot import make_acrobot
from envs.point2d import make_point2d, make_point2d_authors

register("point2d", make_point2d)
register("point2d_authors", make_point2d_authors)
register("acrobot", make_acrobot)


def _make_hand(**overrides):
    # MuJoCo is imported only when the hand is asked for.
    from envs.hand import make_hand

    return make_hand(**overrides)


register("hand", _make_hand)
