"""Shared test helpers."""
from pathlib import Path
from types import SimpleNamespace

from lfd.artefacts import ArtefactStore
from lfd.stage import Context


def stage_context(run_dir, seed: int = 0, **sections) -> Context:
    """A real pipeline Context for calling one stage function directly, with only the config
    sections that stage reads (validated sections or plain objects), no progress bars."""
    run_dir = Path(run_dir)
    cfg = SimpleNamespace(seed=seed, progress=False, cache_dir=str(run_dir / "cache"), **sections)
    return Context(cfg, run_dir, ArtefactStore(run_dir))
