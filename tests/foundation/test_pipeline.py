import json

import numpy as np
import pytest

from lfd.artefacts import ArtefactStore
from lfd.config import GlobalConfig
from lfd.errors import LfdError
from lfd.pipeline import run
from lfd.stage import StageSpec
from tests.foundation import stages_for_tests as st

SPECS = (
    StageSpec("demos", ("demos",), (), st.make),
    StageSpec("filter", ("filter",), ("demos",), st.double),
    StageSpec("regressor", ("regressor",), ("filter",), st.fail_once),
)


class Cfg(GlobalConfig):
    stages: list[str] = ["demos", "filter", "regressor"]
    demos: dict = {"scale": 1.0}
    filter: dict = {"k": 1}
    regressor: dict = {"crash": False}


def _run(tmp_path, **kw):
    st.CALLS.clear()
    cfg = Cfg(stages=["demos", "filter", "regressor"], progress=False, **kw)
    return run(cfg, tmp_path, specs=SPECS, echo=lambda s: None)


def test_summary_has_hash_stage_timings_and_sections(tmp_path):
    s = _run(tmp_path)
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk["config_hash"] == s["config_hash"] and len(s["config_hash"]) == 16
    assert set(on_disk["stages"]) == {"demos", "filter", "regressor"}
    assert all(v["seconds"] >= 0 and v["cached"] is False for v in on_disk["stages"].values())
    assert on_disk["demos"] == {"n": 4} and "sum" in on_disk["filter"]


def test_resume_skips_exactly_the_finished_stages(tmp_path):
    first = _run(tmp_path)
    assert st.CALLS == ["demos", "filter", "regressor"]
    again = _run(tmp_path)
    assert st.CALLS == [], "nothing is recomputed when nothing changed"
    assert again["regressor"] == first["regressor"]
    _run(tmp_path, filter={"k": 2})  # a filter change redoes the filter and what follows it
    assert st.CALLS == ["filter", "regressor"]
    _run(tmp_path, seed=1)  # the seed feeds every stage
    assert st.CALLS == ["demos", "filter", "regressor"]


def test_run_killed_mid_stage_resumes_with_the_same_result(tmp_path):
    clean = _run(tmp_path / "clean")
    with pytest.raises(KeyboardInterrupt):
        _run(tmp_path / "r", regressor={"crash": True})
    assert st.CALLS == ["demos", "filter", "regressor"]
    assert not (tmp_path / "r/summary.json").exists()
    # same config minus the crash switch: only the unfinished stage runs
    st.CALLS.clear()
    cfg = Cfg(stages=["demos", "filter", "regressor"], progress=False)
    resumed = run(cfg, tmp_path / "r", specs=SPECS, echo=lambda s: None)
    assert st.CALLS == ["regressor"]
    assert resumed["regressor"] == clean["regressor"]
    assert resumed["stages"]["demos"]["cached"] and not resumed["stages"]["regressor"]["cached"]


def test_stage_only_run_uses_saved_upstream_or_says_what_is_missing(tmp_path):
    _run(tmp_path)
    st.CALLS.clear()
    cfg = Cfg(stages=["regressor"], progress=False, regressor={"crash": False, "other": 1})
    s = run(cfg, tmp_path, specs=SPECS, echo=lambda s: None)
    assert st.CALLS == ["regressor"] and "max" in s["regressor"]
    assert s["stages"]["filter"]["cached"] and "sum" in s["filter"], "the reused input is in the summary"
    assert s["stages"]["demos"]["cached"] and s["demos"] == {"n": 4}, "and what that input was made from"
    assert list(s["stages"]) == ["demos", "filter", "regressor"]
    with pytest.raises(LfdError, match=r"stage 'filter' is needed but .*artefacts/filter holds no finished result"):
        run(Cfg(stages=["regressor"], progress=False), tmp_path / "empty", specs=SPECS, echo=lambda s: None)


def test_same_seed_same_artefacts(tmp_path):
    _run(tmp_path / "a")
    _run(tmp_path / "b")
    a = ArtefactStore(tmp_path / "a").load("demos")["x"]["v"]
    b = ArtefactStore(tmp_path / "b").load("demos")["x"]["v"]
    np.testing.assert_array_equal(a, b)


