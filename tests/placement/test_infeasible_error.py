"""The error of a consumer of an infeasible placement names files that exist: the placement result's
stage.json (with its infeasible_reasons) and its heatmap, not a summary.json a failed run never writes."""

from __future__ import annotations

import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from lfd.artefacts import ArtefactStore
from lfd.errors import InputError
from lfd.placement import require_feasible
from lfd.stage import Context
from lfd.types import Placement


def _infeasible(n=9, T=5) -> Placement:
    nan = np.full(T, np.nan)
    return Placement(
        bases=np.zeros((n, 3)),
        score=np.full(n, np.nan),
        feasible=np.zeros(n, bool),
        best=np.full(3, np.nan),
        T_R_S=np.full((4, 4), np.nan),
        t=np.arange(T) * 0.1,
        q=np.full((T, 7), np.nan),
        qd=np.full((T, 7), np.nan),
        d=np.zeros(T),
        manipulability=nan,
        err_pos=nan,
        err_rot=nan,
    )


def test_the_files_the_error_names_exist(tmp_path):
    store = ArtefactStore(tmp_path)
    d = store.stage_dir("placement", "abc123")
    (d / "figures").mkdir(parents=True)
    (d / "stage.json").write_text('{"summary": {"infeasible_reasons": {"unreachable": 9}}}')
    (d / "figures" / "placement_heatmap.png").write_bytes(b"png")
    ctx = Context(
        SimpleNamespace(cache_dir=str(tmp_path / "cache")),
        tmp_path,
        store,
        {"stages": {"placement": {"config_hash": "abc123"}}},
    )
    with pytest.raises(InputError) as e:
        require_feasible(_infeasible(), "calibration", ctx.result_dir("placement"))
    msg = str(e.value)
    named = re.findall(r"(/\S+\.(?:json|png))", msg)
    assert len(named) == 2 and all(Path(p).exists() for p in named), msg
    assert "infeasible_reasons" in msg and "none of the 9 candidate bases" in msg and "\n" not in msg
    assert "summary.json" not in msg, "a run that stops at calibration writes no summary.json"
