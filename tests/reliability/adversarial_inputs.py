"""Adversarial cases, items 4-7 of issue 31: sizes, plugins, silent results, tracebacks (``adversarial.py``)."""

from __future__ import annotations

import io
import json
import os
import textwrap
from pathlib import Path

import numpy as np

from tests.reliability.adversarial import (
    H,
    case,
    edit_manifest,
    judge,
    lfd_main,
    manifest_path,
    sweep,
    tiny_reference,
    tiny_run,
)

# -- 4: sizes bounded before allocation ------------------------------------------------------------------


@case(4)
def manifest_list_of_10_to_the_12(tmp: Path) -> str:
    run = tiny_run(tmp)
    edit_manifest(run, artefacts={"reference": {"list": 10**12}})
    from lfd.artefacts import ArtefactStore

    return judge(lambda: ArtefactStore(run).load("regressor", H), timeout=20)


@case(4)
def view_fps_1e9(tmp: Path) -> str:
    from lfd.viz.timeline import frame_times

    return judge(lambda: frame_times(np.array([0.0, 10.0]), 1e9, 1.0), timeout=20)


@case(4)
def view_speed_1e_12(tmp: Path) -> str:
    from lfd.viz.timeline import frame_times

    return judge(lambda: frame_times(np.array([0.0, 10.0]), 30.0, 1e-12), timeout=20)


@case(4)
def api_place_100000_bases(tmp: Path) -> str:
    import lfd

    return judge(lambda: lfd.place(tiny_reference(), np.zeros((100_000, 3))), timeout=20)


# -- 5: plugins cannot end a run silently, replace a built-in or store NaN -------------------------------


def load_plugin(tmp: Path, src: str):
    from lfd import registry

    f = tmp / "plugins" / "p.py"
    f.parent.mkdir(exist_ok=True)
    f.write_text(textwrap.dedent(src))
    registry.load_builtins()
    return lambda: registry._load_file(f)


@case(5)
def plugin_registers_a_builtins_name(tmp: Path) -> str:
    return judge(
        load_plugin(
            tmp,
            """
        from lfd.mocap.filters import KabschFilter, FilterParams
        from lfd.registry import register

        @register("filter", "se3_dls", FilterParams)
        class Mine(KabschFilter):
            pass
        """,
        )
    )


@case(5)
def plugin_copies_a_builtins_qualname_and_module(tmp: Path) -> str:
    from lfd import registry

    builtin = registry.entries("filter")["se3_dls"].impl
    return judge(
        load_plugin(
            tmp,
            f"""
        from lfd.mocap.filters import FilterParams
        from lfd.registry import register

        class Mine:
            def process(self, rec, markers):
                return None
        Mine.__qualname__ = {builtin.__qualname__!r}
        Mine.__module__ = {builtin.__module__!r}
        register("filter", "se3_dls", FilterParams)(Mine)
        """,
        ),
        right=lambda _: registry.entries("filter")["se3_dls"].impl is builtin,
    )


@case(5)
def plugin_raises_keyboardinterrupt_at_import(tmp: Path) -> str:
    return judge(load_plugin(tmp, "raise KeyboardInterrupt\n"))


@case(5)
def plugin_raises_its_own_baseexception_at_import(tmp: Path) -> str:
    return judge(load_plugin(tmp, "class Boom(BaseException):\n    pass\nraise Boom('no')\n"))


@case(5)
def plugin_calls_sys_exit_0_at_import(tmp: Path) -> str:
    return judge(load_plugin(tmp, "import sys\nsys.exit(0)\n"))


@case(5)
def plugin_regressor_predicts_nan_of_the_right_shape(tmp: Path) -> str:
    from lfd import registry

    imp = load_plugin(
        tmp,
        """
        import numpy as np
        from lfd.registry import register
        from lfd.stats.regressors import CommonParams, DemoRegressor

        @register("regressor", "nanreg", CommonParams)
        class NanReg(DemoRegressor):
            def fit(self, demos, seed=0):
                return self
            def predict(self, t):
                return np.full((len(t), 7), np.nan), np.zeros((len(t), 7, 7))
        """,
    )

    def call():
        imp()
        return registry.build("regressor", {"name": "nanreg"}).predict(np.linspace(0, 1, 5))

    return judge(call)


# -- 6: silent wrong results refused ---------------------------------------------------------------------


