"""The ``lfd`` command: a Hydra app whose task function validates the config and runs the pipeline.

Before Hydra starts, ``main`` adds a project's own ``conf/`` (the current folder's, and
``--config-dir``) to the search path after lfd's, discovers plugins and stores every option's
config node, generated from its pydantic model, in Hydra's ConfigStore (so every registered
implementation is a config group option with its defaults), then composes + validates the requested config itself
("preflight"), so that every config mistake ends in one line and exit code 2 instead of a Hydra
traceback.  The task function discovers plugins again: Hydra's joblib/submitit workers are fresh
processes that see only what they import.
"""

from __future__ import annotations

import os
import re
import sys
import threading
from pathlib import Path

import hydra
from hydra import compose, initialize_config_dir
from hydra.core.config_store import ConfigStore
from hydra.core.hydra_config import HydraConfig
from hydra.errors import ConfigCompositionException, HydraException, MissingConfigException, OverrideParseException
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException
from pydantic import BaseModel
from tqdm.contrib.logging import logging_redirect_tqdm

from lfd import cli_help, config, config_code, limits, registry, rundir
from lfd.argv import expand_sweeps, flag_value, overrides_of
from lfd.errors import ConfigError, LfdError
from lfd.pipeline import EXECUTION_ONLY, _without, run, stage_hashes
from lfd.progress import job_prefix, set_job_prefix

# The configs live in the repository's conf/ (the README installs lfd editable); LFD_CONF_DIR points
# elsewhere, e.g. a copy of conf/ beside a non-editable install.
CONF_DIR = Path(os.environ.get("LFD_CONF_DIR") or Path(__file__).resolve().parent.parent / "conf")
# A project's own config folders, searched after CONF_DIR: ./conf of the current folder and
# ``--config-dir DIR`` (set by ``use_config_dirs``; see ``project_config_dirs``).
EXTRA_DIRS: list[Path] = []


# The config nodes generated from the models: the top-level keys, and each plain section's under
# this option name (``markers: default`` in conf/config.yaml).
GLOBALS_NODE = "lfd_globals"
SECTION_OPTION = "default"


def discover(plugin_dirs) -> None:
    """Register the built-ins and plugins, and make each one's config node (run it in every
    process that composes a config: Hydra's workers see only what they import)."""
    registry.discover(list(plugin_dirs))
    store_config_nodes()


def validate(raw: dict) -> BaseModel:
    """The composed config (a plain dict) validated for this pipeline's stages."""
    return config.validate(raw, _stages().NAMES)


def model_defaults(model: type[BaseModel]) -> dict:
    """A model's defaults as plain config values (fields without a default are left out)."""
    return model.model_construct().model_dump(mode="json")


def global_defaults() -> dict:
    """The top-level keys (seed, stages, ...) with their defaults."""
    return {
        k: v
        for k, v in model_defaults(config.root_model(_stages().NAMES)).items()
        if k in config.GlobalConfig.model_fields
    }


def store_config_nodes() -> None:
    """Every option's defaults, from its pydantic model, as a node in Hydra's ConfigStore: the
    models are the one place defaults are written. A yaml in conf/<group>/ takes the place of the
    generated node, for options whose model cannot give every value (``cost: sum``'s terms)."""
    cs = ConfigStore.instance()
    cs.store(name=GLOBALS_NODE, node=global_defaults())
    for kind in registry.KINDS:
        for name, entry in registry.entries(kind).items():
            if not any((d / kind / f"{name}.yaml").exists() for d in _conf_dirs()):
                cs.store(group=kind, name=name, node=model_defaults(entry.params))
    for section, model in registry.sections().items():
        if not any((d / section / f"{SECTION_OPTION}.yaml").exists() for d in _conf_dirs()):
            cs.store(group=section, name=SECTION_OPTION, node=model_defaults(model))


def _stages():
    """``lfd.stages`` (their specs and names), imported on first use: it imports torch and the
    pipeline's numerics, which ``lfd --help`` does not need."""
    import lfd.stages

    return lfd.stages


