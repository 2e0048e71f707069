"""Gymnasium environments (registered on ``import cpvt_env``)."""

from .active_pantograph import ACTUATOR_PRESETS, ActivePantographEnv
from .observation import ObservationLayout
from .vector import ActivePantographVectorEnv

__all__ = ["ACTUATOR_PRESETS", "ActivePantographEnv", "ActivePantographCPVTEnv", "ActivePantographVectorEnv",
           "ObservationLayout", "is_line_env", "make_active_pantograph", "make_active_pantograph_cpvt",
           "make_vector_env", "make_vector_env_cpvt", "make_vector_env_line"]


def is_line_env(env) -> bool:
    """Whether ``env`` (or the env it wraps) runs along a generated line (``ActivePantographLineEnv``)."""
    from .line_env import ActivePantographLineEnv

    return isinstance(getattr(env, "unwrapped", env), ActivePantographLineEnv)


def _init_options(*classes) -> set:
    """The keyword options the constructors of ``classes`` take (their signatures)."""
    import inspect

    return set().union(*(inspect.signature(c.__init__).parameters for c in classes)) - {"self", "kwargs"}


def _catenary_env_options(env_class, kwargs: dict, env_id: str) -> None:
    """Refuse (one line) an option the catenary or CPVT env does not have, naming the line
    env's options apart (they need ``line=``)."""
    from .line_env import ActivePantographLineEnv

    allowed = _init_options(env_class, ActivePantographEnv)  # the CPVT env passes its options on to it
    unknown = sorted(set(kwargs) - allowed - {"render_mode"})
    if unknown:
        line_only = _init_options(ActivePantographLineEnv) - allowed
        hint = " (options of the line env: give line=...)" if set(unknown) <= line_only else ""
        raise ValueError(f"{env_id}: unknown option {', '.join(unknown)}{hint}; allowed: {', '.join(sorted(allowed))}")


def _line_env_options(kwargs: dict) -> None:
    """Refuse (one line) an option the line env does not have."""
    from .line_env import ActivePantographLineEnv

    allowed = _init_options(ActivePantographLineEnv) - {"line"}
    unknown = sorted(set(kwargs) - allowed)
    if unknown:
        raise ValueError(f"with line=, the line env's options apply: {', '.join(unknown)} is not one of them "
                         f"(allowed: {', '.join(sorted(allowed))})")


def make_active_pantograph(line=None, **kwargs):
    """Entry point of ``cpvt_env/ActivePantograph-v0``: the catenary env
    (:class:`ActivePantographEnv`, ten identical EN 50318 spans, two controlled) by default;
    with ``line`` (a line config NAME, PATH or dict, or a list of them: a line mix) the same task along
    generated lines,
    :class:`~cpvt_env.envs.line_env.ActivePantographLineEnv` (``cpvt_env/ActivePantographLine-v0``),
    with that env's options (``line_seed`` or ``line_seeds``, ``episode_km`` or ``episode_m``, ...)."""
    if line is None:
        _catenary_env_options(ActivePantographEnv, kwargs, "cpvt_env/ActivePantograph-v0")
        return ActivePantographEnv(**kwargs)
    from .line_env import ActivePantographLineEnv

    _line_env_options(kwargs)
    return ActivePantographLineEnv(line=line, **kwargs)


def make_active_pantograph_cpvt(line=None, **kwargs):
    """Entry point of ``cpvt_env/ActivePantographCPVT-v0``; ``line`` is refused with a one-line
    message: lines on the coupled vehicle–track model are not built (the CPVT env runs the
    catenary configs)."""
    if line is not None:
        raise ValueError("line: the CPVT env (cpvt_env/ActivePantographCPVT-v0) runs on a catenary config only; "
                         "generated lines run on the CP model: cpvt_env/ActivePantograph-v0 with line=...")
    _catenary_env_options(ActivePantographCPVTEnv, kwargs, "cpvt_env/ActivePantographCPVT-v0")
    return ActivePantographCPVTEnv(**kwargs)


# gymnasium reads the entry point's metadata (render modes) to wrap the env; the catenary env's
make_active_pantograph.metadata = ActivePantographEnv.metadata
make_active_pantograph_cpvt.metadata = ActivePantographEnv.metadata  # the CPVT env inherits it


class ActivePantographCPVTEnv(ActivePantographEnv):
    """:class:`ActivePantographEnv` on the coupled vehicle–track model (default AVE S-103,
    seed Table 4 track, FRA class drawn from 1..6, fresh irregularity every episode)."""

    def __init__(self, vehicle="ave_s103", **kwargs):
        super().__init__(vehicle=vehicle, **kwargs)


def make_vector_env(num_envs: int = 1, line=None, **kwargs) -> ActivePantographVectorEnv:
    """Vector entry point of ``cpvt_env/ActivePantograph-v0`` (``gymnasium.make_vec(...,
    vectorization_mode="vector_entry_point")``); with ``line``, the line env's sub-envs."""
    if line is None:
        return ActivePantographVectorEnv(num_envs, **kwargs)
    return make_vector_env_line(num_envs, line=line, **kwargs)


def make_vector_env_line(num_envs: int = 1, **kwargs) -> ActivePantographVectorEnv:
    """Vector entry point of ``cpvt_env/ActivePantographLine-v0``: ``num_envs`` line envs whose
    physics advance in one batched call."""
    from .line_env import ActivePantographLineEnv

    _line_env_options({k: v for k, v in kwargs.items() if k not in ("line", "render_mode")})
    return ActivePantographVectorEnv(num_envs, env_class=ActivePantographLineEnv, **kwargs)


def make_vector_env_cpvt(num_envs: int = 1, **kwargs) -> ActivePantographVectorEnv:
    """Vector entry point of ``cpvt_env/ActivePantographCPVT-v0``."""
    if kwargs.get("line") is not None:
        raise ValueError("line: the CPVT env (cpvt_env/ActivePantographCPVT-v0) runs on a catenary config only")
    kwargs.pop("line", None)
    return ActivePantographVectorEnv(num_envs, env_class=ActivePantographCPVTEnv, **kwargs)
