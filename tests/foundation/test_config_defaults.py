"""Defaults are written once, in the pydantic models: Hydra's options are generated from them, and
a yaml in conf/<group>/ holds only what its model cannot give."""

import subprocess

import pytest
import yaml
from omegaconf import OmegaConf

from lfd import composition, config, registry

# experiment/, scale/ and mode/ are presets (checked by composing them, below); evaluation/ holds lfd-eval's
# tables, not a config group; the others are option groups
GROUP_DIRS = sorted(
    p
    for p in composition.CONF_DIR.iterdir()
    if p.is_dir() and p.name not in ("experiment", "scale", "mode", "hydra", "evaluation")
)


def _composed(overrides):
    cfg = OmegaConf.to_container(composition.compose(overrides), resolve=True)
    cfg.pop("hydra", None)
    return cfg


def _options():
    composition.discover(["plugins"])
    return [(k, n) for k in registry.KINDS for n in registry.entries(k)]


def test_default_run_composes_exactly_the_model_defaults():
    composition.discover(["plugins"])
    raw = _composed([])
    # every key is in the composed config, with the value the validated model holds
    assert raw == composition.validate(raw).model_dump(mode="json")
    assert {k: raw[k] for k in config.GlobalConfig.model_fields} == composition.global_defaults()
    for section, model in registry.sections().items():
        assert raw[section] == model().model_dump(mode="json"), section


def _within(a, b) -> bool:
    """Every value of ``a`` is ``b``'s (dicts: the same keys; sections listed inside, like cost: sum's
    terms, may leave their own defaults out)."""
    if isinstance(a, dict) and isinstance(b, dict):
        return set(a) <= set(b) and all(_within(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_within(x, y) for x, y in zip(a, b))
    return a == b


@pytest.mark.parametrize("kind,name", _options())
def test_every_option_composes_to_its_model(kind, name):
    section = _composed([f"{kind}={name}"])[kind]
    dumped = registry.validate_section(kind, section).model_dump(mode="json")
    assert set(section) == set(dumped) and _within(section, dumped)
    defaults = composition.model_defaults(registry.get(kind, name).params)
    assert {k: section[k] for k in defaults} == defaults


def _leaves(node, prefix=()):
    if isinstance(node, dict) and node:
        for k, v in node.items():
            yield from _leaves(v, (*prefix, k))
    else:
        yield prefix, node


def _at(node, path):
    for k in path:
        if not isinstance(node, dict) or k not in node:
            return KeyError
        node = node[k]
    return node


def _restated_in_sections(where: str, kind: str, value) -> list[str]:
    """A list of sections of ``kind`` (cost: sum's terms): the fields each item sets to its own model's default."""
    if not (isinstance(value, list) and value and all(isinstance(v, dict) and "name" in v for v in value)):
        return []
    out = []
    for i, item in enumerate(value):
        own = composition.model_defaults(registry.get(kind, item["name"]).params)
        out += [f"{where}[{i}].{k}={v!r}" for k, v in item.items() if k != "name" and own.get(k) == v]
    return out


def _presets():
    """(file, its package, the overrides that select it) for every yaml under scale/, mode/ and experiment/:
    ``scale/paper.yaml`` is ``scale=paper``, ``scale/regressor/paper_gmr.yaml`` is ``scale=paper regressor=gmr``."""
    for top in ("scale", "mode", "experiment"):
        tops = sorted((p.stem for p in (composition.CONF_DIR / top).glob("*.yaml")), key=len, reverse=True)
        for f in sorted((composition.CONF_DIR / top).rglob("*.yaml")):
            rel = f.relative_to(composition.CONF_DIR / top)
            if len(rel.parts) == 1:
                yield f, (), [f"+experiment={f.stem}"] if top == "experiment" else [f"{top}={f.stem}"]
                continue
            group = rel.parts[0]
            preset = next(
                n for n in tops if f.stem.startswith(n + "_") and f.stem[len(n) + 1 :] in registry.entries(group)
            )
            yield f, (group,), [f"{top}={preset}", f"{group}={f.stem[len(preset) + 1 :]}"]


def test_no_preset_restates_a_default():
    """A size preset, a mode or an experiment sets only what differs from the models: each value it writes is
    compared with the default of the implementation it composes to (a restated default would hide a changed model)."""
    composition.discover(["plugins"])
    restated, seen = [], 0
    for f, package, overrides in _presets():
        raw = yaml.safe_load(f.read_text()) or {}
        raw.pop("defaults", None)
        raw.pop("hydra", None)  # an experiment's sweeps
        composed = _composed(overrides)
        seen += 1
        for path, value in _leaves(raw, package):
            if not path or path[1:] == ("name",) or (isinstance(value, str) and "${" in value):
                continue
            where = f"{f.relative_to(composition.CONF_DIR)}: {'.'.join(path)}"
            section = path[0]
            if len(path) == 1:
                if section in config.GlobalConfig.model_fields and composition.global_defaults()[section] == value:
                    restated.append(f"{where}={value!r}")
                continue
            if section in registry.KINDS:
                model = registry.get(section, composed[section]["name"]).params
            else:
                model = registry.sections()[section]
            if _at(composition.model_defaults(model), path[1:]) == value:
                restated.append(f"{where}={value!r}")
            restated += _restated_in_sections(where, section, value)
    assert seen > 20 and restated == []


def test_no_yaml_repeats_a_value_of_its_model():
    """The drift test: a yaml that restated a default would silently win over a changed model."""
    composition.discover(["plugins"])
    repeated = []
    for d in GROUP_DIRS:
        assert d.name in registry.KINDS or d.name in registry.sections(), f"{d}: not a registry kind or a section"
        for f in d.glob("*.yaml"):
            raw = yaml.safe_load(f.read_text()) or {}
            raw.pop("defaults", None)
            # a preset may carry its own name (controller=variable_impedance_ff is a variable_impedance)
            impl = raw.get("name", f.stem)
            model = registry.get(d.name, impl).params if d.name in registry.KINDS else registry.sections()[d.name]
            defaults = composition.model_defaults(model)
            for path, value in _leaves(raw):
                if path != ("name",) and _at(defaults, path) == value:
                    repeated.append(f"{f.relative_to(composition.CONF_DIR)}: {'.'.join(path)}={value!r}")
                repeated += _restated_in_sections(
                    f"{f.relative_to(composition.CONF_DIR)}: {'.'.join(path)}", d.name, value
                )
    top = yaml.safe_load((composition.CONF_DIR / "config.yaml").read_text())
    repeated += [f"config.yaml: {k}" for k in top if k not in ("defaults", "hydra")]
    assert repeated == []


def test_cfg_job_prints_every_key_with_overrides(lfd_cli, tmp_path):
    stiff = [200.0, 200.0, 200.0, 200.0, 100.0, 100.0, 100.0]
    r = subprocess.run(
        [lfd_cli, "--cfg", "job", "regressor=promp", f"controller.stiffness=[{','.join(map(str, stiff))}]"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    printed = yaml.safe_load(r.stdout)
    composition.discover(["plugins"])
    want = composition.validate(printed).model_dump(mode="json")
    assert printed == want
    assert printed["controller"]["stiffness"] == stiff
    assert printed["regressor"] == composition.model_defaults(registry.get("regressor", "promp").params)