def project_config_dirs(argv: list[str], cwd: Path | None = None) -> list[Path]:
    """The config folders searched after lfd's own: ``./conf`` of the current folder (when it is
    not lfd's) and ``--config-dir DIR``. A name both define is refused: lfd's would silently win."""
    dirs = []
    here = (cwd or Path.cwd()) / "conf"
    if here.is_dir() and here.resolve() != CONF_DIR.resolve():
        dirs.append(here.resolve())
    given = flag_value(argv, "--config-dir", "-cd")
    if given is not None:
        d = Path(given).expanduser().resolve()
        if not d.is_dir():
            raise ConfigError(f"config error: --config-dir {given}: no such folder")
        if d != CONF_DIR.resolve() and d not in dirs:
            dirs.append(d)
    for d in dirs:
        for f in sorted(d.rglob("*.yaml")):
            rel = f.relative_to(d)
            if (CONF_DIR / rel).is_file():
                raise ConfigError(
                    f"config error: {f}: lfd's own conf/ has {rel} too (lfd's would be used); "
                    f"give yours another name, e.g. {rel.with_stem(rel.stem + '_mine')}"
                )
    return dirs


def use_config_dirs(dirs: list[Path]) -> None:
    EXTRA_DIRS[:] = [Path(d) for d in dirs]


def _searchpath_override() -> list[str]:
    return [f"hydra.searchpath=[{','.join('file://' + str(d) for d in EXTRA_DIRS)}]"] if EXTRA_DIRS else []


def _conf_dirs() -> list[Path]:
    return [CONF_DIR, *EXTRA_DIRS]


def _plugin_dirs_from_argv(argv: list[str]) -> list[str]:
    """The ``plugin_dirs=[...]`` of a command line (the config's default when it has none): plugins are
    discovered before Hydra composes, so their options exist when it does."""
    dirs = [registry.DEFAULT_PLUGIN_DIR]
    for a in argv:
        m = re.fullmatch(r"\+{0,2}plugin_dirs=\[?(.*?)\]?", a)
        if m:
            dirs = [d.strip().strip("'\"") for d in m.group(1).split(",") if d.strip()]
    return dirs


def _compose(overrides: list[str], config_name: str = "config", hydra_node: bool = False):
    """Hydra's compose API; any composition mistake becomes a one-line ConfigError."""
    overrides = list(overrides)
    for o in overrides:  # group choices first: our message lists registered plugins as well as yamls
        key, _, value = o.lstrip("+").partition("=")
        if (
            (key in registry.KINDS or key in registry.sections() or any((d / key).is_dir() for d in _conf_dirs()))
            and value not in ("null", "")
            and "/" not in key
        ):
            if value not in _group_options(key):
                _unknown_option(key, value)
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        for _ in range(len(overrides) + 1):
            try:
                return compose(
                    config_name=config_name,
                    overrides=overrides + _searchpath_override(),
                    return_hydra_config=hydra_node,
                )
            except (ConfigCompositionException, MissingConfigException) as e:
                msg = str(e)
                m = re.search(r"Could not override '([^']+)'", msg)
                if m:  # a key that does not exist: add it so pydantic names it with the allowed keys
                    overrides = [("+" + o if o.split("=")[0] == m.group(1) else o) for o in overrides]
                    continue
                m = re.search(r"Could not find '([^']+)/([^']+)'", msg) or re.search(
                    r"Could not load '([^']+)/([^']+)'", msg
                )
                if m:
                    _unknown_option(m.group(1), m.group(2))
                m = re.search(r"interpolation '\$\{(?:scale|mode)\}_\$\{(\w+)\}'", msg)
                if m:  # ``~regressor``: the group itself deleted
                    g = m.group(1)
                    raise ConfigError(
                        f"config error: ~{g}: every run needs a {g}; pick one with {g}=NAME "
                        f"(available: {', '.join(_group_options(g))})"
                    ) from None
                raise ConfigError(f"config error: {msg.splitlines()[0]}") from None
            except OverrideParseException as e:
                raise ConfigError(f"config error: {str(e).splitlines()[0]}") from None
    raise ConfigError(f"config error: cannot compose {overrides}")


