"""The example plugin in plugins/ is selectable from the command line and does what it says."""

import json
import subprocess

import numpy as np
import pytest

from lfd import registry
from tests.conftest import ROOT


def test_moving_average_is_centred_and_shrinks_at_the_ends():
    registry.discover([ROOT / "plugins"])
    import sys

    mod = next(m for n, m in sys.modules.items() if n.startswith("lfd_plugin_moving_average_filter"))
    x = np.arange(10.0)[:, None]
    y = mod.moving_average(x, 5)
    np.testing.assert_allclose(y[2:-2, 0], x[2:-2, 0])  # a line is kept by a centred window
    assert y[0, 0] == pytest.approx(1.0) and y[-1, 0] == pytest.approx(8.0)  # (0+1+2)/3, (7+8+9)/3
    f = registry.build("filter", {"name": "moving_average", "window": 5})
    assert f.params.window == 5 and f.params.max_gap_s == 0.3  # the built-in chain's options are kept


@pytest.mark.slow
def test_selected_from_the_command_line_and_less_noisy_than_kabsch(lfd_cli, tmp_path):
    common = [
        "stages=[demos,filter]",
        "demos.n_trials=1",
        "demos.duration=10",
        "demos.render=false",  # the scene's render and plots cost as much as the rest of the run
        "demos.plot=false",
        f"cache_dir={tmp_path / 'cache'}",
        "filter.figures=false",
        "progress=false",
    ]
    errs = {}
    for name, extra in [("kabsch", []), ("moving_average", ["filter.window=9"])]:
        r = subprocess.run(
            [
                lfd_cli,
                f"filter={name}",
                *extra,
                *common,
                f"run_dir={tmp_path / name}",
                f"hydra.run.dir={tmp_path / name / 'hydra'}",
            ],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert r.returncode == 0, r.stderr[-2000:]
        errs[name] = json.loads((tmp_path / name / "summary.json").read_text())["filter"]
    assert errs["moving_average"]["name"] == "moving_average"
    # rotation error is noise-dominated: averaging 9 frames cuts it; the position error of both is
    # dominated by a systematic part that no temporal filter removes, so it must merely not grow
    assert errs["moving_average"]["rot_err_deg_rms"] < 0.6 * errs["kabsch"]["rot_err_deg_rms"]
    assert errs["moving_average"]["pos_err_mm_rms"] < 1.1 * errs["kabsch"]["pos_err_mm_rms"]
    bad = subprocess.run(
        [lfd_cli, "filter=moving_average", "filter.windw=9", *common],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert bad.returncode == 2 and "filter.windw=9: unknown key; allowed keys:" in bad.stderr and "window" in bad.stderr
