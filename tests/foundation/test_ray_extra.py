"""The ``ray`` extra is one consistent set with the core dependencies: the Hydra Ray launcher pins
``cloudpickle<3`` while joblib 1.6 (the parallel launcher's) needs ``cloudpickle>=3``, so the extra must
hold joblib to a release that does not, and still one scikit-learn and the joblib launcher accept.

pip resolves the extra this way today (``pip install --dry-run -e ".[ray]"`` picks joblib 1.5.3 and
cloudpickle 2.2.1); with the pins written down, an install that already has joblib 1.6 is moved back
instead of being reported as conflicting. ``tests/foundation/test_cli.py`` runs the joblib launcher.
"""

from __future__ import annotations

import importlib.metadata as md
import tomllib
from pathlib import Path

from packaging.requirements import Requirement

# hydra-ray-launcher 1.2.2's METADATA (not installed here): Requires-Dist: cloudpickle<3
RAY_LAUNCHER_CLOUDPICKLE = Requirement("cloudpickle<3")
JOBLIB_NEEDING_CLOUDPICKLE_3 = "1.6.0"  # the first joblib that depends on cloudpickle>=3 instead of vendoring it
JOBLIB_VENDORING = "1.5.3"  # the last that vendors it


def _extra(name: str) -> dict[str, Requirement]:
    proj = tomllib.loads((Path(__file__).resolve().parents[2] / "pyproject.toml").read_text())["project"]
    return {r.name: r for r in map(Requirement, proj["optional-dependencies"][name])}


def _requires(dist: str, on: str) -> Requirement | None:
    reqs = [Requirement(r) for r in md.requires(dist) or []]
    return next((r for r in reqs if r.name == on and not r.marker), None)


def test_the_ray_extra_pins_joblib_and_cloudpickle_consistently():
    ray = _extra("ray")
    assert "hydra-ray-launcher" in ray and {"joblib", "cloudpickle"} <= set(ray), "the extra names the pinned set"
    joblib, cloudpickle = ray["joblib"].specifier, ray["cloudpickle"].specifier
    assert not joblib.contains(JOBLIB_NEEDING_CLOUDPICKLE_3), (
        "joblib 1.6 needs cloudpickle>=3: the Ray launcher forbids it"
    )
    assert joblib.contains(JOBLIB_VENDORING) and cloudpickle.contains("2.2.1")
    assert RAY_LAUNCHER_CLOUDPICKLE.specifier.contains("2.2.1") and not cloudpickle.contains("3.0.0")
    # what this environment's joblib 1.6 says it needs is what the extra steers clear of
    if md.version("joblib") == JOBLIB_NEEDING_CLOUDPICKLE_3:
        need = _requires("joblib", "cloudpickle")
        assert need is not None and not need.specifier.contains("2.2.1")
    # the joblib release the extra allows satisfies scikit-learn and the joblib launcher as installed
    for dist in ("scikit-learn", "hydra-joblib-launcher"):
        need = _requires(dist, "joblib")
        assert need is None or need.specifier.contains(JOBLIB_VENDORING), f"{dist} needs {need}"
