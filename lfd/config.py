"""Typed configuration: the root pydantic model built from the registry after plugin discovery.

Hydra composes ``conf/``; the resulting plain dict is validated here before any stage runs.
Every registry kind becomes a discriminated union on ``name``; plain sections (``task``,
``robot``, ...) register their model with ``registry.register_section``.  Errors come out as one line:
the dotted path, the bad value and what is allowed.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, ValidationError, create_model

from lfd import registry
from lfd.errors import ConfigError
from lfd.summary_keys import renamed_config_key
from lfd.validation import format_validation_error as _format


class GlobalConfig(BaseModel):
    """Top-level keys that are not stage sections."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
    seed: int = Field(0, ge=0, description="every random draw of every stage derives from it")
    stages: list[str] = Field(
        description="the stages to run (default: all); the others are read from run_dir when needed"
    )
    resume: bool = Field(False, description="true: reuse the latest earlier run's finished stages")
    run_dir: str | None = Field(
        None, description="a run directory: reuse its finished stages, write there (null: a new outputs/... folder)"
    )
    cache_dir: str = Field("~/.cache/lfd", description="synthetic demonstrations are generated once and kept here")
    plugin_dirs: list[str] = Field(
        [registry.DEFAULT_PLUGIN_DIR], description="folders whose *.py files register implementations"
    )
    progress: bool = Field(True, description="progress bars (on a terminal only)")


def _union(kind: str):
    models = [e.params for e in registry.entries(kind).values()]
    if not models:
        return None
    if len(models) == 1:
        return models[0]
    return Annotated[Union[tuple(models)], Field(discriminator="name")]  # noqa: UP007 (a union of a runtime tuple)


def root_model(stages: Sequence[str]) -> type[BaseModel]:
    """The root model for the current registry (call after ``registry.discover``) and a pipeline
    of the stages named ``stages`` (the default runs them all)."""
    fields: dict[str, Any] = {
        "stages": (
            list[Literal[tuple(stages)]],
            Field(list(stages), description=GlobalConfig.model_fields["stages"].description),
        ),  # type: ignore[valid-type]
    }
    for kind in registry.KINDS:
        u = _union(kind)
        if u is not None:
            fields[kind] = (u, ...)
    for name, model in registry.sections().items():
        fields[name] = (model, model())  # sections have defaults for every field
    return create_model("LfdConfig", __base__=GlobalConfig, **fields)


def format_validation_error(
    e: ValidationError, prefix: str = "", raw: dict | None = None, model: type[BaseModel] | None = None
) -> str:
    """One line: ``config error: <path>=<value>: <problem>`` for the first error (+ how many more).

    ``model`` is the model that was validated, used to list allowed keys.
    """
    return _format(e, prefix=prefix, raw=raw, model=model, options=registry.options, searched=registry.searched())


def validate(raw: dict, stages: Sequence[str]) -> BaseModel:
    """Validate a composed config dict (``OmegaConf.to_container(cfg, resolve=True)``) for a
    pipeline of the stages named ``stages``."""
    raw = {k: v for k, v in raw.items() if k != "hydra"}
    if msg := renamed_config_key(raw):  # before pydantic: its line would name the section, not the key
        raise ConfigError(f"config error: {msg}")
    Model = root_model(stages)
    try:
        cfg = Model.model_validate(raw)
    except ValidationError as e:
        raise ConfigError(format_validation_error(e, raw=raw, model=Model)) from None
    for name in type(cfg).model_fields:  # checks across sections: a section says why it cannot work with the others
        check = getattr(getattr(cfg, name), "composition_error", None)
        if callable(check) and (msg := check(cfg)):
            raise ConfigError(f"config error: {name}: {msg}")
    return cfg


def config_hash(obj: Any) -> str:
    """Stable short hash of any JSON-able value (a config section, a list of sections ...)."""
    if isinstance(obj, BaseModel):
        obj = obj.model_dump(mode="json")
    blob = json.dumps(obj, sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:16]
