from beliefjax.envs.acrobot.env import (
    GOAL_METRICS,
    SPARSE_RRT,
    TIP_SCALE,
    Acrobot,
    AcrobotConfig,
    AcrobotParams,
    dsdt,
    make_acrobot,
    make_acrobot_sparse_rrt,
    rk4_step,
    unit_tip,
)

__all__ = ["GOAL_METRICS", "SPARSE_RRT", "TIP_SCALE", "Acrobot", "AcrobotConfig", "AcrobotParams", "dsdt",
           "make_acrobot", "make_acrobot_sparse_rrt", "rk4_step", "unit_tip"]
