"""The controller's own model of the robot: what a Gen3 controller computes from its nominal description.

The replay's controller never reads the simulated arm's state. It has the project's URDF with its
published inertials and the task's gripper on the flange (no link, mass, friction or payload errors:
those are the simulated robot's, ``lfd.world.robot_error``), its base where the calibration believes it
(only the base's tilt matters: it sets gravity's direction in {S}), and what its sensors give:
the encoders' joint angles, a velocity estimated from them (``lfd.control.estimation``) and the
gripper's reported finger positions.

    own = OwnModel(robot_cfg, task, R_W_S_est)
    own.q[:] = q_believed                  # measured joints + the calibration's offsets
    T_S_E, J = own()                       # tool pose and Jacobian in {S} (cartesian control, adaptation)
    T_S_E = own.pose()                     # the pose alone
    own.bias(qd_est, fingers, out)         # gravity + Coriolis of arm and gripper at q, N m
    own.payload(weight, out)               # J_p^T (weight x m_box g up) at the tool: the held box's weight

Gravity is the model's gravity in {S}; the bias comes from ``mj_rne`` with zero acceleration after
``mj_kinematics`` / ``mj_comPos`` / ``mj_comVel``, the terms of MuJoCo's own ``qfrc_bias`` (the two agree
to rounding when the model is the truth: tests/sim/test_own_model.py).
"""

from __future__ import annotations

import numpy as np

from lfd.world.scene import GRAVITY

_SITE = "robot/tool"


class OwnModel:
    """The nominal arm + gripper with the base at the origin of {S}; ``q`` (7,) is the joint angle it is
    evaluated at (the caller writes it)."""

    def __init__(self, robot_cfg=None, task=None, R_W_S: np.ndarray | None = None):
        import mujoco

        from lfd.sim.robot import RobotIndex, add_robot
        from lfd.world.task import TaskConfig

        self.mj = mujoco
        task = task if task is not None else TaskConfig()
        spec = mujoco.MjSpec()
        spec.compiler.degree = False
        R_S_W = np.eye(3) if R_W_S is None else np.asarray(R_W_S, float)[:3, :3].T
        self.up_S = R_S_W @ np.array([0.0, 0.0, 1.0])  # world up seen in {S}
        spec.option.gravity = list(-GRAVITY * self.up_S)
        add_robot(spec, task, np.eye(4), robot_cfg)
        self.m = spec.compile()
        self.d = mujoco.MjData(self.m)
        self.idx = RobotIndex.of(self.m, task)
        self.site = self.idx.tool_site
        self.box_weight = float(task.part_mass) * GRAVITY  # what the controller believes the box weighs
        self.q = np.zeros(self.idx.qpos.stop - self.idx.qpos.start)
        self.jac = np.zeros((6, self.m.nv))
        self.T = np.eye(4)
        self._rne = np.zeros(self.m.nv)
        self._f = self.box_weight * self.up_S
        # views made once (this runs at 1 kHz: a view per call costs as much as the dynamics)
        d, ix = self.d, self.idx
        self._qpos, self._qvel, self._rne_arm = d.qpos[ix.qpos], d.qvel[ix.qvel], self._rne[ix.qvel]
        f = ix.finger_qpos
        contiguous = len(f) == 2 and f[1] == f[0] + 1
        self._fingers = d.qpos[int(f[0]) : int(f[0]) + 2] if contiguous else None
        self._jacp, self._jacp_arm = self.jac[:3], self.jac[:3, ix.qvel]
        self._jacr, self._jac_arm = self.jac[3:], self.jac[:, ix.qvel]
        self._site_R, self._site_p = d.site_xmat[self.site].reshape(3, 3), d.site_xpos[self.site]
        self._T_R, self._T_p = self.T[:3, :3], self.T[:3, 3]
        self._tmp = np.zeros(len(self.q))
        self._com_q = None  # q.tobytes() of the last mj_comPos (None: none yet; bytes compare in 0.1 us)

    def _kinematics(self) -> None:
        self._qpos[:] = self.q
        self.mj.mj_kinematics(self.m, self.d)

    def __call__(self):
        """(tool pose (4, 4), Jacobian (6, 7)) in {S} at ``q``."""
        if self._com_q == self.q.tobytes():  # the last bias() ran at this q: its kinematics serve
            self._read_pose()
        else:
            self.pose()
            self.mj.mj_comPos(self.m, self.d)  # (the Jacobian's terms; the pose does not depend on them)
            self._com_q = self.q.tobytes()
        self.mj.mj_jacSite(self.m, self.d, self._jacp, self._jacr, self.site)
        return self.T, self._jac_arm

    def pose(self):
        """The tool pose alone (4, 4) in {S} at ``q`` (the Jacobian's terms skipped)."""
        if self._com_q != self.q.tobytes():  # the kinematics move to another q: comPos is stale
            self._com_q = None
        self._kinematics()
        return self._read_pose()

    def _read_pose(self):
        self._T_R[:] = self._site_R
        self._T_p[:] = self._site_p
        return self.T

    def bias(self, qd: np.ndarray, fingers: np.ndarray | None, out: np.ndarray) -> np.ndarray:
        """Gravity + Coriolis/centrifugal torque (7,) of arm and gripper at ``q`` moving at ``qd`` (the
        fingers at their reported travel ``fingers`` (2,), m; None: where they were), into ``out``;
        leaves the model's kinematics at ``q`` for :meth:`payload`."""
        m, d, mj = self.m, self.d, self.mj
        if fingers is not None:
            if self._fingers is not None:
                self._fingers[:] = fingers
            else:
                d.qpos[self.idx.finger_qpos] = fingers
        self._qvel[:] = qd
        self._kinematics()
        mj.mj_comPos(m, d)
        self._com_q = self.q.tobytes()
        mj.mj_comVel(m, d)
        mj.mj_rne(m, d, 0, self._rne)
        out[:] = self._rne_arm
        return out

    def payload(self, weight: float, out: np.ndarray) -> np.ndarray:
        """J_p^T f (7,) at the tool for the held box, f = ``weight`` (0..1, the grasp's fade) x the box's
        nominal weight, upwards; uses the kinematics of the last :meth:`bias` or :meth:`__call__`."""
        self.mj.mj_jacSite(self.m, self.d, self._jacp, None, self.site)
        np.dot(self._f, self._jacp_arm, out=self._tmp)
        np.multiply(self._tmp, weight, out=out)
        return out
