import copy

import pytest

from cpvt_env.config import load_config


@pytest.fixture(scope="session", autouse=True)
def _own_cache_home(tmp_path_factory):
    """The commands' default cache ($XDG_CACHE_HOME/cpvt_env: passive runs, fits) in this test
    session's own directory: tests neither read nor fill the user's cache."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("XDG_CACHE_HOME", str(tmp_path_factory.mktemp("xdg_cache")))
        yield


@pytest.fixture(scope="session")
def en_cat():
    return load_config("catenary", "en50318")


@pytest.fixture(scope="session")
def en_pan():
    return load_config("pantograph", "en50318")


@pytest.fixture(scope="session")
def sim_default():
    return load_config("simulation", "default")


def modified(cfg, **changes):
    """Deep copy of a config with dotted keys replaced, e.g. modified(c, **{"spans.number": 3})."""
    out = copy.deepcopy(cfg)
    for dotted, value in changes.items():
        node = out
        *path, last = dotted.split(".")
        for k in path:
            node = node[k]
        node[last] = value
    return out
