"""The replay stage's plan: the ``ReplayPlan`` its trials run, from the config and the artefacts.

The robot stands at its *true* base with its *true* offsets; the controller knows only the calibration's
estimates: q_hat is retargeted to the estimated base (same tool path in {R}) and the joint targets are
q_hat - dq_est on the measured joints.
"""

from __future__ import annotations

import numpy as np

from lfd.calibration.core import retarget
from lfd.calibration.methods import numpy_kinematics
from lfd.control.felt_release import release_room_s
from lfd.kinematics.robot import RobotModel
from lfd.sim.held_start import nominal_held_start
from lfd.sim.plan import ReplayPlan
from lfd.sim.true_arm import draw_sim_robot
from lfd.world.scene import T_W_R


def prepare_plan(cfg, placement, cal, seed: int = 0, truth=None, reference=None):
    """ReplayPlan from the validated config and the artefacts: truth, retargeted q_hat, the controller and
    adaptation sections, the plugin folders the workers discover (``cfg.plugin_dirs``); ``seed``:
    the trials' sensor noise and physics draws (trial i: default_rng([seed, i])); ``truth``: the simulated
    robot (a ``RobotTruth``; None = drawn from ``cfg.robot_error``); ``reference``: the regressor's (its
    wrench statistics go to an adaptation policy)."""
    model = RobotModel(cfg.robot)
    truth = truth if truth is not None else draw_sim_robot(cfg.robot_error, placement.T_R_S, cfg.robot)
    if cal.dq_true is None or cal.T_R_S_true is None:
        dq_true, T_true = truth.dq, truth.T_R_S
    else:
        dq_true, T_true = np.asarray(cal.dq_true, float), np.asarray(cal.T_R_S_true, float)
    q_hat = np.asarray(placement.q, float)
    retarget_err = 0.0
    if not np.allclose(cal.T_R_S, placement.T_R_S, atol=1e-12):
        fk, jac = numpy_kinematics(model)
        q_hat, err = retarget(fk, jac, q_hat, placement.T_R_S, cal.T_R_S)
        retarget_err = float(err.max())
    qd_hat = np.gradient(q_hat, placement.t, axis=0) if len(placement.t) > 1 else np.zeros_like(q_hat)
    box_start = nominal_held_start(
        cfg.replay, placement.t, placement.q, placement.d, placement.T_R_S, cfg.task, cfg.robot
    )
    replay = cfg.replay
    adaptation = cfg.adaptation
    room = 0.0
    if (
        adaptation.name != "none" or cfg.task.release.mode == "felt"
    ):  # room for a held clock: a policy's, a felt release's
        room = (float(adaptation.extra_s) if adaptation.name != "none" else 0.0) + release_room_s(cfg.task)
        replay = replay.model_copy(update={"settle_s": replay.settle_s + room})
    w = None
    if reference is not None and reference.wrench_mean is not None:
        w = {
            "t": np.asarray(reference.t, float),
            "mean": np.asarray(reference.wrench_mean, float),
            "cov": None if reference.wrench_cov is None else np.asarray(reference.wrench_cov, float),
        }
    plan = ReplayPlan(
        task=cfg.task,
        robot=cfg.robot,
        replay=replay,
        controller=cfg.controller,
        plugin_dirs=list(cfg.plugin_dirs),
        T_W_S_true=T_W_R(cfg.task) @ T_true,
        dq_true=dq_true,
        dq_est=np.asarray(cal.dq, float),
        t=np.asarray(placement.t, float),
        q_hat=q_hat,
        qd_hat=qd_hat,
        d=np.asarray(placement.d, float),
        box_start=box_start,
        ft_sensor=cfg.ft_sensor,
        seed=int(seed),
        truth=truth,
        adaptation=adaptation,
        T_R_S_est=np.asarray(cal.T_R_S, float),
        demo_wrench=w,
        adapt_room_s=room,
        demo_pose=None
        if reference is None
        else {
            "t": np.asarray(reference.t, float),
            "R": np.asarray(reference.R, float),
            "cov": np.asarray(reference.cov, float),
        },
    )
    return plan, retarget_err
