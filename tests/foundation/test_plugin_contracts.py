"""Every kind's contract holds for a plugin: its params extend the kind's base (checked when it registers)
and what it returns is checked where the stage receives it, each in one line naming the plugin."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

from lfd import registry
from lfd.plugin_checks import PluginOutputError

REGRESSOR_ON_PLAIN_PARAMS = """
from lfd.registry import Params, register

class RParams(Params):
    k: int = 3

@register("regressor", "plain")
class R:
    def __init__(self, params): self.params = params
    def fit(self, demos, seed=0): return self
    def predict(self, t): return None
    def model_arrays(self): return {}
"""

WRONG_RETURNS = """
import numpy as np
from lfd.control.adaptation import Adaptation, AdaptationParams
from lfd.control.controllers import ControllerParams
from lfd.placement.optimisers import GridParams
from lfd.registry import Params, register

@register("adaptation", "arr", AdaptationParams)
class Arr(Adaptation):
    def __call__(self, obs):
        return np.zeros(6)  # not a Command

@register("controller", "short", ControllerParams)
class Short:
    needs_tool = False
    def __init__(self, params): self.params = params
    def reset(self, ref): pass
    def __call__(self, k, s): return np.zeros(3)

@register("calibration", "bare", Params)
class Bare:
    def __init__(self, params): self.params = params
    def __call__(self, model, q_task, T_R_S_nominal, robot, rng): return np.zeros(7)

@register("base_optimiser", "tuple", GridParams)
class Tup:
    def __init__(self, params): self.params = params
    def optimise(self, problem, rng, log=None): return (np.zeros(3), 1.0)
"""


def _discover(tmp_path, name, src):
    (tmp_path / name).write_text(textwrap.dedent(src))
    registry.discover([tmp_path])


@pytest.mark.parametrize(
    "kind, base",
    [
        ("regressor", "lfd.stats.regressors.CommonParams"),
        ("controller", "lfd.control.controllers.ControllerParams"),
        ("adaptation", "lfd.control.adaptation.AdaptationParams"),
        ("base_optimiser", "lfd.placement.optimisers.PlacementCriteria"),
    ],
)
def test_params_that_do_not_extend_the_kinds_base_are_refused_at_registration(tmp_path, kind, base):
    methods = {
        "regressor": ["fit", "predict", "model_arrays"],
        "controller": ["reset", "__call__"],
        "adaptation": ["reset", "__call__"],
        "base_optimiser": ["optimise"],
    }[kind]
    body = "".join(f"    def {m}(self, *a): pass\n" for m in methods)
    src = f"from lfd.registry import Params, register\n\n@register({kind!r}, 'p', Params)\nclass P:\n{body}"
    with pytest.raises(registry.PluginError) as e:
        _discover(tmp_path, "p.py", src)
    msg = str(e.value)
    assert "\n" not in msg and f"{kind} 'p'" in msg and f"must extend {base}" in msg and "p.py" in msg


def test_a_regressor_on_plain_params_is_refused_before_it_runs(tmp_path):
    with pytest.raises(
        registry.PluginError,
        match=r"regressor 'plain' \(R\): its params .* must extend "
        r"lfd\.stats\.regressors\.CommonParams",
    ):
        _discover(tmp_path, "plain.py", REGRESSOR_ON_PLAIN_PARAMS)


def test_wrong_return_types_end_in_one_line(tmp_path):
    _discover(tmp_path, "wrong.py", WRONG_RETURNS)

    class State:
        q = np.zeros(7)

    cases = [
        (
            registry.build("adaptation", {"name": "arr"}),
            (None,),
            "adaptation 'arr': __call__(obs) returned ndarray; expected a lfd.control.adaptation.Command",
        ),
        (
            registry.build("controller", {"name": "short"}),
            (0, State()),
            "controller 'short': __call__(k, state) returned torques of shape (3,); expected (7,)",
        ),
        (
            registry.build("calibration", {"name": "bare"}),
            (None,) * 5,
            "calibration 'bare': __call__ returned ndarray; expected a tuple (lfd.types.Calibration, info dict)",
        ),
    ]
    for obj, args, want in cases:
        with pytest.raises(PluginOutputError) as e:
            obj(*args)
        assert want in str(e.value) and "wrong.py" in str(e.value) and "\n" not in str(e.value)
    opt = registry.build("base_optimiser", {"name": "tuple"})
    with pytest.raises(
        PluginOutputError,
        match="base_optimiser 'tuple': optimise returned tuple; expected a lfd.placement.optimisers.OptimiseResult",
    ):
        opt.optimise(None, np.random.default_rng(0))
    assert type(registry.build("adaptation", {"name": "arr"})).__name__ == "Arr", (
        "the checked instance keeps its class name"
    )
