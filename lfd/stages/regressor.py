"""Stage ``regressor``: all trials' ``PoseTrajectory`` -> the ``Reference`` the robot follows.

Inputs: ``inputs["filter"]["trajectories"]`` (list of PoseTrajectory in {R}); a regressor with
``needs_task_frames`` (``tpgmm``) also gets ``inputs["filter"]["task_frames"]`` and the task's own
frames (the box at ``task.part_start``, {R}) as the frames of the reference.

Artefacts
---------
``reference`` (lfd.types.Reference), at uniform query times ``t`` (``regressor.rate_hz``, default
100 Hz) over the demonstrations' common duration [0, min_i duration_i] (s from each trial's start,
after the time alignment):

* ``p`` (T, 3) m, ``R`` (T, 3, 3) = R_ref exp(r_hat), ``d`` (T,) m: the regressed mean in {R}.
* ``cov`` (T, 7, 7): covariance of [p, r, d] (m, rad, m). Its rotation block is in the tangent
  space at R(t) as a right (body-side) perturbation: R = R(t) exp(delta), delta (rad) in the frame
  of R(t) (see ``lfd.stats.reference``); for GMR it is the total conditional covariance
  (within plus between components).
* ``wrench_mean`` (T, 6), ``wrench_cov`` (T, 6, 6): the demonstrations' wrench on {R} in {R}
  ([F N, M N*m]) resampled onto t (mean of the F/T samples within +-1/(2 rate) of each t), then
  the time-wise mean and ddof=1 covariance over the trials (None when no trial has a wrench).

``gmm`` (dict of arrays), the fitted model. For ``gmr``: ``weights`` (K,), ``means`` (K, 8),
``covariances`` (K, 8, 8) over xi = [t s, p m (3), r rad (3), d m] (``features``), in the units of
xi (not standardised); ``R_ref`` (3, 3) the chart centre (r = log(R_ref^T R_R_G)); ``shift`` (8,),
``scale`` (8,) the standardisation used for EM (z = (xi - shift) / scale; the reg_covar was added
in z units); ``converged``, ``n_iter``. Other regressors store their own parameters under the same
artefact name (``baseline``: t, mean, cov; ``promp``: mu_w, Sigma_w, Sigma_y, t_end; ``tpgmm``:
weights, means_z, covariances_z (standardised, block-diagonal over the frames), shift, scale,
chart_centres, frames, demo_frames, query_frames -- enough for ``lfd.stats.tpgmm.regenerate``),
always with ``R_ref`` and ``features``.

Summary section ``regressor``: name, n_components, fit_s, predict_s, rmse_vs_demos and
rmse_vs_timewise_mean ({pos_mm, rot_deg, finger_mm}: RMSE of the mean against every resampled
trial, and against the time-wise mean of the trials, rotations as geodesic angles), sigma_mean
(RMS of the predicted standard deviations), counts and the alignment; ``coverage`` (how many
trials observe the gripper per reference time, :mod:`lfd.stats.coverage`: min_count, the spans below
``regressor.min_trials_observed``, excluded_s, observed_fraction) and ``warnings`` (one line each,
:mod:`lfd.stats.checks`, also printed to stderr as ``lfd: warning: regressor: ...``).
"""

from __future__ import annotations

from typing import Any

from lfd import registry
from lfd.errors import InputError
from lfd.stage import StageResult, StageSpec
from lfd.stats.checks import demo_warnings, report_warnings
from lfd.stats.coverage import coverage_warnings
from lfd.stats.plots import plot_regression, plot_wrench
from lfd.stats.reference import regress
from lfd.stats.tpgmm import nominal_frames
from lfd.stats.wrench import resample_wrench


def run_regressor(ctx, inputs: dict[str, dict[str, Any]]) -> StageResult:
    try:
        trajectories = inputs["filter"]["trajectories"]
    except KeyError:
        raise InputError(
            "regressor: inputs['filter']['trajectories'] missing; expected the filter stage's list of PoseTrajectory"
        ) from None
    regressor = registry.build("regressor", ctx.cfg.regressor)
    task = ctx.cfg.task
    if getattr(regressor, "needs_task_frames", False):  # task-parameterised: the frames of every trial, the task's own
        regressor.task_frames = inputs["filter"].get("task_frames")
        regressor.query_frames = nominal_frames(task)
    seed = int(ctx.rng("regressor").integers(2**31 - 1))
    res = regress(regressor, list(trajectories), seed=seed)
    res.summary["warnings"] = report_warnings(
        "regressor", demo_warnings(trajectories, task.part_width) + coverage_warnings(res.summary["coverage"])
    )
    figures: list[str] = []
    if getattr(regressor.params, "figures", True):
        figures = write_figures(ctx, res)
    return StageResult(artefacts={"reference": res.reference, "gmm": res.gmm}, summary=res.summary, figures=figures)


def write_figures(ctx, res) -> list[str]:
    out = []
    mixture = getattr(res.regressor, "mixture", None)
    ref = res.reference
    p = plot_regression(
        ctx.figure_path("regressor_dims.png"),
        res.demos,
        ref.t,
        res.chart_mean,
        res.chart_cov,
        mixture,
        title=f"{res.regressor.name}: [p, r = log(R_ref^T R), d] in {{R}}, mean ±2σ",
    )
    out.append(p)
    if ref.wrench_mean is not None:
        W = resample_wrench(res.demos.wrench_t, res.demos.wrench, ref.t, 1.0 / res.regressor.params.rate_hz)
        out.append(plot_wrench(ctx.figure_path("regressor_wrench.png"), ref.t, W, ref.wrench_mean, ref.wrench_cov))
    return [str(q.relative_to(ctx.run_dir)) for q in out]


SPEC = StageSpec("regressor", ("regressor", "task"), ("filter",), run_regressor)
