"""The ``lfd`` command: a Hydra app whose task function validates the config and runs the pipeline.

Before Hydra starts, ``main`` adds a project's own ``conf/`` (the current folder's, and
``--config-dir``) to the search path after lfd's, discovers plugins and stores every option's
config node, generated from its pydantic model, in Hydra's ConfigStore (``lfd.composition``: so every
registered implementation is a config group option with its defaults), then composes + validates the
requested config itself ("preflight"), so that every config mistake ends in one line and exit code 2
instead of a Hydra traceback.  The task function discovers plugins again: Hydra's joblib/submitit workers are fresh
processes that see only what they import.
"""

from __future__ import annotations

import os
import sys
import threading
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.errors import HydraException, OverrideParseException
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException
from pydantic import BaseModel
from tqdm.contrib.logging import logging_redirect_tqdm

from lfd import cli_help, composition, config, config_code, exit_guard, limits, multirun_report, registry, rundir
from lfd.argv import expand_sweeps, is_multirun, overrides_of
from lfd.errors import ConfigError, LfdError
from lfd.pipeline import EXECUTION_ONLY, _without, run, stage_hashes
from lfd.progress import job_prefix, set_job_prefix


def preflight(argv: list[str], check_code: bool = True) -> list[BaseModel]:
    """Validate every configuration the command line would run, before Hydra starts.

    For a multirun that includes the sweeps an experiment file declares in
    ``hydra.sweeper.params`` (the command line wins for the same key). Returns the validated configs.
    """
    args = overrides_of(argv)
    hydra_args = [
        a for a in argv if a.startswith("hydra.") and not (composition.EXTRA_DIRS and a.startswith("hydra.searchpath="))
    ]
    first = composition.compose(expand_sweeps(args, limit=1)[0] + hydra_args, hydra_node=True)
    if check_code:  # what Hydra would instantiate (callbacks, launcher), whichever file set it
        config_code.check_composed(OmegaConf.to_container(first, resolve=False))
    if is_multirun(argv):
        params = OmegaConf.select(first, "hydra.sweeper.params") or {}
        given = {a.lstrip("+~").split("=")[0] for a in args}
        args += [f"{k}={v}" for k, v in params.items() if k not in given]
    typed = [composition.compose_checked(combo) for combo in expand_sweeps(args)]
    for t in typed:
        registry.build("robot", t.robot)  # its URDF read and checked (one line naming the link or joint)
    return typed


def _preflight_one_line(argv: list[str], check_code: bool = True) -> list[BaseModel]:
    """``preflight`` and Hydra's own groups (``hydra/launcher=...``); what Hydra or OmegaConf raise
    (an unparsable override, an unset ``${oc.env:...}``) becomes a one-line ConfigError."""
    try:
        cfgs = preflight(argv, check_code)
        groups = [a for a in argv if a.startswith("hydra/")]
        if groups:
            composition.compose(groups, hydra_node=True)
        return cfgs
    except OverrideParseException as e:
        lines = str(e).splitlines()
        raise ConfigError(
            f"config error: {': '.join(lines[:2])}; quote a value with brackets, globs or spaces (e.g. 'key=\"value\"')"
        ) from None
    except (HydraException, OmegaConfBaseException) as e:
        raise composition.omegaconf_error(e) from None


