import textwrap

import pytest

from lfd import registry
from lfd.errors import ConfigError
from tests.foundation.plugin_src import ENTRY_POINT_MODULE, TINY_DEMOS


def test_register_and_build_validates_params(tmp_path):
    (tmp_path / "tiny.py").write_text(TINY_DEMOS)
    registry.discover([tmp_path])
    obj = registry.build("demos", {"name": "tiny", "n": 5})
    assert obj.p.n == 5 and obj.p.scale == 1.0
    with pytest.raises(ConfigError, match=r"demos\.n=0: Input should be greater than or equal to 1"):
        registry.build("demos", {"name": "tiny", "n": 0})


def test_unknown_name_lists_available_and_search_places(tmp_path):
    (tmp_path / "tiny.py").write_text(TINY_DEMOS)
    registry.discover([tmp_path])
    with pytest.raises(ConfigError) as e:
        registry.get("demos", "tinyy")
    msg = str(e.value)
    assert "\n" not in msg
    assert "'tinyy'" in msg and "tiny" in msg.split("available:")[1]
    assert str(tmp_path) in msg and "entry points 'lfd.plugins'" in msg


def test_discovery_from_an_installed_entry_point(tmp_path, monkeypatch):
    """A real installed distribution (dist-info on sys.path) exposing the lfd.plugins group."""
    site = tmp_path / "site"
    (site / "my_lab_plugins").mkdir(parents=True)
    (site / "my_lab_plugins" / "__init__.py").write_text(ENTRY_POINT_MODULE)
    dist = site / "my_lab_plugins-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: my-lab-plugins\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[lfd.plugins]\nmylab = my_lab_plugins\n")
    monkeypatch.syspath_prepend(str(site))
    registry.discover([])
    entry = registry.get("controller", "from_entry_point")
    assert entry.origin.startswith("entry point my_lab_plugins")
    assert registry.build("controller", {"name": "from_entry_point"}).params.gain == 2.0


def test_broken_plugin_names_its_file(tmp_path):
    bad = tmp_path / "broken.py"
    bad.write_text("import numpy as np\nraise RuntimeError('boom')\n")
    with pytest.raises(ConfigError, match=rf"plugin {bad}:2: failed to import: RuntimeError: boom"):
        registry.discover([tmp_path])


def test_missing_plugin_dir_is_an_error(tmp_path):
    with pytest.raises(ConfigError, match="plugin_dirs: folder .*nope.* does not exist"):
        registry.discover([tmp_path / "nope"])


def test_same_name_twice_from_different_code_is_refused(tmp_path):
    (tmp_path / "a.py").write_text(TINY_DEMOS)
    clash = TINY_DEMOS.replace("class Tiny:", "class Other:").replace(
        '"tiny", TinyParams)\nclass Other', '"tiny", TinyParams)\nclass Other'
    )
    (tmp_path / "b.py").write_text(textwrap.dedent(clash))
    with pytest.raises(
        ConfigError,
        match=r"b\.py:\d+: failed to import: ValueError: demos 'tiny' registered twice: .*a\.py and .*b\.py",
    ):
        registry.discover([tmp_path])


def test_unknown_kind_is_refused():
    with pytest.raises(ValueError, match="unknown registry kind 'filters'"):
        registry.register("filters", "x")


def _unpickle_in_a_fresh_process(blob: bytes, conn) -> None:
    import pickle

    from lfd import registry as reg

    section = pickle.loads(blob)  # nothing registered in this spawned process before this line
    entry = reg.get("demos", "tiny")
    conn.send((type(section) is entry.params, section.n, section.scale, entry.origin != "builtin"))


def test_a_validated_section_crosses_into_a_spawned_worker_typed(tmp_path):
    """The replay plan ships its sections typed: a plugin's params, pickled in the parent, come back in a
    fresh (spawned) process as the registry's own model, the plugin loaded on the way, not re-validated."""
    import multiprocessing as mp
    import pickle

    (tmp_path / "tiny.py").write_text(TINY_DEMOS)
    registry.discover([tmp_path])
    section = registry.validate_section("demos", {"name": "tiny", "n": 5, "scale": 0.5})
    blob = pickle.dumps(section)
    ctx = mp.get_context("spawn")
    parent, child = ctx.Pipe()
    p = ctx.Process(target=_unpickle_in_a_fresh_process, args=(blob, child))
    p.start()
    got = parent.recv()
    p.join(60)
    assert got == (True, 5, 0.5, True)
    assert pickle.loads(blob) == section  # and in this process
