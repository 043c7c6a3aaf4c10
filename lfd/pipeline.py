"""The pipeline runner: stages in order, each cached in the artefact store by its config hash.

The runner knows the stage contract (``lfd.stage``) only: its caller hands it the stage specs
(``lfd.stages.SPECS`` for the ``lfd`` command and the API, a test's own stages in tests).

A stage's hash covers the config sections it reads, the seed and the hashes of the stages it
consumes, so changing the filter redoes the filter and everything downstream, nothing upstream.
"""

from __future__ import annotations

import copy
import json
import sys
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel
from tqdm.auto import tqdm

from lfd import plugin_checks, registry
from lfd.artefacts import ArtefactStore
from lfd.config import config_hash
from lfd.errors import LfdError
from lfd.progress import job_prefix, to_log_files
from lfd.safe_io import write_bytes
from lfd.stage import Context, StageResult, StageSpec
from lfd.summary_keys import CONFIG_RENAMED, upgrade
from lfd.summary_table import format_table

# Settings that change how a stage runs, not what it produces: left out of the config hashes, so
# e.g. ``replay.workers=1`` reuses a result computed with 2 workers (checked bit-identical).
EXECUTION_ONLY = ("replay.workers",)
# Options added after results were cached, each with the setting that does what lfd did before it: there
# the option is left out of the stage hashes, so every earlier run's results and caches stay valid.
# A dict gives the items a section holds then, a value the option's own (figures on: the placement wrote them).
NEUTRAL_WHERE = {"task.release": {"mode": "planned"}, "base_optimiser.figures": True}
# Keys of a section that only some of the stages reading the section use: the others' hashes leave them out
# (the robot's release rule changes the replay, not the demonstrations, the filter or the placement).
ONLY_FOR = {"task.release": ("replay", "analysis")}
FIRST_NAMES = {new: old for old, new in CONFIG_RENAMED.items()}  # today's config key -> the name it was hashed under


def _as_first_named(dumped: dict) -> dict:
    """``dumped`` with each renamed key (``CONFIG_RENAMED``) back under its first name (``upgrade`` the other
    way): a rename changes no result, so it leaves every stage's hash, and the caches and runs made before
    it, as they were."""
    return upgrade(dumped, FIRST_NAMES)


def _without(dumped: dict, dotted: Iterable[str]) -> dict:
    out = copy.deepcopy(dumped)
    for key in dotted:
        *head, last = key.split(".")
        node = out
        for h in head:
            node = node.get(h) if isinstance(node, dict) else None
        if isinstance(node, dict):
            node.pop(last, None)
    return out


def _holds(dumped: dict, dotted: str, at) -> bool:
    node = dumped
    for h in dotted.split("."):
        node = node.get(h) if isinstance(node, dict) else None
    if not isinstance(at, dict):
        return node == at
    return isinstance(node, dict) and all(node.get(k) == v for k, v in at.items())


def _neutral(dumped: dict) -> list[str]:
    """The added options of ``dumped`` (a config's JSON dump) that are at their earlier behaviour."""
    return [k for k, at in NEUTRAL_WHERE.items() if _holds(dumped, k, at)]


def stage_hashes(cfg: BaseModel, specs: Iterable[StageSpec]) -> dict[str, str]:
    """Each stage's config hash: the sections it reads, the seed and the hashes of the stages it needs."""
    dumped = _as_first_named(cfg.model_dump(mode="json"))
    dumped = _without(dumped, (*EXECUTION_ONLY, *_neutral(dumped)))
    hashes: dict[str, str] = {}
    for s in specs:
        own = _without({k: dumped.get(k) for k in s.reads}, [k for k, users in ONLY_FOR.items() if s.name not in users])
        hashes[s.name] = config_hash(
            {
                "stage": s.name,
                "seed": dumped["seed"],
                "config": own,
                "upstream": {u: hashes.get(u) for u in (*s.needs, *s.uses)},
            }
        )
    return hashes


def _print(line: str) -> None:
    # stage lines arrive as they happen, also when stdout is a pipe; a multirun job's carry its number
    # one write per message: parallel jobs share the pipe, and an unbuffered stream (loky workers)
    # would otherwise let another job's line in between a line and its newline
    text = "\n".join((job_prefix() + s).rstrip() for s in line.split("\n")) + "\n"
    sys.stdout.write(text)
    sys.stdout.flush()
    to_log_files(line)


