"""The config as Hydra composes it: lfd's conf/ and a project's, a node per option from its model, and
composition + validation whose every mistake is one ``ConfigError`` line.

Used by the ``lfd`` command (``lfd.app``), the Python API (``lfd.api``) and the studies that compose a
run's config; the command's own flow (pre-flight, Hydra's task function) stays in ``lfd.app``.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from hydra.core.config_store import ConfigStore
from hydra.errors import ConfigCompositionException, MissingConfigException, OverrideParseException
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException
from pydantic import BaseModel

from lfd import config, registry
from lfd.argv import flag_value
from lfd.errors import ConfigError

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
    return config.validate(raw, stages().NAMES)


def model_defaults(model: type[BaseModel]) -> dict:
    """A model's defaults as plain config values (fields without a default are left out)."""
    return model.model_construct().model_dump(mode="json")


def global_defaults() -> dict:
    """The top-level keys (seed, stages, ...) with their defaults."""
    return {
        k: v
        for k, v in model_defaults(config.root_model(stages().NAMES)).items()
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
            if not any((d / kind / f"{name}.yaml").exists() for d in conf_dirs()):
                cs.store(group=kind, name=name, node=model_defaults(entry.params))
    for section, model in registry.sections().items():
        if not any((d / section / f"{SECTION_OPTION}.yaml").exists() for d in conf_dirs()):
            cs.store(group=section, name=SECTION_OPTION, node=model_defaults(model))


def stages():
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


def searchpath_override() -> list[str]:
    return [f"hydra.searchpath=[{','.join('file://' + str(d) for d in EXTRA_DIRS)}]"] if EXTRA_DIRS else []


def conf_dirs() -> list[Path]:
    return [CONF_DIR, *EXTRA_DIRS]


def plugin_dirs_of(argv: list[str]) -> list[str]:
    """The ``plugin_dirs=[...]`` of a command line (the config's default when it has none): plugins are
    discovered before Hydra composes, so their options exist when it does."""
    dirs = [registry.DEFAULT_PLUGIN_DIR]
    for a in argv:
        m = re.fullmatch(r"\+{0,2}plugin_dirs=\[?(.*?)\]?", a)
        if m:
            dirs = [d.strip().strip("'\"") for d in m.group(1).split(",") if d.strip()]
    return dirs


def compose(overrides: list[str], config_name: str = "config", hydra_node: bool = False):
    """Hydra's compose API; any composition mistake becomes a one-line ConfigError."""
    overrides = list(overrides)
    for o in overrides:  # group choices first: our message lists registered plugins as well as yamls
        key, _, value = o.lstrip("+").partition("=")
        if (
            (key in registry.KINDS or key in registry.sections() or any((d / key).is_dir() for d in conf_dirs()))
            and value not in ("null", "")
            and "/" not in key
        ):
            if value not in group_options(key):
                unknown_option(key, value)
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        for _ in range(len(overrides) + 1):
            try:
                return hydra_compose(
                    config_name=config_name,
                    overrides=overrides + searchpath_override(),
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
                    unknown_option(m.group(1), m.group(2))
                m = re.search(r"interpolation '\$\{(?:scale|mode)\}_\$\{(\w+)\}'", msg)
                if m:  # ``~regressor``: the group itself deleted
                    g = m.group(1)
                    raise ConfigError(
                        f"config error: ~{g}: every run needs a {g}; pick one with {g}=NAME "
                        f"(available: {', '.join(group_options(g))})"
                    ) from None
                raise ConfigError(f"config error: {msg.splitlines()[0]}") from None
            except OverrideParseException as e:
                raise ConfigError(f"config error: {str(e).splitlines()[0]}") from None
    raise ConfigError(f"config error: cannot compose {overrides}")


def compose_checked(overrides: list[str], config_name: str = "config"):
    """Compose and validate one concrete configuration (no sweeps)."""
    cfg = compose(overrides, config_name)
    try:
        return validate(OmegaConf.to_container(cfg, resolve=True))
    except OmegaConfBaseException as e:  # an unset ${oc.env:...}, a broken interpolation
        raise omegaconf_error(e) from None


def omegaconf_error(e: Exception) -> ConfigError:
    key = getattr(e, "full_key", None)
    msg = re.sub(r"^\w+ raised while resolving interpolation: ", "", str(e).splitlines()[0])
    return ConfigError(f"config error: {key + ': ' if key else ''}{msg}")


def unknown_option(group: str, name: str):
    where = f" (plugins searched in: {registry.searched()})" if group in registry.KINDS else ""
    if group.startswith("hydra/"):  # e.g. hydra/launcher=ray: Hydra's plugins add their own options
        where = f" (the option of a Hydra plugin exists only once that plugin is installed, e.g. hydra-{name}-launcher)"
    avail = ", ".join(group_options(group)) or "none"
    raise ConfigError(f"config error: {group}={name}: unknown option; available: {avail}{where}")


def group_options(group: str) -> list[str]:
    names = set(registry.entries(group)) if group in registry.KINDS else set()
    names |= {SECTION_OPTION} if group in registry.sections() else set()
    for d in conf_dirs():
        names |= {p.stem for p in (d / group).glob("*.yaml")}
    return sorted(names)