@hydra.main(config_path=str(composition.CONF_DIR), config_name="config", version_base="1.3")
def task(cfg: DictConfig) -> float | None:
    typed = run_dir = None
    exit_guard.install()  # a multirun job's own process too: a plugin's os._exit ends its stage, not the job
    try:
        raw = OmegaConf.to_container(cfg, resolve=True)
        # the plugins make the kinds' models, so they come before validation (the model's default when deleted)
        composition.discover(
            raw["plugin_dirs"] if "plugin_dirs" in raw else config.GlobalConfig.model_fields["plugin_dirs"].default
        )
        typed = composition.validate(raw)
        hc = HydraConfig.get()
        if hc.mode == RunMode.MULTIRUN:
            set_job_prefix(hc.job.num)  # the lines of parallel jobs interleave: each says whose it is
        job_dir = Path(hc.runtime.output_dir)
        run_dir = _run_dir(typed, job_dir)
        with claim_run(typed, run_dir, job_dir), logging_redirect_tqdm():  # log lines above the bars, not inside
            summary = run(typed, run_dir, composition.stages().SPECS)
    except LfdError as e:
        print(f"{job_prefix()}lfd: {e}", file=sys.stderr)
        return _job_failed(e.exit_code, str(e))
    except KeyboardInterrupt:
        done = rundir.finished_stages(run_dir, _stage_hashes(typed)) if run_dir and typed else []
        print(
            f"{job_prefix()}lfd: {rundir.interrupted_line(run_dir, done, list(typed.stages) if typed else [])}",
            file=sys.stderr,
        )
        sys.exit(130)
    except Exception as e:
        line = rundir.os_error_line(e) if isinstance(e, OSError) else None
        if line is not None:  # a full disk, a permission: one line
            print(f"{job_prefix()}lfd: {line}", file=sys.stderr)
            return _job_failed(2, line)
        if multirun_report.record(1, f"{type(e).__name__}: {e}", unexpected=True):  # a bug: its traceback
            return None  # and a multirun's other jobs still run
        raise
    rate = summary.get("replay", {}).get("success_rate")
    return rate  # the multirun sweepers' objective


def _stage_hashes(cfg) -> dict[str, str]:
    return {s: h for s, h in stage_hashes(cfg, composition.stages().SPECS).items() if s in cfg.stages}


def claim_run(cfg, run_dir: Path, job_dir: Path | None = None):
    """The run folder for one run of ``cfg`` (the CLI's and the Python API's): refuse a run that cannot
    fit in memory before the folder is made, then claim it (ownership, writability, the lock)."""
    limits.preflight(cfg)
    return rundir.claim(run_dir, _config_key(cfg), job_dir)


def _config_key(cfg) -> str:
    """The config a run directory's summary.json and report belong to (not where or how it ran, nor which
    of its stages this command runs: resuming with more stages is the same run)."""
    return rundir.config_key(
        _without(cfg.model_dump(mode="json"), (*EXECUTION_ONLY, "run_dir", "resume", "progress", "stages"))
    )


def _run_dir(cfg, hydra_dir: Path) -> Path:
    """Where artefacts live: ``run_dir=PATH``, the latest earlier run for ``resume=true``, else Hydra's."""
    if cfg.run_dir:
        return Path(cfg.run_dir).expanduser()
    if cfg.resume:
        if any(o.startswith("hydra.run.dir=") for o in HydraConfig.get().overrides.hydra):
            raise ConfigError(
                "config error: resume=true looks for the latest run only in lfd's outputs/<date>/<time>; "
                "with hydra.run.dir given, pass run_dir=PATH of the run to resume"
            )
        root = hydra_dir.parent.parent  # the outputs root: Hydra's runs are <root>/<date>/<time>
        earlier = rundir.latest_run(root, exclude=hydra_dir)
        if earlier is None:
            raise ConfigError(f"config error: resume=true: no earlier lfd run under {root}; pass run_dir=PATH")
        if rundir.finished_with_other_config(earlier, _config_key(cfg), _stage_hashes(cfg)):
            raise ConfigError(
                f"config error: resume=true: the latest run {earlier} finished with another config; "
                f"its summary and report stay as they are: run without resume=true for a new run, "
                f"or pass run_dir={earlier} to reuse its stages and rewrite its report"
            )
        return earlier
    return hydra_dir


def _help_or_describe(argv: list[str]) -> bool:
    """``lfd --help`` (fast: nothing of the pipeline imported) and ``lfd --describe KEY``; True if handled."""
    if "--describe" in argv:
        i = argv.index("--describe")
        if i + 1 >= len(argv):
            raise ConfigError("--describe: expected a key, e.g. lfd --describe controller.stiffness")
        rest = overrides_of(argv[:i] + argv[i + 2 :])
        composition.discover(composition.plugin_dirs_of(argv))
        print(cli_help.describe(argv[i + 1], rest, composition.CONF_DIR))
        return True
    if any(a in ("--help", "-h") for a in argv):
        print(
            cli_help.help_text([composition.CONF_DIR, *composition.project_config_dirs(argv)], overrides_of(argv)),
            end="",
        )
        return True
    return False


