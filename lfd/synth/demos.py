"""``demos=synthetic``: demonstrations from the simulated person, generated once and cached.

    recordings = registry.build("demos", cfg.demos)(ctx).artefacts["recordings"]

The files (one C3D per trial + the ground truth ``.npz`` beside it + ``manifest.json``) go to
``<cache_dir>/synthetic/<key>/`` (or ``demos.output_dir``), where ``key`` hashes everything that
changes them: the demos parameters, the task, the marker layout, the seed and the generator version.
A folder whose manifest matches and whose files are intact is reused; the recordings are always read
back from the C3D files, so a fresh and a cached run hand identical arrays downstream. Trial ``i``
draws from ``default_rng([seed, i])``: it does not change when ``n_trials`` does.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np

from lfd.config import config_hash
from lfd.errors import ConfigError
from lfd.geometry import se3_inv, transform_points
from lfd.owned_folder import check_owned_folder, owned_files
from lfd.registry import register
from lfd.safe_io import remove_if_ours
from lfd.stage import StageResult
from lfd.summary_keys import CONTACT_LABELS
from lfd.synth.c3dio import read_c3d, write_c3d
from lfd.synth.params import SyntheticParams
from lfd.synth.plots import plot_trial
from lfd.synth.record import analog_ratio, record
from lfd.synth.render import render_frames
from lfd.synth.simulate import SynthWorld
from lfd.world.ft_sensor import FTSensorConfig, describe
from lfd.world.markers import resolve_layout
from lfd.world.scene import SOLIMP, SOLREF, T_W_R, TIMESTEP
from lfd.world.situations import draw_situation, situation_rng
from lfd.world.task import TaskBase

log = logging.getLogger("lfd")

GENERATOR_VERSION = "5"  # 5: one contact world with the replay (1 ms contacts at 0.5 ms steps) and the
# person's perception of the box and its grip (lfd.synth.person.Perception)
MANIFEST = "manifest.json"
OWNER_MARK = ".lfd-demos"  # in a folder lfd generated demos into: lfd may replace its files
# fields that change no file (pictures, where the files go)
_NOT_HASHED = ("render", "plot", "output_dir", "name")
# the task's demonstrated spread, hashed where the demos section held it before it moved to the task
# (under the old names; the uniform spreads left out at their default, off, as they were), so
# demonstrations generated before keep their key
_SPREADS = {"held_spread": "box_spread", "fixed_spread": "receptacle_spread"}


def check_names(params: SyntheticParams, layout) -> None:
    """Marker names in the demos parameters must exist in the layout (ConfigError otherwise)."""
    labels = layout.labels
    for field in ("occluded_markers", "swap_markers"):
        names = getattr(params, field)
        for n in names or ():
            if n not in labels:
                raise ConfigError(
                    f"config error: demos.{field}: unknown marker name {n!r}; "
                    f"the markers section has {', '.join(labels)}"
                )


def cache_key(params: SyntheticParams, task, layout, seed: int, sensor: FTSensorConfig | None = None) -> str:
    p = {k: v for k, v in params.model_dump(mode="json").items() if k not in _NOT_HASHED}
    lay = {
        "gripper": {k: v.tolist() for k, v in layout.gripper.items()},
        "fingers": list(layout.fingers),
        "finger_marker_offset": layout.finger_marker_offset,
        "receptacle": {k: v.tolist() for k, v in layout.receptacle.items()},
    }
    if layout.box:
        lay["box"] = {k: v.tolist() for k, v in layout.box.items()}
    t = task.model_dump(mode="json")
    t.pop("release", None)  # the robot's release rule (the replay's): the person lets go by feel
    p["box_offset"], p["box_deg"] = t.pop("held_sigma")
    for k, old in _SPREADS.items():
        if (v := t.pop(k)) != list(TaskBase.model_fields[k].default):
            p[old] = v
    sensor = sensor or FTSensorConfig()
    # the scene's physics is code, not config: hashed too, so a change of the contact world is a new key
    physics = {"timestep": TIMESTEP, "solref": list(SOLREF), "solimp": list(SOLIMP)}
    return config_hash(
        {
            "version": GENERATOR_VERSION,
            "demos": p,
            "task": t,
            "markers": lay,
            "seed": int(seed),
            "ft_sensor": sensor.model_dump(mode="json"),
            "physics": physics,
        }
    )


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _valid_folder(folder: Path, key: str) -> dict | None:
    try:
        man = json.loads((folder / MANIFEST).read_text())
    except (OSError, ValueError):
        return None
    if man.get("key") != key:
        return None
    for name, sha in man.get("files", {}).items():
        f = folder / name
        if not f.is_file() or _sha(f) != sha:
            return None
    return man


def receptacle_corners_W(task) -> np.ndarray:
    """(4, 3) corners of the fixed part's outer square at the {R} origin height, +x+y first (C3D force-plate order)."""
    b = task.outer_half
    c = np.array([[b, b, 0, 1], [-b, b, 0, 1], [-b, -b, 0, 1], [b, -b, 0, 1]], float)
    return (T_W_R(task) @ c.T).T[:, :3]


