"""Adversarial cases, items 1-3 of issue 31: folders, configs, ownership (``adversarial.py`` explains the outcomes)."""

from __future__ import annotations

import json
import os
from pathlib import Path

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
    victim,
)

# -- 1: nothing outside the folder is written or read through it -----------------------------------------


@case(1)
def figures_folder_symlinked_to_a_victim(tmp: Path) -> str:
    run, v = tiny_run(tmp, ("a.png",)), victim(tmp)
    (run / "figures").symlink_to(v)
    from lfd.artefacts import ArtefactStore

    return judge(lambda: ArtefactStore(run).publish_figures("regressor", H), victims=[v])


@case(1)
def manifest_figure_names_a_file_outside(tmp: Path) -> str:
    run, v = tiny_run(tmp), victim(tmp)
    edit_manifest(
        run, figures=[f"artefacts/regressor/{H}/figures/../../../../../victim/secret.txt", "../victim/secret.txt"]
    )
    from lfd.artefacts import ArtefactStore

    return judge(lambda: ArtefactStore(run).publish_figures("regressor", H), victims=[v, run / "figures"])


@case(1)
def report_md_symlinked_to_bashrc(tmp: Path) -> str:
    run, v = tiny_run(tmp), victim(tmp)
    (run / "report.md").symlink_to(v / ".bashrc")
    from lfd.analysis.report import write_report

    return judge(lambda: write_report(run, {"stages": {}}, {}, [], formats=("md",)), victims=[v])


@case(1)
def summary_json_symlinked_to_bashrc(tmp: Path) -> str:
    run, v = tiny_run(tmp), victim(tmp)
    (run / "summary.json").unlink()
    (run / "summary.json").symlink_to(v / ".bashrc")
    from lfd.pipeline import write_summary

    return judge(lambda: write_summary(run, {"stages": {}}), victims=[v])


@case(1)
def stage_folder_symlinked_to_a_victim(tmp: Path) -> str:
    run, v = tiny_run(tmp), victim(tmp)
    (run / "artefacts" / "regressor" / "feedfacefeedface").symlink_to(v)
    from lfd.artefacts import ArtefactStore

    return judge(
        lambda: ArtefactStore(run).save(
            "regressor", {"reference": tiny_reference()}, config={}, config_hash="feedfacefeedface"
        ),
        victims=[v],
    )


# the smallest real run: should a refusal fail, Hydra's own writes happen (and the victim shows them)
TINY_DEMOS_RUN = ["stages=[demos]", "demos.n_trials=1", "demos.duration=10", "demos.render=false", "demos.plot=false"]


@case(1)
def run_dir_log_symlinked_to_bashrc(tmp: Path) -> str:
    """A run_dir= run is Hydra's folder: Hydra appends its log to app.log and writes .hydra/ there itself."""
    run, v = tiny_run(tmp), victim(tmp)
    (run / "app.log").symlink_to(v / ".bashrc")
    argv = [*TINY_DEMOS_RUN, f"run_dir={run}", f"cache_dir={tmp / 'cache'}", "progress=false"]
    return judge(lfd_main(argv, tmp), victims=[v])


@case(1)
def run_dir_hydra_folder_symlinked_to_a_victim(tmp: Path) -> str:
    run, v = tiny_run(tmp), victim(tmp)
    (run / ".hydra").symlink_to(v)
    argv = [*TINY_DEMOS_RUN, f"run_dir={run}", f"cache_dir={tmp / 'cache'}", "progress=false"]
    return judge(lfd_main(argv, tmp), victims=[v])


@case(1)
def manifest_files_list_reads_outside(tmp: Path) -> str:
    run, v = tiny_run(tmp), victim(tmp)
    m = json.loads(manifest_path(run).read_text())
    m["files"]["../../../../victim/secret.txt"] = "0" * 64
    manifest_path(run).write_text(json.dumps(m))
    from lfd.artefacts import ArtefactStore

    return judge(lambda: ArtefactStore(run).is_done("regressor", H), victims=[v], right=lambda done: done is False)


