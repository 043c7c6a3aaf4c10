"""The simulated person: a metronome-paced hand path for one trial, with a person's variability.

The hand target is a 6-vector per physics step, [x y z yaw pitch roll] in the coordinates of the
hand servos (``lfd.world.hand_held.add_hand``), plus the grip command. Segments between keyframes follow
minimum-jerk profiles (how people move point to point). The person looks at what they do: the
plan is made in three stages, each from the simulated state at its start (the box where it lies,
the box as it sits in the hand after the lift, the box as it hovers over the receptacle), with a
visual error each time and, for the last look, a reaction time before the correction; then they
feel the landing (``lfd.synth.simulate``).

The person never reads the true box pose or the true in-hand transform: :class:`Perception` (drawn
once per demonstration) is what they see of the box at rest (the pose their grasp aims at) and what
they feel of the box's pose in the hand (the transform the carry is planned with).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# Nominal phase durations (s) for a 25 s trial; all but the first rest are scaled to the trial's
# duration and every one is jittered per trial.
PHASES: tuple[tuple[str, float], ...] = (
    ("rest", 0.8),  # still: the F/T sensor is tared here
    ("approach", 2.5),  # to 6 cm above the box
    ("descend", 1.3),  # down to the grasp
    ("close", 0.8),  # squeeze
    ("lift", 1.5),
    ("carry", 4.0),  # arc over to above the receptacle
    ("align", 1.2),  # fine alignment just above the rim
    ("insert", 3.0),  # down into the hole, pressing at the end
    ("settle", 0.5),
    ("twist", 3.6),  # a few degrees about the vertical and back, seated (the z-torque signature)
    ("open", 0.8),
    ("retreat", 2.0),
)
NOMINAL_DURATION = 25.0
TAIL_NOMINAL = NOMINAL_DURATION - sum(d for _, d in PHASES)  # final rest


def min_jerk(s: np.ndarray) -> np.ndarray:
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2)


def planar_pose(x: float, y: float, z: float, yaw: float) -> np.ndarray:
    """(4, 4) a pose translated by (x, y, z) and turned by yaw about its z axis."""
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = [x, y, z]
    return T


@dataclass(frozen=True)
class Perception:
    """One demonstration's perception errors, each [dx, dy, dz m, dyaw rad] in the perceived body's own
    frame: ``seen`` of the box at rest (vision), ``felt`` of the box in the hand after the lift (touch).
    The box lies flat on the table and is squeezed upright between the pads, so tilt is not misperceived."""

    seen: np.ndarray  # (4,)
    felt: np.ndarray  # (4,)

    @staticmethod
    def draw(rng: np.random.Generator, vision: float, vision_deg: float, felt: float, felt_deg: float) -> Perception:
        """Normal errors of the given 1-sigma sizes (m per axis, deg about the vertical), 8 draws from ``rng``."""
        z = rng.standard_normal(8)
        s = np.array([vision, vision, vision, np.radians(vision_deg), felt, felt, felt, np.radians(felt_deg)])
        e = z * s
        return Perception(seen=e[:4], felt=e[4:])

    def box_seen(self, T_W_B: np.ndarray) -> np.ndarray:
        """The box's pose as the person sees it (the truth composed with the vision error)."""
        return np.asarray(T_W_B, float) @ planar_pose(*self.seen)

    def in_hand_felt(self, T_G_B: np.ndarray) -> np.ndarray:
        """The box's pose in the hand as the person feels it (the truth composed with the touch error)."""
        return np.asarray(T_G_B, float) @ planar_pose(*self.felt)


@dataclass
class Plan:
    """Phase boundaries (s) of one trial."""

    names: list[str]
    t0: np.ndarray  # (P,) start of each phase
    t1: np.ndarray  # (P,) end
    duration: float

    def start(self, name: str) -> float:
        return float(self.t0[self.names.index(name)])

    def end(self, name: str) -> float:
        return float(self.t1[self.names.index(name)])

    def stretch(self, name: str, dt: float) -> None:
        """Phase ``name`` lasts ``dt`` longer; the later phases shift, the final rest shrinks.

        ValueError if the final rest would get shorter than 0.1 s.
        """
        k = self.names.index(name)
        if self.t1[-2] + dt > self.duration - 0.1:
            raise ValueError(f"phase {name!r} + {dt:.2f} s does not fit the trial duration {self.duration} s")
        self.t1[k:-1] += dt
        self.t0[k + 1 :] += dt