def other_folder(tmp: Path) -> None:
    """A second run whose regressor result has 7 samples (the victim run's has 5)."""
    from lfd.artefacts import ArtefactStore

    ArtefactStore(tmp / "other").save("regressor", {"reference": tiny_reference(7)}, config={}, config_hash="beef")


def load_with_hash(tmp: Path, h: str) -> str:
    run = tiny_run(tmp)
    other_folder(tmp)
    (run / "summary.json").write_text(json.dumps({"stages": {"regressor": {"config_hash": h}}}))
    import lfd

    return judge(lambda: lfd.load_run(run), right=lambda r: len(r.artefacts["regressor"]["reference"].t) == 5)


@case(6)
def summary_config_hash_climbs_out(tmp: Path) -> str:
    return load_with_hash(tmp, "../../../other/artefacts/regressor/beef")


@case(6)
def summary_config_hash_is_an_absolute_path(tmp: Path) -> str:
    return load_with_hash(tmp, str(tmp / "other" / "artefacts" / "regressor" / "beef"))


@case(6)
def dict_where_a_reference_belongs(tmp: Path) -> str:
    run = tiny_run(tmp)
    f = run / "artefacts" / "regressor" / H / "reference.json"
    meta = json.loads(f.read_text())
    meta.update({"type": "dict", "fields": {}})
    f.write_text(json.dumps(meta))
    import lfd

    return judge(lambda: lfd.load_run(run))


@case(6)
def api_reference_with_nan(tmp: Path) -> str:
    import lfd

    r = tiny_reference()
    p = r.p.copy()
    p[2, 0] = np.nan
    return judge(lambda: lfd.reference(r.t, p, r.R))


@case(6)
def api_reference_with_2d_t(tmp: Path) -> str:
    import lfd

    r = tiny_reference()
    return judge(lambda: lfd.reference(r.t[:, None], r.p, r.R))


@case(6)
def api_solve_pmp_with_a_nan_base(tmp: Path) -> str:
    import lfd

    return judge(lambda: lfd.solve_pmp(tiny_reference(), [np.nan, 0.0, 0.0]))


@case(6)
def api_replay_trial_with_nan_q(tmp: Path) -> str:
    import lfd

    t = np.linspace(0, 1, 5)
    q = np.zeros((5, 7))
    q[1, 1] = np.nan
    return judge(lambda: lfd.replay_trial(t, q, np.zeros(5), [0.5, 0.0, 0.0]))


# -- 7: no tracebacks ------------------------------------------------------------------------------------


@case(7)
def load_run_on_bad_json(tmp: Path) -> str:
    run = tiny_run(tmp)
    (run / "summary.json").write_text("{not json")
    import lfd

    return judge(lambda: lfd.load_run(run))


@case(7)
def manifest_without_artefacts(tmp: Path) -> str:
    run = tiny_run(tmp)
    m = json.loads(manifest_path(run).read_text())
    del m["artefacts"]
    manifest_path(run).write_text(json.dumps(m))
    from lfd.artefacts import ArtefactStore

    return judge(lambda: ArtefactStore(run).load("regressor", H))


@case(7)
def manifest_with_a_list_where_an_object_belongs(tmp: Path) -> str:
    run = tiny_run(tmp)
    edit_manifest(run, artefacts=["reference"], files=["reference.json"])
    from lfd.artefacts import ArtefactStore

    return judge(lambda: ArtefactStore(run).load("regressor", H))


@case(7)
def manifest_with_strings_where_objects_belong(tmp: Path) -> str:
    run = tiny_run(tmp)
    edit_manifest(run, artefacts={"reference": "list"})
    from lfd.artefacts import ArtefactStore

    return judge(lambda: ArtefactStore(run).load("regressor", H))


@case(7)
def garbage_npz(tmp: Path) -> str:
    run = tiny_run(tmp)
    (run / "artefacts" / "regressor" / H / "reference.npz").write_bytes(b"PK\x03\x04 not a zip")
    import lfd

    return judge(lambda: lfd.load_run(run))


@case(7)
def pickled_npz(tmp: Path) -> str:
    run = tiny_run(tmp)
    buf = io.BytesIO()
    np.savez(buf, t=np.array([{"a": 1}], dtype=object))
    (run / "artefacts" / "regressor" / H / "reference.npz").write_bytes(buf.getvalue())
    import lfd

    return judge(lambda: lfd.load_run(run))


