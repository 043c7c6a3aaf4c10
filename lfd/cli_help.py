"""``lfd --help`` and ``lfd --describe KEY``: what a new user asks first, answered without Hydra's generic text;
and the command-line mistakes Hydra would answer with its multi-line text or a traceback, in one line.

``--help`` must be fast, so it imports nothing of the pipeline: the options of each group are read
from the sources (the ``@register(kind, name, ...)`` calls of the built-in modules and of the plugin
folders, parsed, not imported) and from the config folders' ``<group>/*.yaml``; the defaults from
``conf/config.yaml``. ``--describe`` imports the implementations (it needs their parameter models) and
prints one key's type, default, description and unit.
"""

from __future__ import annotations

import ast
import difflib
import re
import shutil
from pathlib import Path

import yaml
from pydantic import BaseModel

from lfd import config, registry
from lfd.argv import is_multirun
from lfd.errors import ConfigError

_PKG = Path(__file__).resolve().parent
# the units the fields' descriptions end with ("K, N*m/rad"): a trailing ", UNIT" made of these
_UNIT_TOKENS = {"N", "m", "s", "rad", "deg", "Hz", "mm", "kg", "ms", "MB", "Nm", "1"}
_UNIT = re.compile(r",\s*([A-Za-z0-9]+(?:[*/^][A-Za-z0-9]+)*)\s*$")


def _registered_in(path: Path) -> dict[str, set[str]]:
    """kind -> names registered by ``@register("kind", "name", ...)`` in ``path`` (a section of
    ``register_section("name", Model)``: its option ``default``)."""
    out: dict[str, set[str]] = {}
    try:
        tree = ast.parse(path.read_text(), str(path))
    except (OSError, SyntaxError, ValueError):
        return out  # a broken plugin is reported when it is imported, not by --help
    for node in ast.walk(tree):
        fn = getattr(node.func, "id", getattr(node.func, "attr", None)) if isinstance(node, ast.Call) else None
        args = (
            [a.value for a in node.args[:2] if isinstance(a, ast.Constant) and isinstance(a.value, str)] if fn else []
        )
        if fn == "register" and len(args) == 2:
            out.setdefault(args[0], set()).add(args[1])
        elif fn == "register_task" and args:  # lfd.world.task: a task model is the kind's implementation
            out.setdefault("task", set()).add(args[0])
        elif fn == "register_section" and args:  # a plain section: its model's defaults are the option "default"
            out.setdefault(args[0], set()).add("default")
    return out


def _module_file(mod: str) -> Path:
    rel = Path(*mod.split(".")[1:])
    f = _PKG / rel.with_suffix(".py")
    return f if f.exists() else _PKG / rel / "__init__.py"


def _plugin_dirs(overrides: list[str]) -> list[Path]:
    for o in overrides:
        if o.startswith("plugin_dirs="):
            return [Path(d.strip(" '\"")).expanduser() for d in o.split("=", 1)[1].strip("[]").split(",") if d.strip()]
    return [Path(registry.DEFAULT_PLUGIN_DIR)]


def group_options(conf_dirs: list[Path], overrides: list[str]) -> dict[str, list[str]]:
    """group -> its options, from the sources and the config folders (nothing imported)."""
    found: dict[str, set[str]] = {k: set() for k in registry.KINDS}
    files = [_module_file(m) for m in registry.BUILTIN_MODULES]
    files += [
        f for p in files if p.name == "__init__.py" for f in sorted(p.parent.glob("*.py")) if f != p
    ]  # a package's
    files += [
        f for d in _plugin_dirs(overrides) if d.is_dir() for f in sorted(d.glob("*.py")) if not f.name.startswith("_")
    ]
    for f in files:
        for kind, names in _registered_in(f).items():
            found.setdefault(kind, set()).update(names)
    for d in conf_dirs:
        for sub in sorted(p for p in d.iterdir() if p.is_dir() and p.name != "hydra") if d.is_dir() else []:
            found.setdefault(sub.name, set()).update(f.stem for f in sub.glob("*.yaml"))
    return {g: sorted(v) for g, v in sorted(found.items()) if v}


def defaults(conf_dir: Path) -> dict[str, str]:
    """group -> the option conf/config.yaml selects."""
    raw = yaml.safe_load((conf_dir / "config.yaml").read_text()) or {}
    out = {}
    for d in raw.get("defaults", []):
        if isinstance(d, dict):
            ((k, v),) = d.items()
            if not k.startswith("optional ") and isinstance(v, str):
                out[k] = v
    return out


