"""run_filter through the stage API; the must-show accuracy on synthetic markers; the composed options."""

import json

import numpy as np
import pytest

from lfd import registry
from lfd.stages.filter import run_filter
from lfd.testing.mocap import make_recording
from tests.helpers import composed, stage_context


def _ctx(section, markers, run_dir):
    return stage_context(run_dir, filter=registry.validate_section("filter", section), markers=markers)


@pytest.mark.parametrize("conf", ["kabsch", "se3_dls"])
def test_composed_options_validate(conf):
    assert registry.validate_section("filter", composed("filter", conf)).name == conf


def test_conf_typo_is_an_error():
    from lfd.errors import ConfigError

    with pytest.raises(ConfigError, match="smoothing"):
        registry.validate_section("filter", {"name": "se3_dls", "smoothing": {"cutof_hz": 3}})


@pytest.mark.slow
def test_must_show_accuracy_02mm_noise_10pct_dropouts(markers, tmp_path):
    """Accuracy target: se3_dls <= 0.3 mm and <= 0.3 deg RMS at sigma 0.2 mm, 10 % dropouts; kabsch beside it."""
    rng = np.random.default_rng(42)
    recs = [
        make_recording(markers, rng, duration=25.0, noise=2e-4, dropout=0.1, trial=f"demo{i}", phase=i)
        for i in range(4)
    ]
    section = composed("filter", "se3_dls")
    res = run_filter(_ctx(section, markers, tmp_path), {"demos": {"recordings": recs}})
    s = res.summary
    assert s["name"] == "se3_dls"
    assert s["pos_err_mm_rms"] <= 0.3 and s["rot_err_deg_rms"] <= 0.3
    b = s["baseline"]
    assert (
        b["name"] == "kabsch"
        and b["pos_err_mm_rms"] > s["pos_err_mm_rms"]
        and b["rot_err_deg_rms"] > s["rot_err_deg_rms"]
    )
    assert s["frames_total"] == 4 * 3001 and s["frames_rejected"] == 0 and s["frames_filled"] > 0
    for k in ("pos_err_mm_rms", "rot_err_deg_rms", "frames_total", "frames_filled", "frames_rejected", "seconds"):
        assert k in s
    json.dumps(s, allow_nan=False)  # plain JSON
    trajs = res.artefacts["trajectories"]
    assert [t.trial for t in trajs] == [f"demo{i}" for i in range(4)]
    assert res.figures == [f"figures/filter_pose_demo{i}.png" for i in range(4)] + [
        "figures/filter_residuals.png",
        "figures/filter_gaps.png",
    ]
    for f in res.figures:
        assert (tmp_path / f).stat().st_size > 5_000


def test_stage_artefacts_round_trip_and_no_truth(markers, tmp_path):
    from lfd.artefacts import ArtefactStore
    from lfd.types import PoseTrajectory

    rng = np.random.default_rng(1)
    rec = make_recording(markers, rng, duration=3.0, trial="a")
    rec.truth = {}
    wt = np.linspace(0, 3, 3001)
    rec.wrench_t, rec.wrench = wt, np.zeros((3001, 6))
    res = run_filter(_ctx({"name": "kabsch", "figures": False}, markers, tmp_path), {"demos": {"recordings": [rec]}})
    assert res.figures == [] and "pos_err_mm_rms" not in res.summary and "baseline" not in res.summary
    tr = res.artefacts["trajectories"][0]
    assert isinstance(tr, PoseTrajectory) and tr.wrench is rec.wrench
    store = ArtefactStore(tmp_path)
    store.save("filter", res.artefacts, config={}, config_hash="x", summary=res.summary)
    back = store.load("filter")["trajectories"][0]
    np.testing.assert_array_equal(back.R_R_G, tr.R_R_G)
    np.testing.assert_array_equal(back.valid, tr.valid)


def test_finger_distance_and_receptacle_frame(markers, noisy_rec, pose_errors):
    from lfd.mocap.filters import Se3DlsFilter, Se3DlsParams

    traj, rep = Se3DlsFilter(Se3DlsParams()).process(noisy_rec, markers)
    np.testing.assert_allclose(traj.T_W_R, noisy_rec.truth["T_W_R"], atol=3e-4)
    assert np.sqrt(np.mean((traj.d_G - noisy_rec.truth["d_G"]) ** 2)) < 0.2e-3
    assert rep["d_err_mm_rms"] < 0.2
    # pointing down in {R}: R_R_G ~ diag(1, -1, -1) (near 180 deg, where naive averaging breaks)
    assert np.all(traj.R_R_G[:, 2, 2] < -0.95)