def run(
    cfg: BaseModel, run_dir: str | Path, specs: tuple[StageSpec, ...], *, echo: Callable[[str], None] = _print
) -> dict:
    """Run the configured stages of ``specs`` (in their order); reuse every finished stage whose config
    hash matches."""
    run_dir = Path(run_dir)
    store = ArtefactStore(run_dir)
    wanted = [s for s in specs if s.name in cfg.stages]
    by_name = {s.name: s for s in specs}
    hashes = stage_hashes(cfg, specs)
    dumped = cfg.model_dump(mode="json")
    summary: dict[str, Any] = {
        "config_hash": config_hash(_without(dumped, _neutral(dumped))),
        "run_dir": str(run_dir),
        "stages": {},
    }
    ctx = Context(cfg, run_dir, store, summary)
    loaded: dict[str, dict[str, Any]] = {}

    def artefacts_of(name: str) -> dict[str, Any]:
        if name not in loaded:
            if not store.is_done(name, hashes[name]):
                raise LfdError(
                    f"stage '{name}' is needed but {store.root / name} holds no finished result "
                    f"for this config (hash {hashes[name]}); add '{name}' "
                    "to stages or point run_dir at a run that has it"
                )
            loaded[name] = store.load(name, hashes[name])
            reused(name)
        return loaded[name]

    def reused(name: str) -> None:
        """An input taken from the run dir, and what it was made from, belong to this result's summary."""
        m = store.manifest(name, hashes[name])
        if name in summary["stages"] or m is None:
            return
        summary["stages"][name] = {"seconds": m["seconds"], "cached": True, "config_hash": hashes[name]}
        summary[name] = m["summary"]
        for up in by_name[name].needs:
            reused(up)

    bar = tqdm(
        total=len(wanted),
        desc="lfd",
        unit="stage",
        leave=False,
        disable=None if (cfg.progress and echo is _print) else True,
    )
    if not bar.disable:

        def echo(s: str) -> None:  # keep the stage lines above the bar
            bar.write(job_prefix() + s)
            to_log_files(s)

    for spec in wanted:
        bar.set_postfix_str(spec.name)
        bar.update(0)
        h = hashes[spec.name]
        if not spec.cache:  # the report stage: everything before it has finished, publish it first
            publish(ctx, specs)
        if spec.cache and store.is_done(spec.name, h):
            m = store.manifest(spec.name, h)
            summary["stages"][spec.name] = {"seconds": m["seconds"], "cached": True, "config_hash": h}
            summary[spec.name] = m["summary"]
            echo(f"[lfd] {spec.name:<12} cached ({h})")
            bar.update(1)
            continue
        inputs = {u: artefacts_of(u) for u in spec.needs}
        inputs |= {u: artefacts_of(u) for u in spec.uses if u in summary["stages"]}  # those that ran or were reused
        echo(f"[lfd] {spec.name:<12} running ...")
        t0 = time.perf_counter()
        ctx.stage, ctx.stage_hash = spec.name, h
        try:
            result: StageResult = spec.func(ctx, inputs)
        except plugin_checks.PluginOutputError as e:
            raise plugin_checks.PluginOutputError(f"stage {spec.name}: {e}") from None
        except LfdError:
            raise
        except SystemExit as e:  # sys.exit or os._exit in a stage (a plugin's, lfd.exit_guard): nothing is stored
            raise LfdError(
                f"stage {spec.name}: {getattr(e, 'call', 'sys.exit')}({e.code!r}) was called inside the stage "
                f"(by a plugin?); the stage did not finish and nothing was stored"
            ) from None
        except Exception as e:  # raised inside a plugin: one line naming it, its file, line and stage
            line = plugin_checks.attribute(e, spec.name, registry.plugin_entries())
            if line is None:
                raise
            raise line from e
        finally:
            ctx.stage = ctx.stage_hash = None
        seconds = time.perf_counter() - t0
        store.save(
            spec.name,
            result.artefacts,
            config={k: dumped.get(k) for k in spec.reads},
            config_hash=h,
            summary=result.summary,
            seconds=seconds,
            figures=result.figures,
        )
        loaded[spec.name] = result.artefacts
        summary["stages"][spec.name] = {"seconds": round(seconds, 3), "cached": False, "config_hash": h}
        summary[spec.name] = result.summary
        echo(f"[lfd] {spec.name:<12} done in {seconds:.2f} s")
        bar.update(1)
    bar.close()
    publish(ctx, specs)
    write_summary(run_dir, summary)
    echo("\n" + format_table(summary) + f"\n\nrun directory: {run_dir}")
    return summary


def publish(ctx: Context, specs: Iterable[StageSpec]) -> None:
    """Copy the figures of every stage of this run to run_dir/figures/ (once all have finished)."""
    # reused inputs were added when loaded: list the stages in pipeline order
    order = [s.name for s in specs]
    ctx.summary["stages"] = dict(
        sorted(ctx.summary["stages"].items(), key=lambda kv: order.index(kv[0]) if kv[0] in order else len(order))
    )
    figures: list[str] = []
    for stage, info in ctx.summary["stages"].items():
        figures += ctx.store.publish_figures(stage, info["config_hash"])
    ctx.figures = list(dict.fromkeys(figures))


def write_summary(run_dir: Path, summary: dict) -> Path:
    """run_dir/summary.json, written atomically (numpy values as plain JSON)."""
    return write_bytes(run_dir, "summary.json", json.dumps(summary, indent=1, default=_json_default).encode())


def _json_default(o: Any):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)