def help_text(conf_dirs: list[Path], overrides: list[str]) -> str:
    chosen = defaults(conf_dirs[0])
    groups = group_options(conf_dirs, overrides)
    lines = [
        "lfd: learning from demonstration, from the mocap'd demonstrations to the replay on the robot",
        "",
        "usage: lfd [GROUP=OPTION ...] [KEY=VALUE ...]      one run (outputs/<date>/<time>/, or run_dir=PATH)",
        "       lfd -m KEY=A,B [...]                       a multirun: one job per combination (multirun/...)",
        "       lfd +experiment=NAME                       a study from conf/experiment/",
        "",
        "groups (GROUP=OPTION; * the default):",
    ]
    width = max(map(len, groups)) if groups else 0
    for g, opts in groups.items():
        marked = [o + ("*" if chosen.get(g) == o else "") for o in opts]
        lines.append(f"  {g:<{width}}  {', '.join(marked)}")
    lines += ["", "top-level keys:"]
    for k, f in config.GlobalConfig.model_fields.items():
        lines.append(f"  {k:<{width}}  {f.description}")
    lines += [
        "",
        "more:",
        "  lfd --describe KEY              a key's type, default, description and unit",
        "                                  (lfd --describe controller.stiffness)",
        "  lfd --cfg job [OVERRIDES]       the composed config with every default",
        "  lfd --hydra-help                Hydra's own flags (launchers, sweepers, --multirun, ...)",
        "  docs/configs.md, docs/plugins.md",
    ]
    return "\n".join(lines) + "\n"


def unit_of(description: str | None) -> str | None:
    """The unit a description ends with (", N*m/rad"), or None."""
    m = _UNIT.search(description or "")
    if m and all(t in _UNIT_TOKENS for t in re.split(r"[*/^]", m.group(1)) if not t.isdigit()):
        return m.group(1)
    return None


def _close(word: str, options) -> str:
    near = difflib.get_close_matches(word, list(options), n=3, cutoff=0.6)
    return f" (did you mean {' or '.join(near)}?)" if near else ""


def describe(key: str, overrides: list[str], conf_dir: Path) -> str:
    """One line per key: ``controller.stiffness (controller=joint_impedance): list[float] = [...]; K [N*m/rad]``.
    Call after ``registry.discover``."""
    head, *rest = key.split(".")
    chosen = {
        **defaults(conf_dir),
        **dict(o.split("=", 1) for o in overrides if "=" in o and "." not in o.split("=")[0]),
    }
    if head in registry.KINDS:
        name = chosen.get(head)
        model, where = registry.get(head, name).params, f" ({head}={name})"
    elif head in registry.sections():
        model, where = registry.sections()[head], ""
    elif head in config.GlobalConfig.model_fields and not rest:
        model, where, rest = config.GlobalConfig, "", [head]
    else:
        known = [*registry.KINDS, *registry.sections(), *config.GlobalConfig.model_fields]
        raise ConfigError(f"--describe {key}: no section {head!r}{_close(head, known)}")
    if not rest:
        keys = ", ".join(k for k in model.model_fields if k != "name")
        return f"{head}{where}: {model.__doc__.strip().splitlines()[0] if model.__doc__ else ''} keys: {keys}"
    for i, part in enumerate(rest):
        fields = model.model_fields
        if part not in fields:
            path = ".".join([head, *rest[:i]])
            raise ConfigError(
                f"--describe {key}: {path} has no key {part!r}{_close(part, fields)}; "
                f"keys: {', '.join(k for k in fields if k != 'name')}"
            )
        f = fields[part]
        sub = f.annotation
        if i < len(rest) - 1:
            if not (isinstance(sub, type) and issubclass(sub, BaseModel)):
                raise ConfigError(f"--describe {key}: {'.'.join([head, *rest[: i + 1]])} is a value, not a section")
            model = sub
    ann = getattr(f.annotation, "__name__", None) if isinstance(f.annotation, type) else None
    typ = ann or str(f.annotation).replace("typing.", "")
    default = "(required)" if f.is_required() else repr(f.get_default(call_default_factory=True))
    unit = unit_of(f.description)
    return f"{key}{where}: {typ} = {default}; {f.description or 'no description'}" + (
        f" [unit: {unit}]" if unit else ""
    )


def command_line_mistakes(argv: list[str], overrides: list[str]) -> None:
    """Raise a one-line ConfigError for a command line Hydra would refuse at length (``overrides``: its
    ``key=value`` arguments)."""
    multirun = is_multirun(argv)
    shown = [a for a in argv if a in ("--cfg", "-c", "--info", "-i") or a.startswith("--info=")]
    if multirun and shown:
        raise ConfigError(
            f"config error: -m and {shown[0]}: Hydra does one of a multirun, --cfg and --info; "
            f"drop -m to print one job's config (the first value of each sweep)"
        )
    for a in overrides:
        if a.startswith("experiment="):
            raise ConfigError(
                f"config error: {a}: an experiment is added to the defaults, not overridden: +{a} (conf/experiment/)"
            )
    if multirun and "hydra/launcher=slurm" in argv and shutil.which("sbatch") is None:
        raise ConfigError(
            "config error: hydra/launcher=slurm: no SLURM here (sbatch is not on PATH); on this "
            "machine use hydra/launcher=parallel (joblib) or hydra/launcher=local (submitit)"
        )