def generate(
    params: SyntheticParams, task, layout, seed: int, folder: Path, progress=None, sensor: FTSensorConfig | None = None
) -> dict:
    """Simulate and record every trial into ``folder`` (C3D + npz + manifest); returns the manifest."""
    t0 = time.perf_counter()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    world = SynthWorld(task, layout, params)
    corners = receptacle_corners_W(task)
    T_R_W0 = se3_inv(world.T_W_R0)
    trials = range(params.n_trials)
    if progress is not None:
        trials = progress(trials, desc="synthetic demos", total=params.n_trials)
    files: dict[str, str] = {}
    inserted, penetration = [], []
    for i in trials:
        rng = np.random.default_rng([int(seed), i])
        situation = draw_situation(task.held_spread, task.fixed_spread, situation_rng(seed, i))
        sim = world.simulate(rng, situation)
        rec = record(sim, layout, params, world.T_W_R, task.gripper.open_width, rng, f"trial_{i:02d}", sensor)
        penetration.append(sim.penetration_by_pair_mm)
        c3d = write_c3d(
            folder / f"trial_{i:02d}.c3d",
            rec,
            corners_W=corners if situation is None else transform_points(world.T_W_R @ T_R_W0, corners),
        )
        npz = folder / f"trial_{i:02d}.truth.npz"
        with open(npz, "wb") as f:
            np.savez_compressed(f, **rec.truth)
        files[c3d.name] = _sha(c3d)
        files[npz.name] = _sha(npz)
        inserted.append(bool(sim.inserted))
    man = {
        "key": None,
        "generator_version": GENERATOR_VERSION,
        "seed": int(seed),
        "n_trials": params.n_trials,
        "files": files,
        "inserted": inserted,
        "penetration_by_pair_mm": penetration,
        "seconds": round(time.perf_counter() - t0, 3),
        "xml": "scene.xml",
    }
    (folder / "scene.xml").write_text(world.spec.to_xml())
    files["scene.xml"] = _sha(folder / "scene.xml")
    return man


def _generate_cached(
    params,
    task,
    layout,
    seed,
    folder: Path,
    key: str,
    progress=None,
    sensor: FTSensorConfig | None = None,
    in_cache: bool = False,
) -> tuple[dict, bool]:
    """Reuse ``folder`` if its manifest matches ``key``; else generate into a temporary sibling and move it in."""
    man = _valid_folder(folder, key)
    if man is not None:
        return man, True
    check_owned_folder(folder, OWNER_MARK, MANIFEST, "demos.output_dir", damaged_too=in_cache)
    tmp = folder.parent / f".{folder.name}.tmp-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    try:
        man = generate(params, task, layout, seed, tmp, progress, sensor)
    except BaseException:  # interrupted or failed: leave no half-made folder behind
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    (tmp / OWNER_MARK).write_text("synthetic demonstrations generated by lfd; it may replace the files here\n")
    man["key"] = key
    man["config"] = {
        "demos": params.model_dump(mode="json"),
        "task": task.model_dump(mode="json"),
        "ft_sensor": (sensor or FTSensorConfig()).model_dump(mode="json"),
    }
    (tmp / MANIFEST).write_text(json.dumps(man, indent=1))
    folder.parent.mkdir(parents=True, exist_ok=True)
    if folder.exists():
        other = _valid_folder(folder, key)  # another process finished first
        if other is not None:
            shutil.rmtree(tmp, ignore_errors=True)
            return other, True
        # a stale folder of ours (another config in an explicit output_dir, or a broken one):
        # replace the files lfd wrote there (checked above), and only those
        ours = owned_files(folder, OWNER_MARK, MANIFEST, damaged_too=in_cache) or {}
        (folder / MANIFEST).unlink(missing_ok=True)  # the manifest first: the folder is not valid meanwhile
        for name, sha in sorted(ours.items()):
            if name in (MANIFEST, OWNER_MARK):
                continue
            if in_cache:  # lfd's own cache folder: a damaged file is replaced
                (folder / name).unlink(missing_ok=True)
            else:  # the user's output_dir: only while its bytes are still the ones lfd wrote
                remove_if_ours(folder, name, sha)
        for f in sorted(tmp.iterdir(), key=lambda f: f.name == MANIFEST):  # the manifest last
            os.replace(f, folder / f.name)
        shutil.rmtree(tmp, ignore_errors=True)
    else:
        try:
            os.rename(tmp, folder)
        except OSError:
            shutil.rmtree(tmp, ignore_errors=True)
            other = _valid_folder(folder, key)
            if other is None:
                raise
            return other, True
    return man, False


