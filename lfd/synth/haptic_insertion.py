"""How the synthetic person inserts the box (a mixin of ``lfd.synth.simulate.SynthWorld``, whose model,
data, step ``dt`` and receptacle pose it uses): lower the box into the hole feeling for the landing,
and when it rests on the rim or jams in the lead-in, lift a little, move or turn it by what the hand
feels and press again, at most ``haptic_retries`` times.
"""

from __future__ import annotations

import numpy as np

from lfd.geometry import se3_inv
from lfd.synth.person import Plan, Track

NEAR = 0.006  # box bottom above the rim top before the insertion, m
# feeling the landing
FEEL_S = 0.02  # how often the person's touch is checked, s
STUCK_S = 0.2  # touching and not going down for this long = resting on the rim
STUCK_DESCENT = 0.0005  # m: less descent than this over STUCK_S is "not going down"
STUCK_TOUCH = 0.8  # fraction of STUCK_S in contact (a box resting on the rim chatters)
STUCK_ABOVE_FLOOR = 0.002  # m: the box's bottom this far above the floor is not seated
MZ_JAM = 0.02  # N*m about the vertical felt while stuck: the box is turned against the lead-in (rim landings: < 0.01)
RETRY_HOVER = 0.002  # box bottom above the rim top after lifting off for another try, m
RETRY_LIFT = 0.1  # lifting off and moving aside, in units of the planned insertion's duration
RETRY_DOWN = 0.33  # pressing down again, same units (a 25 s trial: 0.3 s and 1 s)


class HapticInsertion:
    """The insertion of one trial (``_insert``) and the move the person makes from a felt wrench
    (``_felt_step``); methods of ``SynthWorld``."""

    def _insert(
        self, tr: Track, plan: Plan, run, sens_parts: list, i0: int, q_near: np.ndarray, q_seat: np.ndarray, g: float
    ) -> tuple[float, np.ndarray, int, np.ndarray]:
        """Lower the box into the hole, feeling for the landing; a box that rests on the rim or the lead-in
        and does not go down makes the person lift a little, move it away from the side they feel it rest
        on (or turn it the way it pushes back, when it rests all round: a yaw jam) and press again (at
        most ``haptic_retries`` times; not if it starts going in while they react).

        What the person feels is the contact's centre of pressure on the receptacle (the side the box
        rests on), its torque about the vertical, and that the box stops going down while the hand still
        pushes. Returns the first contact's time (NaN: none), the box's [x, y, yaw] in {R} then (no
        contact: at the end), the number of retries and the hand's change [dx, dy] in {W}, dyaw (3,).
        """
        p = self.p
        chunk = max(1, int(round(FEEL_S / self.dt)))
        n_still = max(1, int(round(STUCK_S / self.dt)))
        landing, align, retries, shift = float("nan"), None, 0, np.zeros(3)
        i, z_hist, t_hist, calm, pending = i0, [], [], 0.0, None
        pace = plan.end("insert") - plan.start("insert")
        while i < int(round(plan.end("settle") / self.dt)):  # pressing until the settle ends
            j = min(i + chunk, int(round(plan.end("settle") / self.dt)))
            if pending is not None:
                j = min(j, int(round(pending[0] / self.dt)))
            run(i, j)
            sens = sens_parts[-1]
            ft, _, Tb, _ = self._unpack(sens)
            touch = sens[:, 22] < 1e-4  # held-fixed signed distance
            if np.isnan(landing) and touch.any():
                k = int(np.argmax(touch))
                landing = float((k + i + 1) * self.dt)
                align = self._box_R(Tb[max(k - 1, 0)])
            z = (se3_inv(self.T_W_R) @ Tb)[:, 2, 3]
            z_hist.extend(z)
            t_hist.extend(touch)
            i = j
            if pending is not None and i * self.dt >= pending[0] - 1e-9:
                t_r, step, z_felt = pending
                pending = None
                if z_felt - z_hist[-1] > STUCK_DESCENT:  # it went in while the person reacted
                    continue
                t_up = t_r + RETRY_LIFT * pace
                t_down = max(t_up + RETRY_DOWN * pace, plan.end("insert"))
                try:
                    plan.stretch("insert", t_down - plan.end("insert"))
                except ValueError:  # no time left in the trial for another try
                    continue
                retries += 1
                shift = shift + step
                tr.cut(t_r)
                q_up = q_near.copy()
                q_up[[0, 1, 3]] += shift
                q_up[2] -= NEAR - RETRY_HOVER
                q_down = q_seat.copy()
                q_down[[0, 1, 3]] += shift
                tr.key(t_up, q_up, g)
                tr.key(t_down, q_down, g)
                z_hist, t_hist, calm = [], [], t_up  # judge the new try only once the box is off the rim
                continue
            if (
                pending is not None
                or retries >= p.haptic_retries
                or i * self.dt < calm
                or len(z_hist) < n_still
                or np.mean(t_hist[-n_still:]) < STUCK_TOUCH
            ):
                continue
            # stuck: touching, not going down, not at the floor
            zz = np.asarray(z_hist[-n_still:])
            if zz[-1] < STUCK_ABOVE_FLOOR or zz[0] - zz[-1] > STUCK_DESCENT:
                continue
            pending = (i * self.dt + p.haptic_delay, self._felt_step(ft[-chunk:]), float(zz[-1]))
        if align is None:
            align = self._box_R(self._unpack(sens_parts[-1][-1:])[2][0])
        return landing, align, retries, shift

    def _felt_step(self, ft: np.ndarray) -> np.ndarray:
        """The person's move [dx, dy] in {W}, dyaw from what they feel (the reaction ``ft`` (K, 6) on {R}):
        a box that pushes back about the vertical is turned in the lead-in (a yaw jam): turn it the way it
        pushes; otherwise it rests on one side of the rim: move away from the contact's centre of pressure."""
        p = self.p
        w = -(ft - self.ft_rest).mean(0)  # on {R} by the box
        if w[2] > -0.2:  # hardly pressing: nothing to go by
            return np.zeros(3)
        if abs(w[5]) > MZ_JAM:
            return np.array([0.0, 0.0, -np.sign(w[5]) * np.radians(p.retry_deg)])
        cop_R = np.array([-w[4] / w[2], w[3] / w[2]])
        away = -cop_R / max(np.linalg.norm(cop_R), 1e-9)
        return np.r_[(self.T_W_R[:2, :2] @ away) * p.retry_step, 0.0]