def compose_checked(overrides: list[str], config_name: str = "config"):
    """Compose and validate one concrete configuration (no sweeps)."""
    cfg = _compose(overrides, config_name)
    try:
        return validate(OmegaConf.to_container(cfg, resolve=True))
    except OmegaConfBaseException as e:  # an unset ${oc.env:...}, a broken interpolation
        raise _omegaconf_error(e) from None


def _omegaconf_error(e: Exception) -> ConfigError:
    key = getattr(e, "full_key", None)
    msg = re.sub(r"^\w+ raised while resolving interpolation: ", "", str(e).splitlines()[0])
    return ConfigError(f"config error: {key + ': ' if key else ''}{msg}")


def _unknown_option(group: str, name: str):
    where = f" (plugins searched in: {registry.searched()})" if group in registry.KINDS else ""
    if group.startswith("hydra/"):  # e.g. hydra/launcher=ray: Hydra's plugins add their own options
        where = f" (the option of a Hydra plugin exists only once that plugin is installed, e.g. hydra-{name}-launcher)"
    avail = ", ".join(_group_options(group)) or "none"
    raise ConfigError(f"config error: {group}={name}: unknown option; available: {avail}{where}")


def _group_options(group: str) -> list[str]:
    names = set(registry.entries(group)) if group in registry.KINDS else set()
    names |= {SECTION_OPTION} if group in registry.sections() else set()
    for d in _conf_dirs():
        names |= {p.stem for p in (d / group).glob("*.yaml")}
    return sorted(names)


def preflight(argv: list[str], check_code: bool = True) -> list[BaseModel]:
    """Validate every configuration the command line would run, before Hydra starts.

    For a multirun that includes the sweeps an experiment file declares in
    ``hydra.sweeper.params`` (the command line wins for the same key). Returns the validated configs.
    """
    args = overrides_of(argv)
    hydra_args = [a for a in argv if a.startswith("hydra.") and not (EXTRA_DIRS and a.startswith("hydra.searchpath="))]
    first = _compose(expand_sweeps(args, limit=1)[0] + hydra_args, hydra_node=True)
    if check_code:  # what Hydra would instantiate (callbacks, launcher), whichever file set it
        config_code.check_composed(OmegaConf.to_container(first, resolve=False))
    if "-m" in argv or "--multirun" in argv:
        params = OmegaConf.select(first, "hydra.sweeper.params") or {}
        given = {a.lstrip("+~").split("=")[0] for a in args}
        args += [f"{k}={v}" for k, v in params.items() if k not in given]
    typed = [compose_checked(combo) for combo in expand_sweeps(args)]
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
            _compose(groups, hydra_node=True)
        return cfgs
    except OverrideParseException as e:
        lines = str(e).splitlines()
        raise ConfigError(
            f"config error: {': '.join(lines[:2])}; quote a value with brackets, globs or spaces (e.g. 'key=\"value\"')"
        ) from None
    except (HydraException, OmegaConfBaseException) as e:
        raise _omegaconf_error(e) from None


@hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")
def task(cfg: DictConfig) -> float | None:
    typed = run_dir = None
    try:
        raw = OmegaConf.to_container(cfg, resolve=True)
        # the plugins make the kinds' models, so they come before validation (the model's default when deleted)
        discover(
            raw["plugin_dirs"] if "plugin_dirs" in raw else config.GlobalConfig.model_fields["plugin_dirs"].default
        )
        typed = validate(raw)
        hc = HydraConfig.get()
        if hc.mode == RunMode.MULTIRUN:
            set_job_prefix(hc.job.num)  # the lines of parallel jobs interleave: each says whose it is
        job_dir = Path(hc.runtime.output_dir)
        run_dir = _run_dir(typed, job_dir)
        with claim_run(typed, run_dir, job_dir), logging_redirect_tqdm():  # log lines above the bars, not inside
            summary = run(typed, run_dir, _stages().SPECS)
    except LfdError as e:
        print(f"{job_prefix()}lfd: {e}", file=sys.stderr)
        sys.exit(e.exit_code)
    except KeyboardInterrupt:
        done = rundir.finished_stages(run_dir, _stage_hashes(typed)) if run_dir and typed else []
        print(
            f"{job_prefix()}lfd: {rundir.interrupted_line(run_dir, done, list(typed.stages) if typed else [])}",
            file=sys.stderr,
        )
        sys.exit(130)
    except OSError as e:
        line = rundir.os_error_line(e)
        if line is None:
            raise
        print(f"{job_prefix()}lfd: {line}", file=sys.stderr)
        sys.exit(2)
    rate = summary.get("replay", {}).get("success_rate")
    return rate  # the multirun sweepers' objective