def _before_hydra(argv: list[str], cfgs: list[BaseModel]) -> None:
    """Check the folders before Hydra writes (``rundir.hydra_folder``); ``run_dir=`` is Hydra's folder too."""
    given = dict(a.split("=", 1) for a in argv if a.startswith(("hydra.run.dir=", "hydra.sweep.dir=")))
    multirun = is_multirun(argv)
    if not multirun:  # the job runs here: a run that cannot fit is refused before any folder is made
        limits.preflight(cfgs[0])
    extra = rundir.hydra_folder(given, multirun, [c.run_dir for c in cfgs])
    if extra:  # beside the other overrides (argparse wants them together)
        ov = overrides_of(sys.argv[1:])
        at = sys.argv.index(ov[0]) if ov else len(sys.argv)
        sys.argv[at:at] = extra


def _job_failed(code: int, line: str) -> None:
    """A multirun job returns (its failure recorded: ``lfd.multirun_report``); a single run exits."""
    if not multirun_report.record(code, line):
        sys.exit(code)


def main() -> None:
    exit_guard.install()  # before any plugin is imported: its os._exit ends the stage in one line
    check_code = not config_code.take_allow_flag(sys.argv)
    argv = sys.argv[1:]
    reports = None  # a multirun's report folder and job count (lfd.multirun_report)
    if not (composition.CONF_DIR / "config.yaml").is_file():
        print(
            f"lfd: {composition.CONF_DIR}: no config.yaml; install lfd editable from its repository (pip install -e .) "
            f"or set LFD_CONF_DIR to a copy of its conf/ folder",
            file=sys.stderr,
        )
        sys.exit(2)
    try:
        if _help_or_describe(argv):
            return
        cli_help.command_line_mistakes(argv, overrides_of(argv))
        composition.use_config_dirs(composition.project_config_dirs(argv))
        if composition.EXTRA_DIRS and not any(a.startswith("hydra.searchpath=") for a in argv):
            # ./conf joins Hydra's search path too; beside the other overrides (argparse wants them together)
            ov = overrides_of(sys.argv[1:])
            sys.argv.insert(sys.argv.index(ov[0]) if ov else 1, composition.searchpath_override()[0])
        if check_code:  # a project's own YAML and the command line name no code for Hydra to run
            config_code.check_files(composition.EXTRA_DIRS)
            config_code.check_overrides([a for a in argv if not a.startswith("-") and ("=" in a or a.startswith("~"))])
        if any(a in ("--hydra-help", "--info", "-i") or a.startswith("--info") for a in argv):
            registry.load_builtins()  # showing Hydra's help imports no plugin
            composition.store_config_nodes()
        elif any(a in ("--cfg", "-c") for a in argv):
            # a config shown, not run: checked in one line against the built-ins, no plugin imported
            registry.load_builtins()
            composition.store_config_nodes()
            _preflight_one_line(argv, check_code)
        else:
            composition.discover(composition.plugin_dirs_of(argv))
            cfgs = _preflight_one_line(argv, check_code)
            _before_hydra(argv, cfgs)
            if is_multirun(argv):
                reports = multirun_report.start(), len(cfgs)
    except LfdError as e:
        print(f"lfd: {e}", file=sys.stderr)
        sys.exit(e.exit_code)
    try:
        task()
        code = multirun_report.finish(*reports) if reports else 0
    except SystemExit as e:
        _leave_plugin_threads(e.code if isinstance(e.code, int) else 1)
        raise
    finally:
        if reports:
            multirun_report.discard(reports[0])
    _leave_plugin_threads(code)
    if code:
        sys.exit(code)


def _leave_plugin_threads(code: int) -> None:
    """A thread a plugin started and left running would keep the process alive after the run: exit."""
    left = [t.name for t in threading.enumerate() if not t.daemon and registry.started_by_plugin(t)]
    if left:
        print(
            f"lfd: exiting without waiting for threads still running ({', '.join(left)}; a plugin's)",
            file=sys.stderr,
            flush=True,
        )
        sys.stdout.flush()
        os._exit(code)


if __name__ == "__main__":
    main()