def load_recordings(folder: Path, n_trials: int) -> list:
    """The recordings of a generated folder: markers and wrench from the C3D, ground truth from the npz."""
    recs = []
    for i in range(n_trials):
        rec = read_c3d(folder / f"trial_{i:02d}.c3d", trial=f"trial_{i:02d}")
        with np.load(folder / f"trial_{i:02d}.truth.npz", allow_pickle=False) as z:
            rec.truth = {k: z[k] for k in z.files}
        recs.append(rec)
    return recs


def tau_z_peak(rec) -> float:
    """Peak |Mz| (N*m) of the recorded wrench during the twist phase (a task without a twist: while the
    box sits seated in the hand, from the settle to the end of the opening, the same moments)."""
    names = list(rec.truth["phase_names"])
    first, last = ("twist", "twist") if "twist" in names else ("settle", "open")
    t0, t1 = rec.truth["phase_t0"][names.index(first)], rec.truth["phase_t1"][names.index(last)]
    sel = (rec.wrench_t >= t0) & (rec.wrench_t <= t1)
    return float(np.abs(rec.wrench[sel, 5]).max())


def phase_means(recs) -> dict[str, list[float]]:
    """{phase: [mean start, mean end]} over the trials, s on the demonstration clock (the reference's)."""
    names = [str(n) for n in recs[0].truth["phase_names"]]
    t0 = np.mean([r.truth["phase_t0"] for r in recs], 0)
    t1 = np.mean([r.truth["phase_t1"] for r in recs], 0)
    return {n: [round(float(a), 3), round(float(b), 3)] for n, a, b in zip(names, t0, t1)}


def landing_offset_mm(rec) -> float:
    """|x, y| of the box centre from the hole's centre at the first held-fixed contact, mm (NaN: none)."""
    if not np.isfinite(float(rec.truth["landing_t"])):
        return float("nan")
    return float(np.hypot(*rec.truth["align_R"][:2]) * 1e3)


def person_summary(recs) -> dict:
    """What the simulated person did: insertion rate, felt corrections, aim and landing errors."""
    inserted = [bool(r.truth["inserted"]) for r in recs]
    retries = [int(r.truth["haptic_retries"]) for r in recs]
    land = [landing_offset_mm(r) for r in recs]
    return {
        "insertion_rate": round(float(np.mean(inserted)), 4),
        "haptic_corrections": int(sum(k > 0 for k in retries)),  # demos that needed a felt retry
        "haptic_retries": retries,
        "reaction_delay_s": [round(float(r.truth["reaction_delay"]), 3) for r in recs],
        # the box's offset from the hole's centre at the first contact (the visual correction's result)
        "landing_offset_mm": [round(v, 3) if np.isfinite(v) else None for v in land],
    }


