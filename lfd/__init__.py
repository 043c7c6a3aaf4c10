"""lfd: robot learning from demonstration with a sensorized, motion-captured hand-held gripper.

The Python API (``lfd.compose``, ``lfd.run``, ``lfd.load_run``, the building blocks) lives in
:mod:`lfd.api`; it is imported on first use, so ``import lfd`` stays light.
"""

__version__ = "0.1.0"

_API = (
    "discover",
    "compose",
    "run",
    "load_run",
    "RunResult",
    "build",
    "options",
    "reference",
    "fit_gmr",
    "solve_pmp",
    "place",
    "replay_trial",
)


def __getattr__(name: str):
    if name in _API:
        from lfd import api

        return getattr(api, name)
    raise AttributeError(f"module 'lfd' has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *_API])
