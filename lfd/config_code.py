"""Configs are data: a config lfd did not ship names no code to run.

Hydra instantiates what a config names under ``_target_`` in ``hydra.callbacks`` (and its launcher and
sweeper): a YAML file in a project's ``conf/`` or a ``--config-dir`` (``# @package _global_`` reaches
``hydra.*`` from any group, ``markers/mylab.yaml`` too) or an override on the command line could
otherwise make ``lfd`` call any importable function with arguments of its choosing (write a file, run a
shell). lfd itself instantiates no ``_target_``. So, before Hydra starts:

* a project's YAML file or a command-line override holding a ``_target_`` key or a ``hydra.callbacks``
  entry is refused, in one line naming the file (or the override) and the key;
* the composed config must have no ``hydra.callbacks`` and no ``_target_`` outside Hydra's own launcher
  and sweeper, whose targets must be Hydra's classes (``hydra._internal.*``, ``hydra_plugins.*``).

``--allow-config-code`` on the command line (docs/safety.md) turns these checks off for a config the
user wrote and trusts.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import yaml

from lfd.errors import ConfigError

ALLOW_FLAG = "--allow-config-code"
_HYDRA_PLUGIN_PREFIXES = ("hydra._internal.", "hydra_plugins.")
_HINT = f"lfd runs no code a config names; pass {ALLOW_FLAG} if you wrote this config and trust it"


def _walk(node: Any, path: tuple[str, ...] = ()) -> Iterator[tuple[tuple[str, ...], Any]]:
    if isinstance(node, dict):
        for k, v in node.items():
            yield (*path, str(k)), v
            yield from _walk(v, (*path, str(k)))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _walk(v, (*path, str(i)))


def _code_key(path: tuple[str, ...]) -> bool:
    """A key that makes Hydra import and call something: ``_target_`` anywhere, or a ``callbacks`` under
    a ``hydra`` key (at any depth: the package a file lands in is the file's choice)."""
    return path[-1] == "_target_" or (path[-1] == "callbacks" and "hydra" in path[:-1])


def check_files(dirs: list[Path]) -> None:
    """Refuse (ConfigError) a YAML file in a project's config folders that names code to run."""
    for d in dirs:
        for f in sorted(Path(d).rglob("*.yaml")):
            try:
                text = f.read_text(errors="replace")
                docs = list(yaml.safe_load_all(text))
            except (OSError, yaml.YAMLError):
                continue  # Hydra reports a broken file when it loads it
            for doc in docs:
                for path, v in _walk(doc):
                    if _code_key(path) and v not in (None, {}, []):
                        raise ConfigError(f"config error: {f}: key {'.'.join(path)} would make Hydra run code; {_HINT}")


def check_overrides(overrides: list[str]) -> None:
    """Refuse a command-line override that sets a ``_target_`` or a Hydra callback."""
    for o in overrides:
        key = o.lstrip("+~").split("=", 1)[0]
        parts = tuple(key.replace("/", ".").split("."))
        if "_target_" in parts or (parts[:2] == ("hydra", "callbacks")) or key.startswith("hydra/callbacks"):
            raise ConfigError(f"config error: override {o!r}: key {key} would make Hydra run code; {_HINT}")


def check_composed(cfg: dict) -> None:
    """The composed config (with its ``hydra`` node, resolved or not): no callbacks, no foreign targets."""
    hydra = cfg.get("hydra") or {}
    if hydra.get("callbacks"):
        raise ConfigError(
            f"config error: hydra.callbacks: {', '.join(map(str, hydra['callbacks']))}: "
            f"Hydra would run their code; {_HINT}"
        )
    for path, v in _walk(cfg):
        if path[-1] != "_target_":
            continue
        hydras_own = (
            path[:2] in (("hydra", "launcher"), ("hydra", "sweeper"))
            and isinstance(v, str)
            and v.startswith(_HYDRA_PLUGIN_PREFIXES)
        )
        if not hydras_own:
            raise ConfigError(f"config error: {'.'.join(path)}={v}: names code for Hydra to run; {_HINT}")


def take_allow_flag(argv: list[str]) -> bool:
    """Remove ``--allow-config-code`` from ``argv`` (Hydra does not know it); whether it was there."""
    found = ALLOW_FLAG in argv
    argv[:] = [a for a in argv if a != ALLOW_FLAG]
    return found
