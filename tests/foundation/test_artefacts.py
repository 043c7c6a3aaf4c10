import json
import os

import numpy as np
import pytest

from lfd.artefacts import ArtefactStore
from lfd.types import MarkerRecording, Reference


def _rec(i):
    rng = np.random.default_rng(i)
    return MarkerRecording(
        f"trial_{i}",
        np.linspace(0, 1, 5),
        ["A", "B"],
        rng.normal(size=(5, 2, 3)),
        wrench_t=np.linspace(0, 1, 9),
        wrench=rng.normal(size=(9, 6)),
        source=f"/x/{i}.c3d",
        truth={"T_W_G": np.tile(np.eye(4), (5, 1, 1)), "d_G": np.ones(5)},
    )


def test_round_trip_of_dataclasses_lists_and_dicts(tmp_path):
    store = ArtefactStore(tmp_path)
    ref = Reference(
        t=np.arange(3.0),
        p=np.zeros((3, 3)),
        R=np.tile(np.eye(3), (3, 1, 1)),
        d=np.ones(3),
        cov=np.tile(np.eye(7), (3, 1, 1)),
        regressor="gmr",
    )
    arts = {"recordings": [_rec(0), _rec(1)], "reference": ref, "gmm": {"weights": np.ones(4) / 4}}
    store.save("x", arts, config={"a": 1}, config_hash="h1", summary={"k": 2}, seconds=0.5)
    assert store.is_done("x", "h1") and not store.is_done("x", "h2")
    back = store.load("x")
    assert [r.trial for r in back["recordings"]] == ["trial_0", "trial_1"]
    np.testing.assert_array_equal(back["recordings"][1].markers, arts["recordings"][1].markers)
    np.testing.assert_array_equal(back["recordings"][0].truth["T_W_G"], np.tile(np.eye(4), (5, 1, 1)))
    assert back["recordings"][0].labels == ["A", "B"] and back["recordings"][0].source == "/x/0.c3d"
    assert back["reference"].regressor == "gmr" and back["reference"].wrench_mean is None
    np.testing.assert_array_equal(back["gmm"]["weights"], np.ones(4) / 4)
    meta = json.loads((tmp_path / "artefacts/x/h1/reference.json").read_text())
    assert meta["units"]["p"] == "m" and meta["frames"]["p"] == "R" and meta["config_hash"] == "h1"
    assert meta["config"] == {"a": 1}


def test_tampered_or_missing_file_is_not_trusted(tmp_path):
    store = ArtefactStore(tmp_path)
    store.save("x", {"recordings": [_rec(0)]}, config={}, config_hash="h")
    f = tmp_path / "artefacts/x/h/recordings.000.npz"
    f.write_bytes(f.read_bytes()[:-10])  # truncated after the fact
    assert not store.is_done("x", "h")
    store.save("x", {"recordings": [_rec(0)]}, config={}, config_hash="h")
    assert store.is_done("x", "h")
    f.unlink()
    assert not store.is_done("x", "h")


def test_write_killed_midway_leaves_no_trusted_result(tmp_path, monkeypatch):
    """A crash between artefact files and the manifest: the stage is redone, old manifest gone."""
    store = ArtefactStore(tmp_path)
    store.save("x", {"a": {"v": np.zeros(3)}}, config={}, config_hash="old")
    calls = {"n": 0}
    real = os.replace

    def dying_replace(src, dst):
        calls["n"] += 1
        if calls["n"] == 2:  # second file of the new write: simulate the process dying
            raise KeyboardInterrupt
        return real(src, dst)

    monkeypatch.setattr(os, "replace", dying_replace)
    with pytest.raises(KeyboardInterrupt):
        store.save("x", {"a": {"v": np.ones(3)}}, config={}, config_hash="new")
    monkeypatch.setattr(os, "replace", real)
    assert not store.is_done("x", "new")
    assert store.is_done("x", "old"), "another config's finished result is untouched"
    np.testing.assert_array_equal(store.load("x", "old")["a"]["v"], np.zeros(3))
    assert not list((tmp_path / "artefacts/x").rglob("*.tmp")), "temporary files are cleaned up"


def test_redoing_the_same_config_distrusts_the_old_result_first(tmp_path, monkeypatch):
    store = ArtefactStore(tmp_path)
    store.save("x", {"a": {"v": np.zeros(3)}}, config={}, config_hash="h")
    real = os.replace

    def dying_replace(src, dst):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", dying_replace)
    with pytest.raises(KeyboardInterrupt):
        store.save("x", {"a": {"v": np.ones(3)}}, config={}, config_hash="h")
    monkeypatch.setattr(os, "replace", real)
    assert not store.is_done("x", "h")


def test_non_array_dict_values_are_refused(tmp_path):
    with pytest.raises(TypeError, match=r"\['b'\] are not"):
        ArtefactStore(tmp_path).save("x", {"a": {"b": [1, 2]}}, config={}, config_hash="h")
