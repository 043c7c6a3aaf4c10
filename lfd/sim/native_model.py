"""The MuJoCo model of the native replay engine (``lfd.sim.native`` steps it): the replay model with the
joint impedance law, gravity and payload compensation and the torque limits as actuators, a contact
sensor per pair of bodies that can touch, and the checks that a plan's controller and drawn robot
errors can run natively at all.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lfd.errors import LfdError
from lfd.kinematics.robot import RobotModel
from lfd.sim.contacts import geom_classes, pair_table
from lfd.sim.plan import ReplayPlan
from lfd.sim.robot import GRIPPER_PREFIX, PREFIX, RobotIndex
from lfd.sim.sensing import ft_columns
from lfd.sim.trial_setup import build_spec, compile_replay
from lfd.world.robot_error import IDEAL_DYNAMICS, NO_LAG_HZ

SUPPORTED = ("joint_impedance",)
PAYLOAD = "lfd_payload"  # the payload-compensation actuator
REF_SITE = "lfd_world"  # world-aligned site: the payload force's frame
CONTACT = "lfd_contact_"  # contact sensors, one per pair of bodies (or geoms) that can touch


def contact_pairs(m, classes) -> list[tuple[int, int, int, int, int]]:
    """(label, objtype1, id1, objtype2, id2) covering every geom pair that can touch: one entry per pair of
    bodies whose geom pairs share a pair type, else per geom (objtype 1 = body, 5 = geom)."""
    import mujoco

    BODY, GEOM = int(mujoco.mjtObj.mjOBJ_BODY), int(mujoco.mjtObj.mjOBJ_GEOM)
    tab = pair_table()
    geoms = np.flatnonzero((m.geom_contype != 0) | (m.geom_conaffinity != 0)).tolist()
    by_body: dict[tuple[int, int], list[tuple[int, int, int]]] = {}
    for i, g1 in enumerate(geoms):
        for g2 in geoms[i + 1 :]:
            b1, b2 = int(m.geom_bodyid[g1]), int(m.geom_bodyid[g2])
            w1, w2 = int(m.body_weldid[b1]), int(m.body_weldid[b2])
            if w1 == w2:  # one rigid piece (or both static): never in contact
                continue
            if (
                not m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_FILTERPARENT
                and w1
                and w2
                and (m.body_weldid[m.body_parentid[w1]] == w2 or m.body_weldid[m.body_parentid[w2]] == w1)
            ):
                continue  # parent and child: MuJoCo filters the pair
            if not (m.geom_contype[g1] & m.geom_conaffinity[g2] or m.geom_contype[g2] & m.geom_conaffinity[g1]):
                continue
            if b1 > b2:
                b1, b2, g1, g2 = b2, b1, g2, g1
            by_body.setdefault((b1, b2), []).append((g1, g2, int(tab[classes[g1], classes[g2]])))
    out = []
    for (b1, b2), pairs in by_body.items():
        if len({p[2] for p in pairs}) == 1:
            out.append((pairs[0][2], BODY, b1, BODY, b2))
            continue
        for g1 in sorted({p[0] for p in pairs}):
            sub = [p for p in pairs if p[0] == g1]
            if len({p[2] for p in sub}) == 1:
                out.append((sub[0][2], GEOM, g1, BODY, b2))
            else:
                out += [(p[2], GEOM, g1, GEOM, p[1]) for p in sub]
    return out


@dataclass
class NativeModel:
    m: object  # MjModel with the native controller
    idx: RobotIndex
    payload_act: int
    ft_cols: np.ndarray  # (6,) sensordata columns of the support reaction
    ft_contiguous: bool
    contact_cols: np.ndarray  # (S,) sensordata columns of the contact distances
    contact_label: np.ndarray  # (S,) index into LABELS
    limits: np.ndarray  # (n,) torque limits, N*m


def native_model(plan: ReplayPlan, params) -> NativeModel:
    """The replay model with the joint impedance law, gravity and payload compensation and the torque
    limits as actuators, plus contact sensors for the penetration per pair type."""
    import mujoco

    K = np.asarray(params.stiffness, float)
    D = np.asarray(params.damping, float)
    robot = RobotModel(plan.robot)
    limits = np.asarray(params.effort_limits if params.effort_limits is not None else robot.tau_max, float)
    if params.velocity_feedforward and np.any(K <= 0):
        raise LfdError(
            f"replay.engine=native: controller.velocity_feedforward needs stiffness > 0 on every joint, "
            f"got {K.tolist()}; use replay.engine=python"
        )
    spec = build_spec(plan)
    plain = spec.compile()
    idx0 = RobotIndex.of(plain, plan.task)
    pairs = contact_pairs(plain, geom_classes(plain, idx0.gripper_geoms))
    on = mujoco.mjtLimited.mjLIMITED_TRUE
    for j, name in enumerate(robot.joint_names):
        a = spec.actuator(PREFIX + "motor_" + name)
        a.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        a.gainprm = [K[j]] + [0.0] * 9
        a.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        a.biasprm = [0.0, -K[j], -D[j]] + [0.0] * 7
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        jt = spec.joint(PREFIX + name)
        jt.actfrclimited = on
        jt.actfrcrange = [-limits[j], limits[j]]
        jt.actgravcomp = True
    for b in spec.bodies:
        if b.name.startswith(PREFIX) or b.name.startswith(GRIPPER_PREFIX):
            b.gravcomp = 1.0
    spec.worldbody.add_site(name=REF_SITE)
    pa = spec.add_actuator(name=PAYLOAD, target=PREFIX + "tool", trntype=mujoco.mjtTrn.mjTRN_SITE, refsite=REF_SITE)
    pa.gear = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
    dist_only = 1 << int(mujoco.mjtConDataField.mjCONDATA_DIST)
    for s, (_, t1, i1, t2, i2) in enumerate(pairs):
        n1, n2 = mujoco.mj_id2name(plain, t1, i1), mujoco.mj_id2name(plain, t2, i2)
        if n1 is None or n2 is None:
            raise LfdError(
                f"replay.engine=native: a contact sensor needs named geoms; geom {i1 if n1 is None else i2} "
                f"of the replay model has no name"
            )
        spec.add_sensor(
            name=f"{CONTACT}{s}",
            type=mujoco.mjtSensor.mjSENS_CONTACT,
            objtype=mujoco.mjtObj(t1),
            objname=n1,
            reftype=mujoco.mjtObj(t2),
            refname=n2,
            intprm=[dist_only, 1, 1],
        )  # mindist, 1
    m = compile_replay(spec)
    cols = np.array(
        [m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, f"{CONTACT}{s}")] for s in range(len(pairs))],
        np.int64,
    )
    return NativeModel(
        m=m,
        idx=RobotIndex.of(m, plan.task),
        payload_act=mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, PAYLOAD),
        ft_cols=ft_columns(m),
        ft_contiguous=bool(np.all(np.diff(ft_columns(m)) == 1)),
        contact_cols=cols,
        contact_label=np.array([p[0] for p in pairs], np.int64),
        limits=limits,
    )


def check_native(plan: ReplayPlan) -> None:
    """One line if the plan's controller cannot run natively."""
    name = plan.controller.name
    if name not in SUPPORTED:
        raise LfdError(
            f"replay.engine=native: controller={name} is not available natively (supported: "
            f"{', '.join(SUPPORTED)}); use replay.engine=python"
        )
    # the native actuators see the true joint angle and velocity and compensate the true arm's gravity
    # (gravcomp): they would silently leave out every error the controller must not know
    bad = privileged_errors(plan.truth)
    if bad:
        raise LfdError(
            f"replay.engine=native: the robot's {', '.join(bad)} are modelled only by the python engine "
            f"(the native actuators read the true state); set {' '.join(IDEAL_ROBOT)} or use "
            "replay.engine=python"
        )


# the robot_error overrides that leave only what the native engine can honour (kinematic errors, friction)
IDEAL_ROBOT = tuple(
    f"robot_error.{k}={list(v) if isinstance(v, tuple) else v}".replace(" ", "") for k, v in IDEAL_DYNAMICS.items()
)


def privileged_errors(truth) -> list[str]:
    """The errors of a drawn robot that the native engine cannot model (empty: it can run it)."""
    if truth is None:
        return []
    out = []
    if truth.encoder_noise > 0 or truth.encoder_resolution > 0:
        out.append("encoder noise and quantisation")
    if np.any(np.isfinite(truth.stiffness) & (truth.stiffness > 0)):
        out.append("elastic joints")
    if (
        (truth.mass_scale is not None and np.any(truth.mass_scale != 1.0))
        or (truth.com_dp is not None and np.any(truth.com_dp != 0.0))
        or truth.payload_scale != 1.0
    ):
        out.append("mass, centre-of-mass and payload errors")
    if truth.torque_delay_s > 0 or truth.torque_bandwidth_hz < NO_LAG_HZ:
        out.append("actuator delay and lag")
    return out
