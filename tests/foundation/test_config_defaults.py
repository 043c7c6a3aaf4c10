"""Defaults are written once, in the pydantic models: Hydra's options are generated from them, and
a yaml in conf/<group>/ holds only what its model cannot give."""
import subprocess

import pytest
import yaml
from omegaconf import OmegaConf

from lfd import app, config, registry

# experiment/ and scale/ are presets: a preset states its values on purpose (scale=paper pins the paper's); mode/ too (mode=paper pins the paper's formulas);
# evaluation/ holds lfd-eval's tables, not a config group
GROUP_DIRS = sorted(p for p in app.CONF_DIR.iterdir()
                    if p.is_dir() and p.name not in ("experiment", "scale", "mode", "hydra", "evaluation"))


def _composed(overrides):
    cfg = OmegaConf.to_container(app._compose(overrides), resolve=True)
    cfg.pop("hydra", None)
    return cfg


def _options():
    app.discover(["plugins"])
    return [(k, n) for k in registry.KINDS for n in registry.entries(k)]


def test_default_run_composes_exactly_the_model_defaults():
    app.discover(["plugins"])
    raw = _composed([])
    # every key is in the composed config, with the value the validated model holds
    assert raw == app.validate(raw).model_dump(mode="json")
    assert {k: raw[k] for k in config.GlobalConfig.model_fields} == app.global_defaults()
    for section, model in config.sections().items():
        assert raw[section] == model().model_dump(mode="json"), section


@pytest.mark.parametrize("kind,name", _options())
def test_every_option_composes_to_its_model(kind, name):
    section = _composed([f"{kind}={name}"])[kind]
    assert section == registry.validate_section(kind, section).model_dump(mode="json")
    defaults = app.model_defaults(registry.get(kind, name).params)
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


def test_no_yaml_repeats_a_value_of_its_model():
    """The drift test: a yaml that restated a default would silently win over a changed model."""
    app.discover(["plugins"])
    repeated = []
    for d in GROUP_DIRS:
        assert d.name in registry.KINDS or d.name in config.sections(), f"{d}: not a registry kind or a section"
        for f in d.glob("*.yaml"):
            raw = yaml.safe_load(f.read_text()) or {}
            raw.pop("defaults", None)
            model = registry.get(d.name, f.stem).params if d.name in registry.KINDS else config.sections()[d.name]
            defaults = app.model_defaults(model)
            for path, value in _leaves(raw):
                if path != ("name",) and _at(defaults, path) == value:
                    repeated.append(f"{f.relative_to(app.CONF_DIR)}: {'.'.join(path)}={value!r}")
    top = yaml.safe_load((app.CONF_DIR / "config.yaml").read_text())
    repeated += [f"config.yaml: {k}" for k in top if k not in ("defaults", "hydra")]
    assert repeated == []


def test_cfg_job_prints_every_key_with_overrides(lfd_cli, tmp_path):
    stiff = [200.0, 200.0, 200.0, 200.0, 100.0, 100.0, 100.0]
    r = subprocess.run([lfd_cli, "--cfg", "job", "regressor=promp", f"controller.stiffness=[{','.join(map(str, stiff))}]"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    printed = yaml.safe_load(r.stdout)
    app.discover(["plugins"])
    want = app.validate(printed).model_dump(mode="json")
    assert printed == want
    assert printed["controller"]["stiffness"] == stiff
    assert printed["regressor"] == app.model_defaults(registry.get("regressor", "promp").params)
