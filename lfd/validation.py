"""One-line messages for pydantic validation errors: ``config error: <path>=<value>: <problem>``.

Shared by the registry (one implementation's section) and the config (the whole composed config);
what the registry knows (the implementations of a kind, where plugins were searched) is passed in,
so this module depends on neither.
"""

from __future__ import annotations

import difflib
import json
import typing
from collections.abc import Callable
from typing import Any

from pydantic import BaseModel, ValidationError


def _models_in(ann) -> list[type[BaseModel]]:
    """The pydantic models inside an annotation (plain, Optional, Annotated[Union[...]])."""
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        return [ann]
    return [m for a in typing.get_args(ann) for m in _models_in(a)]


def _walk(model: type[BaseModel] | None, loc: tuple) -> tuple[list[str], type[BaseModel] | None]:
    """Follow a pydantic error location: the dotted parts without union tags, and the model there."""
    parts: list[str] = []
    tagged: dict[str, type[BaseModel]] = {}
    for p in loc:
        if isinstance(p, str) and p in tagged:  # a discriminated union's tag: not part of the path
            model, tagged = tagged[p], {}
            continue
        parts.append(str(p))
        f = model.model_fields.get(p) if (model is not None and isinstance(p, str)) else None
        cands = _models_in(f.annotation) if f is not None else []
        if len(cands) == 1:
            model = cands[0]
        elif len(cands) > 1:
            tagged = {c.model_fields["name"].default: c for c in cands if "name" in c.model_fields}
        elif not isinstance(p, int):
            model = None
    return parts, model


def _lookup(raw: Any, loc: tuple) -> Any:
    node = raw
    for p in loc:
        if isinstance(node, dict) and p in node:
            node = node[p]
        elif isinstance(node, list) and isinstance(p, int) and p < len(node):
            node = node[p]
        else:
            continue
    return node


def format_validation_error(
    e: ValidationError,
    prefix: str = "",
    raw: dict | None = None,
    model: type[BaseModel] | None = None,
    options: Callable[[str], list[str] | None] = lambda kind: None,
    searched: str = "",
) -> str:
    """One line for the first error (+ how many more).

    ``model`` is the model that was validated, used to name the allowed keys; ``options(kind)``
    lists the implementations of a registry kind (None: not a kind), ``searched`` where plugins
    were looked for.
    """
    err = e.errors()[0]
    loc = tuple(err["loc"])
    parts, _ = _walk(model, loc)
    path = ".".join([prefix] * bool(prefix) + parts)
    etype, value = err["type"], err.get("input")
    if etype == "extra_forbidden":
        _, parent = _walk(model, loc[:-1])
        allowed = ", ".join(sorted(parent.model_fields)) if parent else "see the config"
        near = difflib.get_close_matches(str(loc[-1]), list(parent.model_fields), n=2, cutoff=0.6) if parent else []
        hint = f"; did you mean {' or '.join(near)}?" if near else ""
        msg = f"unknown key; allowed keys: {allowed}{hint}"
    elif etype in ("union_tag_invalid", "union_tag_not_found"):
        kind = parts[0] if parts else prefix
        avail = ", ".join(sorted(options(kind) or [])) if options(kind) is not None else "?"
        node = _lookup(raw or {}, loc)
        value = node.get("name") if isinstance(node, dict) else value
        path = f"{path}.name"
        msg = f"unknown implementation; available: {avail} (plugins searched in: {searched})"
    elif etype == "missing" and len(loc) == 1 and options(str(loc[0])) is not None:
        avail = ", ".join(sorted(options(str(loc[0])) or []))
        msg = f"no implementation selected; choose one of: {avail}"
    elif etype == "missing":
        msg = "required field missing"
    else:
        msg = err["msg"].removeprefix("Value error, ")
    shown = "" if etype == "missing" or isinstance(value, dict) else f"={json.dumps(value, default=str)}"
    if len(shown) > 80:
        shown = shown[:77] + "..."
    more = len(e.errors()) - 1
    tail = f" (+{more} more error{'s' if more > 1 else ''})" if more > 0 else ""
    return f"config error: {path}{shown}: {msg}{tail}"
