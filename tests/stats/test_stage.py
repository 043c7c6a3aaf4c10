"""run_regressor through the stage API, the composed regressor options and the artefact store."""

import numpy as np
import pytest

import lfd.stats.primitive_regressors  # noqa: F401  (registers promp)
import lfd.stats.regressors  # noqa: F401  (registers gmr, baseline)
from lfd import registry
from lfd.stages.regressor import run_regressor
from tests.helpers import composed, stage_context


def _ctx(section, run_dir):
    return stage_context(run_dir, regressor=registry.validate_section("regressor", section))


@pytest.mark.parametrize("conf", ["baseline", "gmr", "promp"])
def test_composed_options_validate(conf):
    model = registry.validate_section("regressor", composed("regressor", conf))
    assert model.name == conf


def test_run_regressor_stage(tmp_path, trials):
    from lfd.artefacts import ArtefactStore
    from lfd.types import Reference

    section = composed("regressor", "gmr")
    res = run_regressor(_ctx(section, tmp_path), {"filter": {"trajectories": trials}})
    assert set(res.artefacts) == {"reference", "gmm"}
    ref = res.artefacts["reference"]
    assert isinstance(ref, Reference) and ref.regressor == "gmr"
    s = res.summary
    for k in ("name", "n_components", "fit_s", "predict_s"):
        assert k in s
    assert s["n_components"] == 32
    assert set(s["rmse_vs_demos"]) == set(s["rmse_vs_timewise_mean"]) == {"pos_mm", "rot_deg", "finger_mm"}
    assert res.figures == ["figures/regressor_dims.png", "figures/regressor_wrench.png"]
    for f in res.figures:
        assert (tmp_path / f).stat().st_size > 10_000
    # artefacts survive the store unchanged
    store = ArtefactStore(tmp_path)
    store.save(
        "regressor", res.artefacts, config=section, config_hash="x", summary=s
    )  # (figures: the stage folder's own)
    back = store.load("regressor")
    np.testing.assert_array_equal(back["reference"].cov, ref.cov)
    np.testing.assert_array_equal(back["gmm"]["covariances"], res.artefacts["gmm"]["covariances"])
    assert list(back["gmm"]["features"]) == list(res.artefacts["gmm"]["features"])
    import json

    json.dumps(s)  # plain python types only


def test_run_regressor_without_figures_and_missing_input(tmp_path, trials):
    from lfd.errors import InputError

    res = run_regressor(
        _ctx({"name": "promp", "figures": False, "rate_hz": 20}, tmp_path), {"filter": {"trajectories": trials}}
    )
    assert res.figures == [] and len(res.artefacts["reference"].t) == 501
    with pytest.raises(InputError, match="trajectories"):
        run_regressor(_ctx({"name": "gmr"}, tmp_path), {"filter": {}})