def _stage_hashes(cfg) -> dict[str, str]:
    return {s: h for s, h in stage_hashes(cfg, _stages().SPECS).items() if s in cfg.stages}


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
        discover(_plugin_dirs_from_argv(argv))
        print(cli_help.describe(argv[i + 1], rest, CONF_DIR))
        return True
    if any(a in ("--help", "-h") for a in argv):
        print(cli_help.help_text([CONF_DIR, *project_config_dirs(argv)], overrides_of(argv)), end="")
        return True
    return False


def _before_hydra(argv: list[str], cfgs: list[BaseModel]) -> None:
    """Check the folders before Hydra writes (``rundir.hydra_folder``); ``run_dir=`` is Hydra's folder too."""
    given = dict(a.split("=", 1) for a in argv if a.startswith(("hydra.run.dir=", "hydra.sweep.dir=")))
    d = rundir.hydra_folder(given, "-m" in argv or "--multirun" in argv, [c.run_dir for c in cfgs])
    if d is not None:
        ov = overrides_of(sys.argv[1:])
        sys.argv.insert(sys.argv.index(ov[0]) if ov else len(sys.argv), f"hydra.run.dir='{d}'")


def main() -> None:
    check_code = not config_code.take_allow_flag(sys.argv)
    argv = sys.argv[1:]
    if not (CONF_DIR / "config.yaml").is_file():
        print(
            f"lfd: {CONF_DIR}: no config.yaml; install lfd editable from its repository (pip install -e .) "
            f"or set LFD_CONF_DIR to a copy of its conf/ folder",
            file=sys.stderr,
        )
        sys.exit(2)
    try:
        if _help_or_describe(argv):
            return
        cli_help.command_line_mistakes(argv, overrides_of(argv))
        use_config_dirs(project_config_dirs(argv))
        if EXTRA_DIRS and not any(a.startswith("hydra.searchpath=") for a in argv):
            # ./conf joins Hydra's search path too; beside the other overrides (argparse wants them together)
            ov = overrides_of(sys.argv[1:])
            sys.argv.insert(sys.argv.index(ov[0]) if ov else 1, _searchpath_override()[0])
        if check_code:  # a project's own YAML and the command line name no code for Hydra to run
            config_code.check_files(EXTRA_DIRS)
            config_code.check_overrides([a for a in argv if not a.startswith("-") and ("=" in a or a.startswith("~"))])
        if any(a in ("--hydra-help", "--info", "-i") or a.startswith("--info") for a in argv):
            registry.load_builtins()  # showing Hydra's help imports no plugin
            store_config_nodes()
        elif any(a in ("--cfg", "-c") for a in argv):
            # a config shown, not run: checked in one line against the built-ins, no plugin imported
            registry.load_builtins()
            store_config_nodes()
            _preflight_one_line(argv, check_code)
        else:
            discover(_plugin_dirs_from_argv(argv))
            _before_hydra(argv, _preflight_one_line(argv, check_code))
    except LfdError as e:
        print(f"lfd: {e}", file=sys.stderr)
        sys.exit(e.exit_code)
    try:
        task()
    except SystemExit as e:
        _leave_plugin_threads(e.code if isinstance(e.code, int) else 1)
        raise
    _leave_plugin_threads(0)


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