@register("demos", "synthetic", params=SyntheticParams)
class SyntheticDemos:
    """The built-in data source: a simulated person demonstrates the box-in-box task (lfd.synth)."""

    def __init__(self, params: SyntheticParams):
        self.params = params

    def resolve(self, ctx) -> tuple[Any, Any, int, Path, str]:
        layout = resolve_layout(ctx.cfg.markers)
        check_names(self.params, layout)
        task = ctx.cfg.task
        p = self.params
        seed = p.seed if p.seed is not None else int(ctx.rng("demos").integers(2**31))
        sensor = self.sensor(ctx)
        try:
            analog_ratio(p.mocap_hz, sensor)
        except ValueError as e:
            raise ConfigError(f"config error: {e}") from None
        key = cache_key(p, task, layout, seed, sensor)
        folder = Path(p.output_dir).expanduser() if p.output_dir else Path(ctx.cache_dir) / "synthetic" / key
        return layout, task, seed, folder, key

    @staticmethod
    def sensor(ctx) -> FTSensorConfig:
        return ctx.cfg.ft_sensor

    def __call__(self, ctx):
        p = self.params
        layout, task, seed, folder, key = self.resolve(ctx)  # validates names before any simulation
        sensor = self.sensor(ctx)
        t0 = time.perf_counter()
        progress = ctx.progress
        man, cached = _generate_cached(p, task, layout, seed, folder, key, progress, sensor, in_cache=not p.output_dir)
        recs = load_recordings(folder, p.n_trials)
        seconds = time.perf_counter() - t0
        inserted = [bool(r.truth["inserted"]) for r in recs]
        figures = []
        run_dir = Path(ctx.run_dir)
        if p.plot:
            f = plot_trial(recs[0], layout, ctx.figure_path("demos_trial_00.png"))
            figures.append(str(f.relative_to(run_dir)))
        if p.render:
            f = self._render(folder, recs[0], task, layout, ctx.figure_path("demos_scene.png"))
            if f is not None:
                figures.append(str(f.relative_to(run_dir)))
        summary = {
            "n_trials": p.n_trials,
            "duration_s": float(p.duration),
            "mocap_hz": float(p.mocap_hz),
            "ft_hz": float(sensor.rate_hz),
            "ft_sensor": describe(sensor),
            # deepest contact of each kind of pair over the trials, mm (the demonstration world's physics)
            # (a cache made before issue 29 has the box's labels: read under today's)
            "penetration_by_pair_mm": {
                lab: max(
                    {CONTACT_LABELS.get(k, k): v for k, v in pp.items()}.get(lab, 0.0)
                    for pp in man.get("penetration_by_pair_mm") or [{}]
                )
                for lab in ("held-fixed", "held-table", "pad-held")
            },
            "dropout_frac": float(np.mean([np.isnan(r.markers).any(-1).mean() for r in recs])),
            "all_inserted": bool(all(inserted)),
            "inserted": inserted,
            "tau_z_peak_Nm": [round(tau_z_peak(r), 4) for r in recs],
            "twist": bool(p.twist and task.twist_ok),
            **person_summary(recs),
            "phases": phase_means(recs),
            "files": [str(folder / f"trial_{i:02d}.c3d") for i in range(p.n_trials)],
            "truth_files": [str(folder / f"trial_{i:02d}.truth.npz") for i in range(p.n_trials)],
            "folder": str(folder),
            "cached": cached,
            "seed": int(seed),
            "clearance_m": float(task.clearance),
            "generation_s": man.get("seconds"),
            "seconds": round(seconds, 3),
        }
        return StageResult(artefacts={"recordings": recs}, summary=summary, figures=figures)

    @staticmethod
    def _render(folder: Path, rec, task, layout, out: Path) -> Path | None:
        """Two frames of trial 0 (box in the hand over the receptacle; the twist) from the overview camera."""
        tr = rec.truth
        names = list(tr["phase_names"])
        frames, labels = [], []
        for ph, frac in (("carry", 0.8), ("twist" if "twist" in names else "settle", 0.5)):
            k = names.index(ph)
            tq = tr["phase_t0"][k] + frac * (tr["phase_t1"][k] - tr["phase_t0"][k])
            frames.append(int(np.searchsorted(tr["t"], tq)))
            labels.append(f"trial 0, {ph}, t = {tr['t'][min(frames[-1], len(tr['t']) - 1)]:.1f} s")
        world = SynthWorld(task, layout, SyntheticParams())
        qpos = world.qpos_from_truth(tr["T_W_G"][frames], tr["T_W_B"][frames], tr["d_G"][frames])
        backend = render_frames((folder / "scene.xml").read_text(), qpos, out, labels=labels)
        return Path(out) if backend else None
