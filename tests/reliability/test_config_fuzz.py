"""Bad config values a user can type: every one is a one-line ConfigError (exit 2), never a
traceback from deep inside a stage. In process (Hydra compose + pydantic validation, as ``lfd``
does before anything runs)."""
from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

PATH_KEYS = {"run_dir", "cache_dir", "plugin_dirs", "robot.urdf"}


@pytest.fixture(scope="module")
def defaults():
    from lfd.app import compose_checked, discover

    discover(["plugins"])
    dumped = compose_checked([]).model_dump(mode="json")
    leaves: dict[str, object] = {}

    def walk(o, path):
        if isinstance(o, dict):
            for k, v in o.items():
                walk(v, path + [k])
        else:
            leaves[".".join(path)] = o

    walk(dumped, [])
    return dumped, leaves


TOKENS = ["-1", "0", "-0.0", "1e9", "abc", "null", "[]", "[1,2]", "{a: 1}", "nan", "inf", "-inf", "''", "true",
          "1e-300", "99999999999999999999", "[nan]", "'1 m'"]


@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_random_overrides_fail_only_with_one_line_config_errors(defaults, data):
    from lfd.app import compose_checked, discover
    from lfd.errors import ConfigError

    discover(["plugins"])
    _, leaves = defaults
    key = data.draw(st.sampled_from(sorted(k for k in leaves if k not in PATH_KEYS)))
    tok = data.draw(st.sampled_from(TOKENS))
    try:
        compose_checked([f"{key}={tok}"])
    except ConfigError as e:
        msg = str(e)
        assert "\n" not in msg and msg.startswith("config error: ")
        assert key.split(".")[0] in msg, msg  # names (at least) the section of the bad key


def _set(d: dict, dotted: str, value):
    node = d
    *head, last = dotted.split(".")
    for k in head:
        node = node[k]
    node[last] = value


def test_float_fields_reject_nan_and_inf(defaults):
    import copy

    from lfd.app import validate
    from lfd.errors import ConfigError

    dumped, leaves = defaults
    floats = [k for k, v in leaves.items() if isinstance(v, float) and k not in PATH_KEYS]
    assert len(floats) > 50
    accepted = []
    for k in floats:
        for bad in (math.nan, math.inf, -math.inf):
            d = copy.deepcopy(dumped)
            _set(d, k, bad)
            try:
                validate(d)
                accepted.append(f"{k}={bad}")
            except ConfigError as e:
                assert "\n" not in str(e)
    assert accepted == []