def _tree(root):
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def test_a_failed_run_into_a_finished_run_dir_overwrites_nothing(tmp_path):
    first = _run(tmp_path)
    before = _tree(tmp_path)
    with pytest.raises(KeyboardInterrupt):  # new demos and filter results, then the regressor dies
        _run(tmp_path, demos={"scale": 3.0}, regressor={"crash": True})
    after = _tree(tmp_path)
    assert {k: v for k, v in after.items() if k in before} == before, "every earlier file is byte-identical"
    assert json.loads((tmp_path / "summary.json").read_text()) == json.loads(json.dumps(first, default=str))
    assert (
        ArtefactStore(tmp_path).load("filter")["y"]["v"].tolist()
        == (2 * ArtefactStore(tmp_path).load("demos")["x"]["v"]).tolist()
    )
    # the new config's finished stages are reused when it is run again
    st.CALLS.clear()
    _run(tmp_path, demos={"scale": 3.0})
    assert st.CALLS == ["regressor"]


def test_execution_only_settings_do_not_change_the_hashes():
    from lfd.pipeline import EXECUTION_ONLY, stage_hashes

    class C(Cfg):
        replay: dict = {"workers": 0, "n_trials": 30}

    a = stage_hashes(C(replay={"workers": 0, "n_trials": 30}), SPECS)
    assert "replay.workers" in EXECUTION_ONLY
    specs = (*SPECS, StageSpec("replay", ("replay",), ("regressor",), st.make))
    h = lambda **kw: stage_hashes(C(**kw), specs)["replay"]  # noqa: E731
    assert h(replay={"workers": 0, "n_trials": 30}) == h(replay={"workers": 2, "n_trials": 30})
    assert h(replay={"workers": 0, "n_trials": 30}) != h(replay={"workers": 0, "n_trials": 10})
    assert a["demos"] == stage_hashes(C(replay={"workers": 5, "n_trials": 1}), SPECS)["demos"]


def test_an_option_at_its_earlier_behaviour_leaves_the_hashes_as_they_were():
    """``NEUTRAL_WHERE``: the placement's figures switch (added later) hashes like a config without it when on
    (tests/e2e/test_readme_table.py pins the default's hashes to a run made before it existed), and off it is
    another result (a cached placement without figures is not one with them)."""
    import lfd
    from lfd.pipeline import stage_hashes
    from lfd.stages import SPECS as REAL

    on = stage_hashes(lfd.compose([]), REAL)
    off = stage_hashes(lfd.compose(["base_optimiser.figures=false"]), REAL)
    assert on["regressor"] == off["regressor"] and on["placement"] != off["placement"]


def test_a_stage_is_handed_the_artefacts_it_uses_of_the_stages_that_ran(tmp_path):
    """``uses``: the artefacts of whatever ran before (or was reused), none required; a stage reads its inputs,
    never the store by name."""
    specs = (*SPECS, StageSpec("report", ("report",), (), st.report_inputs, cache=False, uses=("demos", "filter")))

    class C(Cfg):
        report: dict = {}

    full = run(
        C(stages=["demos", "filter", "report"], progress=False), tmp_path / "a", specs=specs, echo=lambda s: None
    )
    assert full["report"] == {"inputs": ["demos", "filter"]}
    alone = run(C(stages=["demos", "report"], progress=False), tmp_path / "b", specs=specs, echo=lambda s: None)
    assert alone["report"] == {"inputs": ["demos"]}


def test_a_renamed_key_is_hashed_under_its_first_name_and_its_value_still_counts():
    """``CONFIG_RENAMED`` (issue 29): ``replay.held_nominal`` is hashed as ``replay.box_nominal`` was, so runs
    made before the rename stay valid (tests/e2e/test_readme_table.py: the README's run is of then)."""
    import lfd
    from lfd.pipeline import _as_first_named, stage_hashes
    from lfd.stages import SPECS as REAL

    dumped = _as_first_named(lfd.compose([]).model_dump(mode="json"))
    assert "box_nominal" in dumped["replay"] and "held_nominal" not in dumped["replay"]
    assert dumped["replay"]["situations"]["box_mm"] == 0 and "held_mm" not in dumped["replay"]["situations"]
    seat = stage_hashes(lfd.compose(["replay.held_nominal=seat"]), REAL)
    assert seat["replay"] != stage_hashes(lfd.compose([]), REAL)["replay"]
