from beliefjax.envs.t42.env import ACTIONS, NO_HAND, T42, T42Config, T42Params, make_t42, read_start_belief

__all__ = ["ACTIONS", "NO_HAND", "T42", "T42Config", "T42Params", "make_t42", "read_start_belief"]
