"""The registered regressor ``tpgmm``: the task-parameterised GMM (:mod:`lfd.stats.tpgmm_model`) as a
stage's regressor, and the reference regenerated from its stored model for new frames.

The regressor stage hands it the filter's task frames of every trial (``params.frames``: the box at
rest before the grasp B0, the receptacle R); the stage's reference is the product for the task's
nominal frames (:func:`nominal_frames`, ``query=task``) or for the mean of the demonstrated ones
(``query=mean``). :func:`regenerate` rebuilds the reference for any other frames from the stage's
stored ``gmm`` artefact alone.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, field_validator

from lfd.errors import ConfigError, InputError
from lfd.geometry import karcher_mean_so3, rot_z, so3_angle, so3_exp, so3_log, so3_right_jacobian_inv
from lfd.limits import check_samples_per_component
from lfd.registry import register
from lfd.stats.dataset import FEATURES, Demos, unwrap_rotvec
from lfd.stats.em import EMError
from lfd.stats.gmr import FIT, MixtureFit
from lfd.stats.regressors import CommonParams, DemoRegressor
from lfd.stats.tpgmm_model import BLOCK, TPGMM
from lfd.types import Reference
from lfd.world.scene import box_rest_z_R


class TPGMMParams(CommonParams):
    n_components: int = Field(
        FIT.n_components,
        ge=1,
        le=1024,
        description="K, the number of Gaussians (each a "
        "product over the frames); gmr's default (docs/regressors.md, tpgmm)",
    )
    frames: list[str] = Field(
        ["B0", "R"],
        min_length=1,
        description="task frames the skill is seen from (names of the "
        "filter's task_frames: B0 = the held part at rest before the grasp (needs markers on it: "
        "markers=box), R = the fixed part)",
    )
    query: Literal["task", "mean"] = Field(
        "task",
        description="frames of the stage's reference: the task's own (the held part at task.part_start, {R}) or the "
        "mean of the demonstrated frames",
    )
    reg_covar: float = Field(FIT.reg_covar, gt=0, description=MixtureFit.model_fields["reg_covar"].description)
    max_iter: int = Field(FIT.max_iter, ge=1, le=100000, description=MixtureFit.model_fields["max_iter"].description)
    tol: float = Field(FIT.tol, gt=0, description=MixtureFit.model_fields["tol"].description)
    coarse: int = Field(FIT.coarse, ge=1, description=MixtureFit.model_fields["coarse"].description)

    @field_validator("frames")
    @classmethod
    def _unique(cls, v: list[str]):
        if len(set(v)) != len(v):
            raise ValueError(f"frames {v}: expected distinct names")
        return v


def nominal_frames(task) -> dict[str, np.ndarray]:
    """The task's own frames in {R}: B0 = the held part resting at ``task.part_start``, R = identity."""
    bx, by, yaw = task.part_start
    B0 = np.eye(4)
    B0[:3, :3] = rot_z(yaw)
    B0[:3, 3] = [bx, by, box_rest_z_R(task)]
    return {"B0": B0, "R": np.eye(4)}


def mean_frames(T: np.ndarray) -> np.ndarray:
    """(P, 4, 4) mean of (n, P, 4, 4) frames: mean position, Karcher mean rotation."""
    out = np.tile(np.eye(4), (T.shape[1], 1, 1))
    out[:, :3, 3] = T[:, :, :3, 3].mean(0)
    out[:, :3, :3] = karcher_mean_so3(np.swapaxes(T[:, :, :3, :3], 0, 1))
    return out


def pose_to_chart(p, R, d, cov, R_ref):
    """A pose Gaussian (right perturbation at R) -> [p, r, d] in the chart at R_ref and its covariance."""
    r = unwrap_rotvec(so3_log(R_ref.T @ R))
    J = np.broadcast_to(np.eye(7), cov.shape).copy()
    J[:, 3:6, 3:6] = so3_right_jacobian_inv(r)
    c = J @ cov @ np.swapaxes(J, 1, 2)
    return np.column_stack([p, r, d]), 0.5 * (c + np.swapaxes(c, 1, 2))


