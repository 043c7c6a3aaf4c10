"""The words of an ``lfd`` command line: its config overrides, a flag's value, the concrete jobs of a sweep.

Pure functions of the argument list (nothing composed, nothing imported of the pipeline): the command
(``lfd.app``) and its fast paths (``lfd.cli_help``) read the command line through them.
"""

from __future__ import annotations

import itertools

from hydra.core.override_parser.overrides_parser import OverridesParser

# Hydra's command-line flags that take a value (the value is not an override).
_VALUE_FLAGS = ("--config-dir", "-cd", "--config-name", "-cn", "--config-path", "-cp", "--experimental-rerun")


def overrides_of(argv: list[str]) -> list[str]:
    """The config overrides of a command line (``key=value``, ``+key=value``, ``~key``), without
    Hydra's flags, their values and Hydra's own ``hydra.*`` settings."""
    out, skip = [], False
    for a in argv:
        if skip:
            skip = False
        elif a in _VALUE_FLAGS:
            skip = True
        elif not a.startswith("-") and ("=" in a or a.startswith("~")) and not a.lstrip("~+").startswith("hydra"):
            out.append(a)
    return out


def is_multirun(argv: list[str]) -> bool:
    """Whether the command line asks Hydra for a multirun (``-m`` / ``--multirun``)."""
    return "-m" in argv or "--multirun" in argv


def flag_value(argv: list[str], *names: str) -> str | None:
    for i, a in enumerate(argv):
        for n in names:
            if a == n and i + 1 < len(argv):
                return argv[i + 1]
            if a.startswith(n + "="):
                return a[len(n) + 1 :]
    return None


def expand_sweeps(overrides: list[str], limit: int = 64) -> list[list[str]]:
    """The concrete override lists a multirun would launch (at most ``limit``), for preflight."""
    parsed = OverridesParser.create().parse_overrides(overrides)
    axes = []
    for o in parsed:
        key = o.get_key_element()
        if o.is_sweep_override():
            axes.append([f"{key}={v}" for v in o.sweep_string_iterator()])
        elif o.is_delete():  # ``~key`` or ``~key=value`` (deletes only when the value matches)
            axes.append([key if o.value() is None else f"{key}={o.get_value_element_as_str()}"])
        else:
            axes.append([f"{key}={o.get_value_element_as_str()}"])
    return [list(c) for c in itertools.islice(itertools.product(*axes), limit)]