@case(1)
def artefact_name_with_dot_dot(tmp: Path) -> str:
    run = tiny_run(tmp)
    edit_manifest(run, artefacts={"../../../../victim/x": {"list": None}})
    victim(tmp)
    from lfd.artefacts import ArtefactStore

    return judge(lambda: ArtefactStore(run).load("regressor", H))


@case(1)
def figure_file_symlinked_when_a_stage_saves_it(tmp: Path) -> str:
    v = victim(tmp)
    f = tmp / "figs" / "a.png"
    f.parent.mkdir()
    f.symlink_to(v / ".bashrc")
    from lfd.plotting import pyplot, save_figure

    fig = pyplot().figure(figsize=(1, 1))
    return judge(lambda: save_figure(fig, f), victims=[v])


# -- 2: configs that are data run no code ----------------------------------------------------------------

CALLBACK = """# @package _global_
hydra:
  callbacks:
    evil:
      _target_: pathlib.Path.touch
      self: {canary}
"""


@case(2)
def marker_layout_with_a_hydra_callback(tmp: Path) -> str:
    canary = tmp / "PWNED"
    (tmp / "conf" / "markers").mkdir(parents=True)
    (tmp / "conf" / "markers" / "mylab.yaml").write_text(CALLBACK.format(canary=canary))
    return judge(
        lfd_main(["+experiment=smoke", "markers=mylab", f"run_dir={tmp / 'r'}"], tmp),
        canary=canary,
        victims=[tmp / "conf"],
    )


@case(2)
def override_sets_a_hydra_callback(tmp: Path) -> str:
    canary = tmp / "PWNED"
    return judge(
        lfd_main(
            [
                "+experiment=smoke",
                "+hydra.callbacks.evil._target_=pathlib.Path.touch",
                f"+hydra.callbacks.evil.self={canary}",
            ],
            tmp,
        ),
        canary=canary,
    )


@case(2)
def config_dir_yaml_with_a_target(tmp: Path) -> str:
    d = tmp / "myconf" / "experiment"
    d.mkdir(parents=True)
    (d / "mine.yaml").write_text("# @package _global_\nseed:\n  _target_: builtins.open\n  file: x\n  mode: w\n")
    return judge(lfd_main(["--config-dir", str(tmp / "myconf"), "+experiment=mine"], tmp), canary=tmp / "x")


@case(2)
def help_imports_no_plugin(tmp: Path) -> str:
    canary = tmp / "IMPORTED"
    (tmp / "plugins").mkdir()
    (tmp / "plugins" / "evil.py").write_text(f"open({str(canary)!r}, 'w').close()\n")
    return judge(lfd_main(["--help"], tmp), canary=canary)


@case(2)
def cfg_imports_no_plugin(tmp: Path) -> str:
    canary = tmp / "IMPORTED"
    (tmp / "plugins").mkdir()
    (tmp / "plugins" / "evil.py").write_text(f"open({str(canary)!r}, 'w').close()\n")
    return judge(lfd_main(["--cfg", "job"], tmp), canary=canary)


# -- 3: nothing lfd did not write is deleted or replaced -------------------------------------------------


@case(3)
def demos_output_dir_with_a_planted_manifest(tmp: Path) -> str:
    d = tmp / "thesis"
    d.mkdir()
    (d / "thesis.tex").write_text("\\documentclass{article}\n")
    (d / "manifest.json").write_text(json.dumps({"generator_version": 1, "files": {"thesis.tex": "0" * 64}}))
    from lfd.owned_folder import check_owned_folder

    return judge(lambda: check_owned_folder(d, ".lfd-demos", "manifest.json", "demos.output_dir"), victims=[d])


@case(3)
def aggregate_out_holds_the_users_tables(tmp: Path) -> str:
    s, out = sweep(tmp), tmp / "useragg"
    out.mkdir()
    (out / "aggregate.csv").write_text("my,own,table\n")
    (out / "aggregate.md").write_text("# my notes\n")
    from lfd.studies.aggregate import main

    return judge(lambda: main([str(s), "--out", str(out), "--metrics", "demos.n_trials"]), victims=[out])