@case(7)
def artefact_json_with_wrong_fields(tmp: Path) -> str:
    run = tiny_run(tmp)
    f = run / "artefacts" / "regressor" / H / "reference.json"
    meta = json.loads(f.read_text())
    meta["fields"] = {"nonsense": 1}
    f.write_text(json.dumps(meta))
    import lfd

    return judge(lambda: lfd.load_run(run))


@case(7)
def api_run_with_no_run_dir(tmp: Path) -> str:
    import lfd

    return judge(lambda: lfd.run(["+experiment=smoke"], None))


@case(7)
def api_place_with_no_bases(tmp: Path) -> str:
    import lfd

    return judge(lambda: lfd.place(tiny_reference(), np.zeros((0, 3))))


@case(7)
def api_solve_pmp_with_a_dict(tmp: Path) -> str:
    import lfd

    return judge(lambda: lfd.solve_pmp({"t": [0, 1]}, [0.5, 0.0, 0.0]))


@case(7)
def api_fit_gmr_with_no_components(tmp: Path) -> str:
    import lfd

    x = np.linspace(0, 1, 20)
    return judge(lambda: lfd.fit_gmr(x, np.c_[x, x], n_components=0))


@case(7)
def api_compose_with_an_unset_env(tmp: Path) -> str:
    import lfd

    os.environ.pop("LFD_NOPE", None)
    return judge(lambda: lfd.compose(["seed=${oc.env:LFD_NOPE}"]))


@case(7)
def aggregate_out_names_a_file(tmp: Path) -> str:
    s, out = sweep(tmp), tmp / "afile"
    out.write_text("mine\n")
    from lfd.studies.aggregate import main

    return judge(lambda: main([str(s), "--out", str(out), "--metrics", "demos.n_trials"]), victims=[out])


@case(7)
def aggregate_on_a_read_only_folder(tmp: Path) -> str:
    s = sweep(tmp)
    os.chmod(s, 0o555)
    from lfd.studies.aggregate import main

    try:
        if os.access(s, os.W_OK):  # root writes anyway: the case is the full disk's twin, skip it
            return "handled"
        return judge(lambda: main([str(s), "--metrics", "demos.n_trials"]))
    finally:
        os.chmod(s, 0o755)


def export_check(tmp: Path, t, q, qd) -> str:
    """lfd-export's checks on a crafted placement (t, q, qd), as ``load_plan`` runs them on the Gen3."""
    from lfd.export.motion import at_rest_motion, check_limits
    from lfd.export.plan import _check_limits
    from lfd.kinematics.robot import load_robot

    t, q, qd, robot = np.asarray(t, float), np.asarray(q, float), np.asarray(qd, float), load_robot()

    def export():
        _check_limits(tmp / "placement", t, q, qd, robot)
        tt, qq, vv, aa, seg = at_rest_motion(t - t[0], q, qd, q[0], 5.0, 2.0)
        check_limits(tt, vv, aa, seg, robot.qd_max, robot.qdd_max, robot.export_joint_names, 5.0, 2.0, 1.0)

    return judge(export)


@case(6)
def export_plan_with_q_50_rad(tmp: Path) -> str:
    q = np.zeros((10, 7))
    q[3, 1] = 50.0
    return export_check(tmp, np.linspace(0, 1, 10), q, np.zeros((10, 7)))


@case(6)
def export_plan_with_qd_1e6(tmp: Path) -> str:
    qd = np.zeros((10, 7))
    qd[3, 2] = 1e6
    return export_check(tmp, np.linspace(0, 1, 10), np.zeros((10, 7)), qd)


@case(6)
def export_plan_over_negative_time(tmp: Path) -> str:
    return export_check(tmp, np.linspace(0, -9.99, 1000), np.zeros((1000, 7)), np.zeros((1000, 7)))


@case(3)
def run_dir_of_another_app_with_hydra_inside_it(tmp: Path) -> str:
    other = tmp / "otherapp"
    other.mkdir()
    (other / "notes.txt").write_text("notes\n")
    return judge(
        lfd_main(["+experiment=smoke", f"run_dir={other}", f"hydra.run.dir={other / 'hydra'}"], tmp),
        victims=[other],
        right=lambda _: not (other / "hydra").exists(),
    )
