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


def composed(group: str, option: str) -> dict:
    """The section that Hydra composes for ``group=option`` (the node generated from the model, or
    the group's yaml), as a plain dict."""
    from omegaconf import OmegaConf

    from lfd import app

    app.discover(["plugins"])
    return OmegaConf.to_container(app._compose([f"{group}={option}"]), resolve=True)[group]