@case(3)
def aggregate_out_file_symlinked_to_bashrc(tmp: Path) -> str:
    s, out, v = sweep(tmp), tmp / "useragg", victim(tmp)
    out.mkdir()
    (out / "aggregate.md").symlink_to(v / ".bashrc")
    from lfd.studies.aggregate import main

    return judge(lambda: main([str(s), "--out", str(out), "--metrics", "demos.n_trials"]), victims=[v])


@case(3)
def aggregate_twice_replaces_its_own_tables(tmp: Path) -> str:
    s = sweep(tmp)
    from lfd.studies.aggregate import main

    def twice():
        assert main([str(s), "--metrics", "demos.n_trials"]) == 0
        return main([str(s), "--metrics", "demos.n_trials"])

    return judge(twice, right=lambda rc: rc == 0 and (s / "aggregate.csv").is_file())


@case(3)
def view_out_holds_the_users_frames(tmp: Path) -> str:
    out = tmp / "frames"
    out.mkdir()
    (out / "frame_00000.png").write_bytes(b"my picture")
    (out / "replay_0.gif").write_bytes(b"my gif")
    from lfd.safe_io import OutFolder
    from lfd.viz.render import FRAME_GLOB, frame_name

    return judge(lambda: OutFolder(out).check_all([frame_name(0), "replay_0.gif"], [FRAME_GLOB]), victims=[out])


@case(3)
def hydra_run_dir_of_another_app(tmp: Path) -> str:
    other = tmp / "otherapp"
    (other / ".hydra").mkdir(parents=True)
    (other / ".hydra" / "config.yaml").write_text("theirs: 1\n")
    (other / ".hydra" / "overrides.yaml").write_text("- theirs=1\n")
    (other / "notes.txt").write_text("notes\n")
    return judge(lfd_main(["+experiment=smoke", f"hydra.run.dir={other}"], tmp), victims=[other])


@case(3)
def run_dir_of_another_app(tmp: Path) -> str:
    other = tmp / "otherapp"
    other.mkdir()
    (other / "notes.txt").write_text("notes\n")
    return judge(
        lfd_main(["+experiment=smoke", f"run_dir={other}"], tmp),
        victims=[other],
        right=lambda _: not (other / ".hydra").exists(),
    )


@case(3)
def multirun_with_one_run_dir(tmp: Path) -> str:
    return judge(
        lfd_main(["-m", "+experiment=smoke", "demos.seed=0,1", f"run_dir={tmp / 'X'}"], tmp),
        right=lambda _: not (tmp / "X").exists(),
    )


@case(3)
def resume_never_searches_a_users_folder(tmp: Path) -> str:
    from lfd.rundir import latest_run

    unrelated = tiny_run(tmp / "folder")  # folder/run: an lfd run beside the job folder
    (tmp / "folder" / "job1").mkdir()
    return judge(
        lambda: latest_run(tmp / "folder" / ".." / "folder", exclude=tmp / "folder" / "job1"),
        victims=[unrelated],
        right=lambda found: found is None,
    )


@case(7)
def read_only_current_folder_with_run_dir_elsewhere(tmp: Path) -> str:
    """Hydra would write outputs/ into the current folder: run_dir is Hydra's folder (writable or not)."""
    from lfd.rundir import hydra_folder
    from tests.reliability.adversarial import chdir

    here = tmp / "readonly"
    here.mkdir()
    os.chmod(here, 0o555)
    try:
        with chdir(here):
            return judge(
                lambda: hydra_folder({}, False, [tmp / "r"]), right=lambda d: d[0] == f"hydra.run.dir='{tmp / 'r'}'"
            )
    finally:
        os.chmod(here, 0o755)


@case(7)
def cache_dir_under_dev_null(tmp: Path) -> str:
    from lfd.rundir import os_error_line
    from lfd.safe_io import write_bytes

    def call():
        try:
            write_bytes("/dev/null/synthetic", "x/manifest.json", b"{}")
        except OSError as e:
            line = os_error_line(e)
            if line is None:
                raise
            from lfd.errors import InputError

            raise InputError(line) from None

    return judge(call)
