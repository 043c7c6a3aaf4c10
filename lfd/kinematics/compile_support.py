"""Whether torch.compile can build the solver step here, and its one-line messages (no torch import).

Kept apart from the torch backends so that choosing a backend, and every command that only composes a
config, does not import torch.
"""

from __future__ import annotations

import os
import sys

_SAID: set[str] = set()


def say_once(line: str) -> None:
    """``line`` on stderr the first time this process says it."""
    if line not in _SAID:
        _SAID.add(line)
        print(line, file=sys.stderr, flush=True)


def first_line(e: BaseException) -> str:
    """The exception's type and the first line of its message (at most 160 characters)."""
    lines = [ln.strip() for ln in str(e).splitlines() if ln.strip()]
    return f"{type(e).__name__}: {lines[0][:160]}" if lines else type(e).__name__


def compile_unavailable() -> str | None:
    """Why torch.compile cannot build the step on this machine, or None when it may."""
    if os.environ.get("LFD_NO_COMPILE", "").strip() not in ("", "0"):
        return "LFD_NO_COMPILE is set"
    try:
        from torch._inductor.cpp_builder import get_cpp_compiler

        get_cpp_compiler()
    except ImportError:
        return None  # another torch layout: let the compile itself decide
    except Exception as e:  # noqa: BLE001  (inductor raises its own types)
        return f"no C++ compiler for torch inductor ({first_line(e)})"
    return None
