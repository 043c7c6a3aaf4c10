"""The demonstrations' MuJoCo world, compiled once: the task scene with the person's hand holding the
gripper on springs, and its sensors (the F/T reading at {R}, the gripper's and the box's poses, the finger
joints, the signed distances of the pairs whose penetration is reported). ``DemoScene`` steps it (one
rollout per stretch of controls), reads the sensor rows back, says when the box is seated and moves the
receptacle to a situation's pose; ``lfd.synth.simulate.SynthWorld`` is this scene with the person in it.
"""

from __future__ import annotations

import numpy as np

from lfd.geometry import matrix_to_quat, quat_to_matrix, se3_inv
from lfd.synth.params import SyntheticParams
from lfd.world import hand_held
from lfd.world import scene as S
from lfd.world.markers import Layout
from lfd.world.situations import Situation


def _quat_to_R(q: np.ndarray) -> np.ndarray:
    return quat_to_matrix(q, order="wxyz")


def yaw_of(R: np.ndarray) -> np.ndarray:
    """Yaw about z of rotations (..., 3, 3), rad."""
    return np.arctan2(R[..., 1, 0], R[..., 0, 0])


class DemoScene:
    """The scene compiled once for a task, a marker layout and a person (``params``: the hand's springs; the
    rest of the person, ``p``, is ``SynthWorld``'s)."""

    def __init__(self, task, layout: Layout, params: SyntheticParams):
        import mujoco

        self.task, self.layout, self.p = task, layout, params
        spec = S.build_scene(task, layout)
        self.hand = hand_held.add_hand(
            spec,
            task,
            layout,
            stiffness=params.stiffness,
            damping=params.damping,
            rot_stiffness=params.rot_stiffness,
            rot_damping=params.rot_damping,
        )
        g = self.hand.gripper
        for name, typ, obj in (
            ("G_pos", mujoco.mjtSensor.mjSENS_FRAMEPOS, g.site),
            ("G_quat", mujoco.mjtSensor.mjSENS_FRAMEQUAT, g.site),
            ("B_pos", mujoco.mjtSensor.mjSENS_FRAMEPOS, "B"),
            ("B_quat", mujoco.mjtSensor.mjSENS_FRAMEQUAT, "B"),
        ):
            spec.add_sensor(name=name, type=typ, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=obj)
        for j in g.finger_joints:
            spec.add_sensor(
                name=f"q_{j}", type=mujoco.mjtSensor.mjSENS_JOINTPOS, objtype=mujoco.mjtObj.mjOBJ_JOINT, objname=j
            )
        # signed distances of the pairs whose penetration is reported (negative = penetrating)
        B, G = mujoco.mjtObj.mjOBJ_BODY, mujoco.mjtObj.mjOBJ_GEOM
        for name, (t1, o1), (t2, o2) in (
            ("held-fixed", (B, "box"), (B, "receptacle")),  # the scene's body names for every task
            ("held-table", (G, "box_geom"), (G, "table")),
            ("pad-held", (G, f"{g.body}_pad1"), (G, "box_geom")),
            ("pad-held", (G, f"{g.body}_pad2"), (G, "box_geom")),
        ):
            spec.add_sensor(
                name=f"dist_{name}_{o1}",
                type=mujoco.mjtSensor.mjSENS_GEOMDIST,
                objtype=t1,
                objname=o1,
                reftype=t2,
                refname=o2,
                cutoff=0.001,
            )
        self.penetration_pairs = ("held-fixed", "held-table", "pad-held", "pad-held")
        self.spec = spec
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.T_W_R = self.T_W_R0 = S.T_W_R(task)  # T_W_R: this trial's (a Situation may move the receptacle)
        self._rec_id = m.body("receptacle").id
        self._rec_pose0 = (m.body_pos[self._rec_id].copy(), m.body_quat[self._rec_id].copy())
        self._qadr_hand = np.array([m.jnt_qposadr[m.joint(j).id] for j in self.hand.joints])
        self._qadr_box = m.jnt_qposadr[m.joint("box_free").id]
        self._act_hand = np.array([m.actuator(a).id for a in self.hand.actuators])
        self._act_grip = m.actuator(g.grip_actuator).id
        self.dt = m.opt.timestep
        # rest reading: the receptacle alone
        mujoco.mj_resetData(m, self.data)
        self.data.qpos[self._qadr_hand] = 0
        mujoco.mj_forward(m, self.data)
        self.ft_rest = self.data.sensordata[:6].copy()
        # tremor transfer of the hand springs at 10 Hz (pre-compensated so the gripper shows `tremor`)
        w = 2 * np.pi * 10.0
        m_lin = 0.4 + task.gripper.palm_mass + 2 * task.gripper.finger_mass + 0.01 + task.part_mass
        self._tremor_gain = params.stiffness / abs(params.stiffness - m_lin * w**2 + 1j * params.damping * w)

    # -- reading the sensors, stepping, placing ----------------------------------------------------
    def _unpack(self, sens: np.ndarray):
        ft = sens[:, :6]
        T_W_G = np.tile(np.eye(4), (len(sens), 1, 1))
        T_W_G[:, :3, 3] = sens[:, 6:9]
        T_W_G[:, :3, :3] = _quat_to_R(sens[:, 9:13])
        T_W_B = np.tile(np.eye(4), (len(sens), 1, 1))
        T_W_B[:, :3, 3] = sens[:, 13:16]
        T_W_B[:, :3, :3] = _quat_to_R(sens[:, 16:20])
        return ft, T_W_G, T_W_B, sens[:, 20:22]

    def _penetration(self, sens: np.ndarray) -> dict:
        dist = sens[:, 22 : 22 + len(self.penetration_pairs)]
        out: dict = {}
        for k, name in enumerate(self.penetration_pairs):
            out[name] = max(out.get(name, 0.0), float(max(0.0, -dist[:, k].min()) * 1e3))
        return out

    def _rollout(self, ctrl: np.ndarray) -> np.ndarray:
        import mujoco
        from mujoco import rollout

        m, d = self.model, self.data
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        state0 = np.empty(mujoco.mj_stateSize(m, spec))
        mujoco.mj_getState(m, d, state0, spec)
        state, sens = rollout.rollout(m, d, state0[None], ctrl[None], initial_warmstart=d.qacc_warmstart[None].copy())
        mujoco.mj_setState(m, d, state[0, -1], spec)
        mujoco.mj_forward(m, d)
        return sens[0]

    def seated(self, T_W_B: np.ndarray) -> np.ndarray:
        """Box seated: bottom within 1.5 mm of the floor, centre inside the hole, upright within 2 deg."""
        T_R_B = se3_inv(self.T_W_R) @ T_W_B
        z = T_R_B[..., 2, 3]
        xy = np.abs(T_R_B[..., :2, 3]).max(-1)
        tilt = np.degrees(np.arccos(np.clip(T_R_B[..., 2, 2], -1, 1)))
        return (np.abs(z) < 0.0015) & (xy < self.task.clearance + 0.001) & (tilt < 2.0)

    def qpos_from_truth(self, T_W_G: np.ndarray, T_W_B: np.ndarray, d_G: np.ndarray) -> np.ndarray:
        """(F, nq) model positions that show given true poses (for rendering a recorded trial)."""
        m = self.model
        T_W_G, T_W_B, d_G = np.atleast_3d(T_W_G), np.atleast_3d(T_W_B), np.atleast_1d(d_G)
        q = np.tile(m.qpos0, (len(d_G), 1))
        q[:, self._qadr_hand] = hand_held.hand_ctrl(T_W_G, self.hand.p0)
        q[:, self._qadr_box : self._qadr_box + 3] = T_W_B[:, :3, 3]
        q[:, self._qadr_box + 3 : self._qadr_box + 7] = matrix_to_quat(T_W_B[:, :3, :3], order="wxyz")
        for j in self.hand.gripper.finger_joints:
            q[:, m.jnt_qposadr[m.joint(j).id]] = (self.task.gripper.open_width - d_G) / 2
        return q

    def place(self, situation: Situation | None) -> None:
        """Put the (static) receptacle body where the situation says (None: where the task has it)."""
        m, i = self.model, self._rec_id
        if situation is None:
            self.T_W_R = self.T_W_R0
            m.body_pos[i], m.body_quat[i] = self._rec_pose0
        else:
            self.T_W_R = situation.T_W_R(self.T_W_R0)
            m.body_pos[i] = self.T_W_R[:3, 3]
            m.body_quat[i] = matrix_to_quat(self.T_W_R[:3, :3], order="wxyz")

    def _box_R(self, T_W_B: np.ndarray) -> np.ndarray:
        """[x, y, yaw] of the box in {R} (m, m, rad)."""
        T = se3_inv(self.T_W_R) @ T_W_B
        return np.array([T[0, 3], T[1, 3], yaw_of(T[:3, :3])])