def plan_phases(
    rng: np.random.Generator,
    duration: float,
    timing_jitter: float,
    *,
    twist: bool = True,
    extra: dict[str, float] | None = None,
) -> Plan:
    """Phase timing: nominal (scaled to ``duration``), each x (1 + jitter N(0,1)) (clipped at 3 sigma).

    The first rest stays 0.8 s (the tare window); the final rest absorbs the jitter. ``twist=False``
    leaves the phase "twist" out (the final rest gets its time); ``extra`` adds seconds to named
    phases after the jitter (a reaction time does not scale with the trial's pace).
    """
    phases = [(n, v) for n, v in PHASES if twist or n != "twist"]
    rest0 = phases[0][1]
    scale = (duration - rest0) / (NOMINAL_DURATION - rest0)
    d = np.array([v for _, v in phases]) * scale
    d[0] = rest0
    d = d * (1 + timing_jitter * np.clip(rng.standard_normal(len(d)), -3, 3))
    names = [n for n, _ in phases] + ["rest_end"]
    for n, v in (extra or {}).items():
        d[names.index(n)] += v
    t1 = np.cumsum(d)
    tail = duration - t1[-1]
    if tail < 0.2 * scale:
        raise ValueError(f"phases ({t1[-1]:.2f} s) do not fit the trial duration {duration} s")
    t1 = np.append(t1, duration)
    t0 = np.concatenate([[0.0], t1[:-1]])
    return Plan(names, t0, t1, duration)


@dataclass
class Track:
    """Piecewise minimum-jerk keyframes of the hand target q (6,) and the grip command g."""

    t: list[float] = field(default_factory=list)
    q: list[np.ndarray] = field(default_factory=list)
    g: list[float] = field(default_factory=list)
    arc: list[np.ndarray] = field(default_factory=list)  # (6,) bell-shaped detour of the segment ending here

    def key(self, t: float, q, g: float, arc=None) -> None:
        self.t.append(float(t))
        self.q.append(np.asarray(q, float).copy())
        self.g.append(float(g))
        self.arc.append(np.zeros(6) if arc is None else np.asarray(arc, float))

    def cut(self, t: float) -> None:
        """Forget the keys after ``t`` and hold the target where it is at ``t`` (a change of plan)."""
        q, g = self.sample(np.array([float(t)]))
        keep = [i for i, tk in enumerate(self.t) if tk < t]
        self.t, self.q, self.g, self.arc = ([x[i] for i in keep] for x in (self.t, self.q, self.g, self.arc))
        self.key(t, q[0], g[0])

    def sample(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 6) q and (N,) g at times ``ts`` (held before the first and after the last key)."""
        kt = np.asarray(self.t)
        Q = np.stack(self.q)
        G = np.asarray(self.g)
        A = np.stack(self.arc)
        i = np.clip(np.searchsorted(kt, ts, side="right"), 1, len(kt) - 1)
        t0, t1 = kt[i - 1], kt[i]
        u = np.where(t1 > t0, (ts - t0) / np.maximum(t1 - t0, 1e-12), 1.0)
        u = np.clip(u, 0, 1)
        s = min_jerk(u)[:, None]
        q = Q[i - 1] + s * (Q[i] - Q[i - 1]) + np.sin(np.pi * u)[:, None] ** 2 * A[i]
        g = G[i - 1] + s[:, 0] * (G[i] - G[i - 1])
        before = ts < kt[0]
        q[before], g[before] = Q[0], G[0]
        return q, g


def tremor(rng: np.random.Generator, ts: np.ndarray, rms: np.ndarray, band=(8.0, 12.0), n: int = 3) -> np.ndarray:
    """(N, D) physiological tremor: per axis a sum of ``n`` sinusoids in ``band`` Hz, RMS ``rms`` (D,)."""
    rms = np.asarray(rms, float)
    D = rms.size
    f = rng.uniform(*band, size=(n, D))
    ph = rng.uniform(0, 2 * np.pi, size=(n, D))
    a = rng.uniform(0.5, 1.0, size=(n, D))
    a *= rms * np.sqrt(2) / np.sqrt((a**2).sum(0))  # RMS of a sum of sinusoids
    # slowly varying envelope (tremor waxes and wanes)
    env = 1 + 0.3 * np.sin(2 * np.pi * rng.uniform(0.1, 0.3, D) * ts[:, None] + rng.uniform(0, 2 * np.pi, D))
    return env * np.einsum("kd,nkd->nd", a, np.sin(2 * np.pi * f[None] * ts[:, None, None] + ph[None]))
