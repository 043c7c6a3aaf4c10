"""Shared test helpers."""

from pathlib import Path
from types import SimpleNamespace

from lfd.artefacts import ArtefactStore
from lfd.stage import Context


def default_sections() -> dict:
    """Every plain section (task, markers, robot, replay, ...) at its model's defaults, the default
    demos and no adaptation: what a stage reads besides its own sections, as a composed config has it."""
    from lfd import registry

    registry.load_builtins()
    return {
        **{name: model() for name, model in registry.sections().items()},
        "task": registry.validate_section("task", {"name": "box_in_box"}),
        "demos": registry.validate_section("demos", {"name": "synthetic"}),
        "adaptation": registry.validate_section("adaptation", {"name": "none"}),
    }


def stage_context(run_dir, seed: int = 0, **sections) -> Context:
    """A real pipeline Context for calling one stage function directly: the config sections given
    (validated sections or plain objects) over ``default_sections()``, no plugins, no progress bars."""
    run_dir = Path(run_dir)
    cfg = SimpleNamespace(
        **{
            **default_sections(),
            "seed": seed,
            "progress": False,
            "cache_dir": str(run_dir / "cache"),
            "plugin_dirs": [],
            **sections,
        }
    )
    return Context(cfg, run_dir, ArtefactStore(run_dir))


def composed(group: str, option: str) -> dict:
    """The section that Hydra composes for ``group=option`` (the node generated from the model, or
    the group's yaml), as a plain dict."""
    from omegaconf import OmegaConf

    from lfd import composition

    composition.discover(["plugins"])
    return OmegaConf.to_container(composition.compose([f"{group}={option}"]), resolve=True)[group]
