"""Plugin sources the foundation tests drop into folders, entry points and plugins/."""

TINY_DEMOS = '''
import numpy as np
from lfd.stage import StageResult
from lfd.registry import Params, register
from lfd.types import MarkerRecording
from pydantic import Field


class TinyParams(Params):
    n: int = Field(3, ge=1)
    scale: float = 1.0


@register("demos", "tiny", TinyParams)
class Tiny:
    """A demos source that makes n random frames of one marker: enough to drive the runner."""

    def __init__(self, params):
        self.p = params

    def __call__(self, ctx):
        x = self.p.scale * ctx.rng("demos").normal(size=(self.p.n, 1, 3))
        rec = MarkerRecording("trial_00", np.arange(self.p.n, dtype=float), ["A"], x)
        return StageResult({"recordings": [rec]}, {"n": self.p.n, "mean": float(x.mean())})
'''

ENTRY_POINT_MODULE = """
from lfd.control.controllers import ControllerParams
from lfd.registry import register


class EpParams(ControllerParams):
    gain: float = 2.0


@register("controller", "from_entry_point", EpParams)
class FromEntryPoint:
    needs_tool = False

    def __init__(self, params):
        self.params = params

    def reset(self, ref):
        self.ref = ref

    def __call__(self, k, state):
        return self.params.gain * (self.ref.q_t[k] - state.q)
"""
