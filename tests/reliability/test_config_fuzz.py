"""Bad config values a user can type: every one is a one-line ConfigError (exit 2), never a
traceback from deep inside a stage. In process (Hydra compose + pydantic validation, as ``lfd``
does before anything runs)."""

from __future__ import annotations

import math
import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

PATH_KEYS = {"run_dir", "cache_dir", "plugin_dirs", "robot.urdf"}


@pytest.fixture(scope="module")
def defaults():
    from lfd.composition import compose_checked, discover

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


TOKENS = [
    "-1",
    "0",
    "-0.0",
    "1e9",
    "abc",
    "null",
    "[]",
    "[1,2]",
    "{a: 1}",
    "nan",
    "inf",
    "-inf",
    "''",
    "true",
    "1e-300",
    "99999999999999999999",
    "[nan]",
    "'1 m'",
]


@settings(max_examples=25, deadline=None)
@given(data=st.data())
def test_random_overrides_fail_only_with_one_line_config_errors(defaults, data):
    from lfd.composition import compose_checked, discover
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

    from lfd.composition import validate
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


# count, rate, size and duration fields: a value no machine can hold is refused before anything runs
SIZE_KEY = re.compile(
    r"(^|\.)(n_\w+|\w*_hz|threads|workers|iterations|max_iter|n[xy]|substeps|\w*frames|refine_rounds"
    r"|refine_popsize|\w*_points|n_basis|duration|\w*_s)$"
)


def test_out_of_range_counts_rates_and_sizes_are_refused(defaults):
    import copy

    from lfd.composition import discover, validate
    from lfd.errors import ConfigError

    discover(["plugins"])
    dumped, leaves = defaults
    keys = [
        k for k, v in leaves.items() if SIZE_KEY.search(k) and isinstance(v, (int, float)) and not isinstance(v, bool)
    ]
    assert {
        "replay.n_trials",
        "calibration.n_poses",
        "solver.threads",
        "regressor.rate_hz",
        "regressor.n_components",
    } <= set(keys)
    accepted = []
    for k in keys:  # on the composed dict (pydantic, as lfd validates; the typed strings: the random tests)
        for bad in (1e9, 10**20):
            d = copy.deepcopy(dumped)
            _set(d, k, bad)
            try:
                validate(d)
                accepted.append(f"{k}={bad}")
            except ConfigError as e:
                msg = str(e)
                assert "\n" not in msg and msg.startswith(f"config error: {k}="), msg
    assert accepted == []


@settings(max_examples=20, deadline=None)
@given(data=st.data())
def test_random_huge_values_are_refused(defaults, data):
    from lfd.composition import compose_checked, discover
    from lfd.errors import ConfigError

    discover(["plugins"])
    _, leaves = defaults
    keys = sorted(
        k for k, v in leaves.items() if SIZE_KEY.search(k) and isinstance(v, (int, float)) and not isinstance(v, bool)
    )
    key = data.draw(st.sampled_from(keys))
    value = data.draw(st.integers(min_value=10**6, max_value=10**30))
    with pytest.raises(ConfigError) as e:
        compose_checked([f"{key}={value}"])
    assert "\n" not in str(e.value) and key in str(e.value)
