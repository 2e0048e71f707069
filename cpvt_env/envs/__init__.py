"""Gymnasium environments (registered on ``import cpvt_env``)."""

from .active_pantograph import ACTUATOR_PRESETS, ActivePantographEnv
from .observation import ObservationLayout
from .vector import ActivePantographVectorEnv

__all__ = ["ACTUATOR_PRESETS", "ActivePantographEnv", "ActivePantographCPVTEnv", "ActivePantographVectorEnv",
           "ObservationLayout", "make_vector_env", "make_vector_env_cpvt"]


class ActivePantographCPVTEnv(ActivePantographEnv):
    """:class:`ActivePantographEnv` on the coupled vehicle–track model (default AVE S-103,
    seed Table 4 track, FRA class drawn from 1..6, fresh irregularity every episode)."""

    def __init__(self, vehicle="ave_s103", **kwargs):
        super().__init__(vehicle=vehicle, **kwargs)


def make_vector_env(num_envs: int = 1, **kwargs) -> ActivePantographVectorEnv:
    """Vector entry point of ``cpvt_env/ActivePantograph-v0`` (``gymnasium.make_vec(...,
    vectorization_mode="vector_entry_point")``)."""
    return ActivePantographVectorEnv(num_envs, **kwargs)


def make_vector_env_cpvt(num_envs: int = 1, **kwargs) -> ActivePantographVectorEnv:
    """Vector entry point of ``cpvt_env/ActivePantographCPVT-v0``."""
    return ActivePantographVectorEnv(num_envs, env_class=ActivePantographCPVTEnv, **kwargs)
