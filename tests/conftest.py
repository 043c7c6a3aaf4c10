import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.fixture
def lfd_cli():
    """The installed ``lfd`` console script of this environment."""
    exe = Path(sys.executable).with_name("lfd")
    assert exe.exists(), f"{exe} missing: install the package (make test does)"
    return str(exe)


def pytest_configure(config):
    # Property tests are derandomised by default, so a CI run cannot turn red by the draw of a new
    # example; HYPOTHESIS_PROFILE=explore draws fresh examples on every run (for bug hunting).
    from hypothesis import settings

    settings.register_profile("ci", derandomize=True, print_blob=True)
    settings.register_profile("explore", derandomize=False, print_blob=True)
    settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

    # Register the built-ins once: modules register on first import only, so the per-test
    # snapshot below must already contain them.
    from lfd.composition import discover

    discover([])


@pytest.fixture(autouse=True)
def _isolated_registry():
    """Each test sees the registry as it found it: plugins a test registers do not leak."""
    from lfd import registry

    saved = {k: dict(v) for k, v in registry._REGISTRY.items()}
    searched = list(registry._SEARCHED)
    modules = {m for m in sys.modules if m.startswith(registry.PLUGIN_MODULE_PREFIX)}
    yield
    for k, v in saved.items():
        registry._REGISTRY[k].clear()
        registry._REGISTRY[k].update(v)
    registry._SEARCHED[:] = searched
    # a plugin file imported by this test is forgotten with its registrations: the next test that
    # discovers it imports (and registers) it again
    for m in [m for m in sys.modules if m.startswith(registry.PLUGIN_MODULE_PREFIX) and m not in modules]:
        del sys.modules[m]