@register("regressor", "tpgmm", params=TPGMMParams)
class TPGMMRegressor(DemoRegressor):
    """The regressor stage hands it the filter's ``task_frames`` (``needs_task_frames``) and the
    task's nominal frames (``query_frames``) before ``fit``; ``reference_for`` regenerates a
    ``Reference`` for any other frames."""

    params: TPGMMParams
    needs_task_frames = True

    def __init__(self, params: TPGMMParams):
        super().__init__(params)
        self.task_frames: list | None = None
        self.query_frames: dict[str, np.ndarray] | None = None
        self._local: tuple | None = None

    @property
    def n_components(self) -> int:
        return self.params.n_components

    def trial_frames(self, trials: list[str]) -> np.ndarray:
        """(n, P, 4, 4) the configured frames of these trials, from the filter's task frames."""
        names = self.params.frames
        if not self.task_frames:
            raise InputError(
                "regressor=tpgmm: no task frames; expected the filter stage's task_frames artefact "
                "(inputs['filter']['task_frames'])"
            )
        by_trial = {f.trial: f for f in self.task_frames}
        out = []
        for tr in trials:
            f = by_trial.get(tr)
            if f is None:
                raise InputError(
                    f"regressor=tpgmm: trial {tr} has no task frames; the filter stage gave them for "
                    f"{', '.join(sorted(by_trial))}"
                )
            missing = [n for n in names if n not in f.names]
            if missing:
                hint = " (B0 needs markers on the box: markers=box)" if "B0" in missing else ""
                raise ConfigError(
                    f"config error: regressor.frames: {', '.join(missing)} not among trial {tr}'s task frames "
                    f"({', '.join(f.names)}){hint}"
                )
            out.append(np.stack([np.asarray(f.T[list(f.names).index(n)], float) for n in names]))
        return np.stack(out)

    def fit(self, demos: Demos, seed: int = 0) -> TPGMMRegressor:
        p = self.params
        self.R_ref = demos.R_ref
        frames = self.trial_frames(list(demos.trials))
        check_samples_per_component(int(sum(len(t) for t in demos.t)), p.n_components, dim=BLOCK)
        T_R_G = []
        for y in demos.y:
            T = np.tile(np.eye(4), (len(y), 1, 1))
            T[:, :3, 3] = y[:, :3]
            T[:, :3, :3] = demos.R_ref @ so3_exp(y[:, 3:6])
            T_R_G.append(T)
        self.demo_frames = frames
        self._demos = demos
        try:
            self.model = TPGMM(p.n_components, p.reg_covar, p.max_iter, p.tol, p.coarse).fit(
                demos.t, T_R_G, [y[:, 6] for y in demos.y], list(frames)
            )
        except EMError as e:
            raise InputError(f"regressor=tpgmm: {e}") from None
        self._local = None
        if p.query == "mean" or self.query_frames is None:
            self.query = mean_frames(frames)
        else:
            self.query = self.frames_array(self.query_frames)
        return self

    def frames_array(self, frames: dict[str, np.ndarray]) -> np.ndarray:
        """(P, 4, 4) in the order of ``params.frames`` from frames by name (poses in {R})."""
        missing = [n for n in self.params.frames if n not in frames]
        if missing:
            raise InputError(
                f"regressor=tpgmm: frames {', '.join(missing)} not given; expected poses of "
                f"{', '.join(self.params.frames)}"
            )
        return np.stack([np.asarray(frames[n], float) for n in self.params.frames])

    def predict_pose(self, t: np.ndarray, frames: np.ndarray | None = None):
        """p (T, 3), R (T, 3, 3), d (T,), cov (T, 7, 7) for frames (P, 4, 4) (default: the query frames);
        the frames' local GMR is kept for the last t, so new frames cost only the product."""
        t = np.asarray(t, np.float64)
        if self._local is None or not np.array_equal(self._local[0], t):
            self._local = (t.copy(), self.model.local_gmr(t))
        return self.model.predict(t, self.query if frames is None else frames, self._local[1])

    def predict(self, t: np.ndarray):
        return pose_to_chart(*self.predict_pose(t), self.R_ref)

    def pose_reference(self, t: np.ndarray):
        """(p, R, d, cov) straight from the product (no chart at R_ref on the way: any orientation)."""
        return self.predict_pose(t)

    def reference_for(self, frames: dict[str, np.ndarray], t: np.ndarray, like: Reference | None = None) -> Reference:
        """The Reference for new frames (by name, poses in {R}); wrench statistics copied from ``like``."""
        p, R, d, cov = self.predict_pose(t, self.frames_array(frames))
        return Reference(
            t=np.asarray(t, np.float64).copy(),
            p=p,
            R=R,
            d=d,
            cov=cov,
            wrench_mean=None if like is None else like.wrench_mean,
            wrench_cov=None if like is None else like.wrench_cov,
            regressor=self.name,
        )

    def own_frames_rmse(self, t: np.ndarray) -> dict[str, float]:
        """RMSE of each trial against the reference for that trial's own frames (the skill, not the
        spread of the frames): position mm, rotation deg (geodesic), finger distance mm."""
        Y = self._demos.resample(t)  # (n, T, 7) in the R_ref chart, NaN where unobserved
        e_p, e_r, e_d = [], [], []
        for y, F in zip(Y, self.demo_frames):
            p, R, d, _ = self.predict_pose(t, F)
            ok = np.all(np.isfinite(y), axis=1)
            e_p.append(np.linalg.norm(p[ok] - y[ok, :3], axis=1))
            e_r.append(so3_angle(np.swapaxes(R[ok], 1, 2) @ self.R_ref @ so3_exp(y[ok, 3:6])))
            e_d.append(d[ok] - y[ok, 6])
        rms = lambda e: float(np.sqrt(np.mean(np.concatenate(e) ** 2)))  # noqa: E731
        return {
            "pos_mm": round(1e3 * rms(e_p), 4),
            "rot_deg": round(float(np.degrees(rms(e_r))), 4),
            "finger_mm": round(1e3 * rms(e_d), 4),
        }

    def fit_report(self) -> dict:
        em = self.model.em_
        q = self.query
        own = {} if self._local is None else {"rmse_vs_demos_own_frames": self.own_frames_rmse(self._local[0])}
        return {
            **own,
            "em": "numpy",
            "init": "time",
            "n_iter": int(em.n_iter),
            "coarse_iter": int(self.model.coarse_iter_),
            "converged": bool(em.converged),
            "frames": list(self.params.frames),
            "query": self.params.query,
            "query_frames": {
                n: {
                    "xyz_mm": (1e3 * q[j, :3, 3]).round(3).tolist(),
                    "yaw_deg": round(float(np.degrees(np.arctan2(q[j, 1, 0], q[j, 0, 0]))), 4),
                }
                for j, n in enumerate(self.params.frames)
            },
        }

    def model_arrays(self) -> dict[str, np.ndarray]:
        return {
            **self.model.arrays(),
            "frames": np.array(self.params.frames),
            "demo_frames": self.demo_frames,
            "query_frames": self.query,
            "R_ref": self.R_ref,
            "features": np.array(FEATURES),
        }


def regenerate(gmm: dict[str, np.ndarray], frames: dict[str, np.ndarray], t: np.ndarray) -> tuple:
    """(p, R, d, cov) from the stage's stored ``gmm`` artefact alone, for frames by name (poses in {R})."""
    names = [str(n) for n in gmm["frames"]]
    missing = [n for n in names if n not in frames]
    if missing:
        raise InputError(f"tpgmm: frames {', '.join(missing)} not given; the model was fitted in {', '.join(names)}")
    return TPGMM.from_arrays(gmm).predict(t, np.stack([np.asarray(frames[n], float) for n in names]))
