"""Every ready experiment composes and validates, every job of its sweep included."""

import pytest

from lfd import composition
from lfd.app import preflight
from lfd.composition import CONF_DIR
from lfd.errors import ConfigError

EXPERIMENTS = sorted(p.stem for p in (CONF_DIR / "experiment").glob("*.yaml"))


def test_there_are_the_promised_experiments():
    assert {"paper", "calibration", "regressors", "costs", "clearance", "displacement", "tasks"} <= set(EXPERIMENTS)


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_experiment_and_all_its_jobs_validate(name):
    preflight(["-m", f"+experiment={name}"])


def test_sweeps_declared_in_experiments_are_checked_before_launch():
    from omegaconf import OmegaConf

    cfg = composition.compose(["+experiment=calibration"], hydra_node=True)
    assert OmegaConf.select(cfg, "hydra.sweeper.params.calibration") == "none,joint_offsets"
    with pytest.raises(ConfigError, match=r"regressor.n_components=0"):
        preflight(["-m", "+experiment=regressors", "regressor.n_components=0"])
