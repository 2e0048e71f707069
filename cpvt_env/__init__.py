"""cpvt_env: coupled catenary–pantograph(–vehicle–track) simulator and Gymnasium
environment for active pantograph control.

Quick start::

    import cpvt_env
    res = cpvt_env.simulate(catenary="en50318", pantograph="en50318", speed_kmh=300)
    print(res.metrics["std_N"])
"""

from .errors import ConfigError, CpvtError, InputError, SimulationError
from .simulation import Result, Simulation, simulate, get_system, resolve_configs
from .system import System

__version__ = "0.1.0"


def _bare_id_maker(name: str, cls_name: str):
    """Entry point of a deprecated root-namespace id: warns, then builds the env."""
    def make(**kwargs):
        import warnings

        from . import envs

        warnings.warn(f"env id {name!r} is deprecated and goes in cpvt_env 0.2: use 'cpvt_env/{name}' "
                      f"(in subprocesses 'cpvt_env:cpvt_env/{name}', which imports the package first)",
                      DeprecationWarning, stacklevel=3)
        return getattr(envs, cls_name)(**kwargs)

    make.__name__ = make.__qualname__ = f"deprecated_{cls_name}"
    return make


LINE_ENV_ID = "cpvt_env/ActivePantographLine-v0"  # the id of the env along generated lines


def _register_envs() -> None:
    from gymnasium.envs.registration import register, registry

    # the namespaced ids; "cpvt_env:cpvt_env/ActivePantograph-v0" imports the package first
    # (subprocesses). The bare ids (root namespace) still work, with a DeprecationWarning, for one version.
    for name, cls, vec in (
            ("ActivePantograph-v0", "make_active_pantograph", "cpvt_env.envs:make_vector_env"),
            ("ActivePantographCPVT-v0", "make_active_pantograph_cpvt", "cpvt_env.envs:make_vector_env_cpvt")):
        if f"cpvt_env/{name}" not in registry:
            register(id=f"cpvt_env/{name}", entry_point=f"cpvt_env.envs:{cls}", vector_entry_point=vec)
        if name not in registry:
            register(id=name, entry_point=_bare_id_maker(name, cls), vector_entry_point=vec)
    if LINE_ENV_ID not in registry:  # along generated lines
        register(id=LINE_ENV_ID, entry_point="cpvt_env.envs.line_env:ActivePantographLineEnv",
                 vector_entry_point="cpvt_env.envs:make_vector_env_line")


_register_envs()

__all__ = [
    "ConfigError", "CpvtError", "InputError", "SimulationError", "Result", "Simulation", "System",
    "simulate", "get_system", "resolve_configs", "__version__",
]
