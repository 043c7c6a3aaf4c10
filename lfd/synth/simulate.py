"""Simulate one demonstration: the person's hand pulls the gripper through springs, in MuJoCo.

``SynthWorld(task, layout, params)`` compiles the scene once (``lfd.synth.demo_scene``: the scene, the
hand on its springs, the sensors and reading them); ``world.simulate(rng)`` runs one trial at the 1 kHz
physics rate and returns the true signals (no sensor noise yet: ``lfd.synth.record`` adds the lab). How
the person feels for the landing and retries: ``lfd.synth.haptic_insertion``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lfd.geometry import matrix_to_quat, rot_z, se3_inv
from lfd.synth.demo_scene import DemoScene, yaw_of
from lfd.synth.haptic_insertion import NEAR, HapticInsertion
from lfd.synth.person import Perception, Plan, Track, plan_phases, planar_pose, tremor
from lfd.world import hand_held
from lfd.world import scene as S
from lfd.world.situations import Situation

LIFT_HEIGHT = 0.12  # m above the grasp
HOVER = 0.025  # box bottom above the rim top at the end of the carry, m


@dataclass
class TrialSim:
    """One simulated trial at the physics rate (times are the end of each step)."""

    t: np.ndarray  # (N,) s
    ft_reading: np.ndarray  # (N, 6) F/T sensor output in {R}: support reaction on the receptacle (weight included)
    ft_rest: np.ndarray  # (6,) the reading with nothing touching the receptacle
    T_W_G: np.ndarray  # (N, 4, 4)
    T_W_B: np.ndarray  # (N, 4, 4)
    d_G: np.ndarray  # (N,) finger distance (inner faces of the pads), m
    finger_q: np.ndarray  # (N, 2) closing travel of finger 1 (+x side) and finger 2, m
    q_target: np.ndarray  # (N, 6) hand target [x y z yaw pitch roll]
    grip: np.ndarray  # (N,) grip command (finger travel), m
    plan: Plan
    box_start_R: np.ndarray  # (3,) [x, y, yaw] of the box's initial pose in {R}
    seated: np.ndarray  # (N,) bool: box seated in the receptacle
    inserted: bool  # seated at the end of the trial (after the gripper let go)
    penetration_by_pair_mm: dict  # deepest penetration of each kind of contact pair over the trial, mm
    reaction_delay: float  # s from the last look to the start of the correction
    aim_R: np.ndarray  # (3,) [x, y, yaw] in {R} the person aimed the box at (their visual error; m, m, rad)
    perception: Perception  # what the person saw of the box at rest and felt of it in the hand (their errors)
    align_R: np.ndarray  # (3,) [x, y, yaw] of the box in {R} at the landing (first contact), after the correction
    landing_t: float  # s, first held-fixed contact (NaN: none)
    haptic_retries: int  # felt landings on the rim the person corrected (lift, move aside, press again)


def _pose(p, R=None) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    if R is not None:
        T[:3, :3] = R
    return T


class SynthWorld(HapticInsertion, DemoScene):
    """The demonstrations' scene (``DemoScene``) with the person in it: ``simulate`` runs one trial."""

    # -- the person's helpers ------------------------------------------------------------------------
    def _ctrl(self, track: Track, ts: np.ndarray, trem: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q, g = track.sample(ts)
        q_t = q + trem
        ctrl = np.zeros((len(ts), self.model.nu))
        ctrl[:, self._act_hand] = q_t
        ctrl[:, self._act_grip] = g
        return ctrl, q_t, g

    def _look_error(self, rng: np.random.Generator) -> np.ndarray:
        """[x, y, yaw] error of one look at the box relative to the hole (m, m, rad; visual_error, visual_deg)."""
        p = self.p
        return np.array(
            [
                p.visual_error * rng.standard_normal(),
                p.visual_error * rng.standard_normal(),
                np.radians(p.visual_deg) * rng.standard_normal(),
            ]
        )

    def _aim_bias(self) -> np.ndarray:
        """[x, y, yaw] of the person's systematic aim in {R} (aim_bias, aim_bias_deg)."""
        return np.array([*self.p.aim_bias, np.radians(self.p.aim_bias_deg)])

    # -- one trial ---------------------------------------------------------------------------------
    def simulate(self, rng: np.random.Generator, situation: Situation | None = None) -> TrialSim:
        """One trial; ``situation`` moves the box start and the receptacle (None: the task's own)."""
        import mujoco

        p, task, m, d = self.p, self.task, self.model, self.data
        self.place(situation)
        # the person's perception of this demonstration, from a child of its generator (the trial's own
        # draws below stay what they were without it)
        seen = Perception.draw(rng.spawn(1)[0], p.vision_error, p.vision_deg, p.felt_error, p.felt_deg)
        H = task.depth
        delay = float(rng.uniform(*p.reaction_delay))
        twists = p.twist and task.twist_ok  # a twist about the vertical of a round part means nothing
        plan = plan_phases(rng, p.duration, p.timing_jitter, twist=twists, extra={"align": delay})
        n = int(round(p.duration / self.dt))
        ts = (np.arange(n) + 1) * self.dt  # time at the end of each step
        trem = np.zeros((n, 6))
        lin = tremor(rng, ts, np.full(3, p.tremor / self._tremor_gain), band=p.tremor_band)
        trem[:, :3] = lin
        trem[:, 3:] = tremor(rng, ts, np.full(3, np.radians(0.02)), band=p.tremor_band)

        # box initial placement (the person sees where it lies)
        bx, by, byaw = task.part_start
        box_R = np.array(
            [
                bx + task.held_sigma[0] * rng.standard_normal(),
                by + task.held_sigma[0] * rng.standard_normal(),
                byaw + np.radians(task.held_sigma[1]) * rng.standard_normal(),
            ]
        )
        if situation is not None:
            box_R = box_R + np.asarray(situation.held)
        T_W_B0 = self.T_W_R0 @ _pose([box_R[0], box_R[1], S.box_rest_z_R(task)], rot_z(box_R[2]))
        if situation is not None:  # the start as seen from this trial's receptacle
            T_R_B0 = se3_inv(self.T_W_R) @ T_W_B0
            box_R = np.array([T_R_B0[0, 3], T_R_B0[1, 3], yaw_of(T_R_B0[:3, :3])])
        # grasp on the box as the person sees it: above its centre, with the person's via-point offsets
        deg = np.radians(p.via_deg)
        T_B_Ggrasp = _pose(
            [
                p.via_offset * rng.standard_normal(),
                p.via_offset * rng.standard_normal(),
                task.grasp_height + p.via_offset * rng.standard_normal(),
            ],
            rot_z(deg * rng.standard_normal()) @ hand_held.R_HAND_G,
        )
        T_W_Ggrasp = seen.box_seen(T_W_B0) @ T_B_Ggrasp
        # a small tilt of the hand while grasping
        q_grasp = hand_held.hand_ctrl(T_W_Ggrasp, self.hand.p0)
        q_grasp[4:] += 0.3 * deg * rng.standard_normal(2)
        q_start = np.zeros(6)
        q_start[:3] = 0.01 * rng.standard_normal(3)
        q_start[3] = q_grasp[3] + np.radians(5) * rng.standard_normal()
        q_pre = q_grasp.copy()
        q_pre[2] += 0.06
        g_close = self.hand.gripper.finger_travel

        mujoco.mj_resetData(m, d)
        d.qpos[self._qadr_hand] = q_start + trem[0]
        qb = d.qpos[self._qadr_box : self._qadr_box + 7]
        qb[:3] = T_W_B0[:3, 3]
        qb[3:] = (
            matrix_to_quat(T_W_B0[:3, :3], order="wxyz")
            if situation is not None
            else [np.cos((box_R[2] + task.yaw_W_R) / 2), 0, 0, np.sin((box_R[2] + task.yaw_W_R) / 2)]
        )
        mujoco.mj_forward(m, d)

        tr = Track()
        tr.key(0.0, q_start, 0.0)
        tr.key(plan.end("rest"), q_start, 0.0)
        arc = np.zeros(6)
        arc[2] = 0.03
        tr.key(plan.end("approach"), q_pre, 0.0, arc)
        tr.key(plan.end("descend"), q_grasp, 0.0)
        tr.key(plan.end("close"), q_grasp, g_close)
        q_lift = q_grasp.copy()
        q_lift[2] += LIFT_HEIGHT
        tr.key(plan.end("lift"), q_lift, g_close)

        sens_parts = []
        ctrl_parts, qt_parts, g_parts = [], [], []

        def run(i0: int, i1: int):
            ctrl, qt, g = self._ctrl(tr, ts[i0:i1], trem[i0:i1])
            sens_parts.append(self._rollout(ctrl))
            ctrl_parts.append(ctrl)
            qt_parts.append(qt)
            g_parts.append(g)

        iA = int(round(plan.end("lift") / self.dt))
        run(0, iA)

        # stage B: the box as the person feels it sit in the hand -> carry it over the receptacle
        _, Tg, Tb, _ = self._unpack(sens_parts[-1][-1:])
        T_G_B = seen.in_hand_felt(se3_inv(Tg[0]) @ Tb[0])
        ff = q_lift - hand_held.hand_ctrl(Tg[0], self.hand.p0)  # what the springs carry (box weight, tilt)
        e = self._look_error(rng) + self._aim_bias()

        def q_for_box(T_R_B: np.ndarray) -> np.ndarray:
            T_W_G = self.T_W_R @ T_R_B @ se3_inv(T_G_B)
            q = hand_held.hand_ctrl(T_W_G, self.hand.p0) + ff
            q[3] = q_lift[3] + np.angle(np.exp(1j * (q[3] - q_lift[3])))  # no 2 pi jumps
            return q

        q_hover = q_for_box(_pose([e[0], e[1], H + HOVER], rot_z(e[2])))
        q_near = q_for_box(_pose([e[0], e[1], H + NEAR], rot_z(e[2])))
        arc = np.zeros(6)
        arc[2] = 0.04
        arc[:2] = p.carry_offset * rng.standard_normal(2)
        tr.key(plan.end("carry"), q_hover, g_close, arc)
        t_look = plan.start("align") + 0.6 * (plan.end("align") - delay - plan.start("align"))
        tr.key(t_look, q_near, g_close)
        iB = int(round(t_look / self.dt))
        run(iA, iB)

        # stage C: look again, correct what is seen after the reaction delay, insert feeling for the
        # landing (retry from a felt landing on the rim), twist, let go, retreat
        _, Tg, Tb, _ = self._unpack(sens_parts[-1][-1:])
        T_R_Bact = se3_inv(self.T_W_R) @ Tb[0]
        n2, b2 = self._look_error(rng), self._aim_bias()
        # what they see of the box over the hole (yaw + translation), off by the look's error in the box's frame
        T_R_Bseen = _pose(T_R_Bact[:3, 3], rot_z(yaw_of(T_R_Bact[:3, :3]))) @ se3_inv(
            planar_pose(n2[0], n2[1], 0.0, n2[2])
        )
        T_R_Bdes = _pose([b2[0], b2[1], T_R_Bact[2, 3]], rot_z(b2[2]))  # the hole's centre, their aim bias added
        C_R = T_R_Bdes @ se3_inv(T_R_Bseen)
        T_aim = C_R @ _pose(T_R_Bact[:3, 3], rot_z(yaw_of(T_R_Bact[:3, :3])))  # where the correction puts the box
        e2 = np.array([T_aim[0, 3], T_aim[1, 3], yaw_of(T_aim[:3, :3])])
        C_W = self.T_W_R @ C_R @ se3_inv(self.T_W_R)
        C_W[2, 3] = 0.0  # keep the height
        T_near = hand_held.hand_pose(q_near - ff, self.hand.p0)
        q_near_c = hand_held.hand_ctrl(C_W @ T_near, self.hand.p0) + ff
        q_near_c[3] = q_near[3] + np.angle(np.exp(1j * (q_near_c[3] - q_near[3])))
        tr.key(t_look + delay, q_near, g_close)  # what was seen is acted on only after the reaction time
        tr.key(plan.end("align"), q_near_c, g_close)
        push = p.push_force / p.stiffness
        q_seat = q_near_c.copy()
        q_seat[2] += -(H + NEAR) - ff[2] - push
        q_seat[4:] -= ff[4:]  # seated: the receptacle carries the box, the wrist relaxes
        tr.key(plan.end("insert"), q_seat, g_close)
        i_ins = int(round(plan.start("insert") / self.dt))
        run(iB, i_ins)
        landing_t, align_R, retries, shift = self._insert(tr, plan, run, sens_parts, i_ins, q_near_c, q_seat, g_close)
        q_seat = q_seat.copy()
        q_seat[[0, 1, 3]] += shift
        i_done = int(round(plan.end("settle") / self.dt))
        tr.key(plan.end("settle"), q_seat, g_close)
        if twists:
            twist = np.radians(p.twist_deg + p.twist_jitter_deg * rng.standard_normal())
            t0, t1 = plan.start("twist"), plan.end("twist")
            q_tw = q_seat.copy()
            q_tw[3] += twist
            tr.key(t0 + (t1 - t0) / 3, q_tw, g_close)
            tr.key(t0 + 2 * (t1 - t0) / 3, q_tw, g_close)
            tr.key(t1, q_seat, g_close)
        q_open = q_seat.copy()
        q_open[2] += push
        tr.key(plan.end("open"), q_open, 0.0)
        q_up = q_open.copy()
        q_up[2] += LIFT_HEIGHT
        tr.key(plan.end("retreat"), q_up, 0.0)
        tr.key(p.duration, q_up, 0.0)
        run(i_done, n)

        sens = np.concatenate(sens_parts)
        ft, T_W_G, T_W_B, fq = self._unpack(sens)
        d_G = self.task.gripper.open_width - fq.sum(1)
        seated = self.seated(T_W_B)
        return TrialSim(
            t=ts,
            ft_reading=ft,
            ft_rest=self.ft_rest.copy(),
            T_W_G=T_W_G,
            T_W_B=T_W_B,
            d_G=d_G,
            finger_q=fq,
            q_target=np.concatenate(qt_parts),
            grip=np.concatenate(g_parts),
            plan=plan,
            box_start_R=box_R,
            seated=seated,
            inserted=bool(seated[-50:].all()),
            penetration_by_pair_mm=self._penetration(sens),
            reaction_delay=delay,
            aim_R=e2,
            perception=seen,
            align_R=align_R,
            landing_t=landing_t,
            haptic_retries=retries,
        )
