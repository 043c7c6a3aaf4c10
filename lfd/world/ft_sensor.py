"""The 6-axis F/T sensor under the receptacle, one model for the demonstrations and the replay
(section ``ft_sensor``).

The physics gives the support reaction on the receptacle in {R} at the physics rate (its own weight
included). The sensor sees it through, in this order:

1. an anti-aliasing low-pass (Butterworth, ``filter_hz``, causal: the sensor's electronics run
   forward in time, so it also delays the signal by a millisecond or two), at the physics rate;
2. sampling at ``rate_hz`` (1 kHz, the rate of small lab sensors);
3. a per-trial offset (``bias_*``, 1 sigma), a linear drift of that offset (``drift_*_per_s``),
   white noise (``noise_*``) and quantisation to the resolution (``resolution_*``).

The lab then tares it: the mean of the first ``tare_s`` seconds (the robot or the person is
still then) is subtracted, and the wrench the box puts on {R} is -(output - tare)
(:func:`tare`). Both sides run :func:`sense` then :func:`tare` with the same section, so a
demonstration and a replay wrench differ only by what happened, not by how it was measured.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from lfd.registry import Params, register_section


class FTSensorConfig(Params):
    rate_hz: float = Field(1000.0, gt=0, le=10000, description="sample rate, Hz")
    filter_hz: float = Field(
        200.0, ge=0, le=5000, description="anti-aliasing low-pass cut-off, Hz (0: none; at most half the physics rate)"
    )
    filter_order: int = Field(2, ge=1, le=8, description="Butterworth order of the anti-aliasing filter")
    noise_force: float = Field(0.03, ge=0, description="white noise per force axis, N (1 sigma)")
    noise_torque: float = Field(0.0008, ge=0, description="white noise per torque axis, N*m")
    bias_force: float = Field(0.5, ge=0, description="per-trial offset per force axis, N (removed by the tare)")
    bias_torque: float = Field(0.01, ge=0, description="per-trial offset per torque axis, N*m")
    drift_force_per_s: float = Field(
        0.0012, ge=0, le=10, description="drift of the offset, N/s (1 sigma; left after the tare)"
    )
    drift_torque_per_s: float = Field(2e-5, ge=0, le=1, description="drift of the offset, N*m/s")
    resolution_force: float = Field(1 / 64, ge=0, description="quantisation step, N (0: none)")
    resolution_torque: float = Field(1 / 4000, ge=0, description="quantisation step, N*m (0: none)")
    tare_s: float = Field(
        0.3,
        gt=0,
        le=0.6,
        description="the tare averages the first tare_s seconds (nothing touches the receptacle then: the "
        "demonstrations rest 0.8 s, the replay holds replay.start_s and then moves far from it)",
    )


register_section("ft_sensor", FTSensorConfig)


def _per_axis(force: float, torque: float) -> np.ndarray:
    return np.array([force] * 3 + [torque] * 3)


def _butter(cfg: FTSensorConfig, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """(b, a) of the anti-aliasing Butterworth at the physics rate fs (cfg.filter_hz > 0)."""
    from scipy.signal import butter

    if cfg.filter_hz >= fs / 2:
        raise ValueError(f"ft_sensor.filter_hz={cfg.filter_hz} must be below half the physics rate ({fs / 2:g} Hz)")
    return butter(cfg.filter_order, cfg.filter_hz, fs=fs)


def _draws(cfg: FTSensorConfig, rng: np.random.Generator, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(bias (6,), drift (6,), noise (m, 6)), drawn from ``rng`` in this order."""
    bias = _per_axis(cfg.bias_force, cfg.bias_torque) * rng.standard_normal(6)
    drift = _per_axis(cfg.drift_force_per_s, cfg.drift_torque_per_s) * rng.standard_normal(6)
    noise = _per_axis(cfg.noise_force, cfg.noise_torque) * rng.standard_normal((m, 6))
    return bias, drift, noise


def _quantise(out: np.ndarray, res: np.ndarray, every: bool | None = None) -> np.ndarray:
    """out (m, 6) rounded to the resolution of each axis that has one (res > 0); ``every``: whether all
    have one, where the caller knows it already (a stream's call every period)."""
    if every is None:
        every = bool(np.all(res > 0))
    if every:
        return np.round(out / res) * res
    q = res > 0
    if q.any():
        out[:, q] = np.round(out[:, q] / res[q]) * res[q]
    return out


def lowpass(t: np.ndarray, x: np.ndarray, cfg: FTSensorConfig) -> np.ndarray:
    """The anti-aliasing filter on the physics signal x (N, 6) sampled at the uniform times t."""
    from scipy.signal import lfilter, lfilter_zi

    x = np.asarray(x, float)
    if cfg.filter_hz <= 0 or len(t) < 2:
        return x.copy()
    b, a = _butter(cfg, 1.0 / float(np.median(np.diff(t))))
    zi = lfilter_zi(b, a)[:, None] * x[:1]  # start at rest on the first sample
    y, _ = lfilter(b, a, x, axis=0, zi=zi)
    return y


def sample_times(duration: float, cfg: FTSensorConfig, t0: float = 0.0) -> np.ndarray:
    """The sensor clock over ``duration`` s from t0: t0 + j / rate_hz."""
    return t0 + np.arange(int(np.floor(duration * cfg.rate_hz + 1e-9)) + 1) / cfg.rate_hz


def sense(
    t: np.ndarray, reading: np.ndarray, ts: np.ndarray, cfg: FTSensorConfig, rng: np.random.Generator
) -> tuple[np.ndarray, dict]:
    """The sensor's output at the times ts from the physics reading (N, 6) at t.

    Returns (raw (len(ts), 6), truth: {"bias", "drift_per_s"}). Draws from ``rng`` in a fixed order:
    bias (6), drift (6), noise (len(ts), 6).
    """
    t = np.asarray(t, float)
    y = lowpass(t, reading, cfg)
    out = np.stack([np.interp(ts, t, y[:, k]) for k in range(6)], 1)
    bias, drift, noise = _draws(cfg, rng, len(ts))
    out = out + bias + drift * (ts - ts[0])[:, None] + noise
    out = _quantise(out, _per_axis(cfg.resolution_force, cfg.resolution_torque))
    return out, {"bias": bias, "drift_per_s": drift}


def tare(ts: np.ndarray, raw: np.ndarray, tare_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(wrench on {R} by what touches it = -(raw - tare), tare (6,)): the tare is the mean of the
    first tare_s seconds."""
    sel = ts < ts[0] + tare_s
    if not sel.any():
        sel = np.zeros(len(ts), bool)
        sel[0] = True
    zero = raw[sel].mean(0)
    return -(raw - zero), zero


def box_average(t: np.ndarray, y: np.ndarray, tq: np.ndarray, window: float | None) -> np.ndarray:
    """y (N, F) sampled at increasing t -> (T, F) at tq: the mean over |t - tq| <= window/2 where that
    holds samples (a box anti-aliasing filter before resampling a 1 kHz wrench to a 100 Hz clock),
    linear interpolation elsewhere / when window is None. The one resampling both sides' wrenches get."""
    out = np.stack([np.interp(tq, t, y[:, k]) for k in range(y.shape[1])], axis=1)
    if window:
        lo = np.searchsorted(t, tq - 0.5 * window, side="left")
        hi = np.searchsorted(t, tq + 0.5 * window, side="right")
        n = hi - lo
        c = np.concatenate([np.zeros((1, y.shape[1])), np.cumsum(y, axis=0)])
        has = n > 0
        out[has] = (c[hi[has]] - c[lo[has]]) / n[has, None]
    return out


def describe(cfg: FTSensorConfig) -> dict:
    """The sensor model in one line and its parameters (for summaries)."""
    f = "no filter" if cfg.filter_hz <= 0 else f"Butterworth order {cfg.filter_order} at {cfg.filter_hz:g} Hz"
    return {
        "model": f"6-axis F/T at {cfg.rate_hz:g} Hz, {f}, noise {cfg.noise_force:g} N / {cfg.noise_torque:g} N*m, "
        f"bias {cfg.bias_force:g} N, drift {cfg.drift_force_per_s:g} N/s, resolution "
        f"{cfg.resolution_force:g} N, tare {cfg.tare_s:g} s",
        **cfg.model_dump(mode="json"),
    }


def _interp_rows(x: np.ndarray, xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """np.interp of every column of fp (n, k) at once (its formula, held at the ends)."""
    if len(xp) == 1:
        return np.repeat(fp, len(x), axis=0)
    j = np.clip(np.searchsorted(xp, x, side="right") - 1, 0, len(xp) - 2)
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])[:, None]
    out = slope * (x - xp[j])[:, None] + fp[j]
    out[x <= xp[0]] = fp[0]
    out[x >= xp[-1]] = fp[-1]
    return out


class Stream:
    """:func:`sense` then :func:`tare`, online: the physics reading arrives in chunks and the sensor's
    tared samples come out as soon as they exist, the numbers :func:`sense` + :func:`tare` give on the
    whole trial (same filter state carried over the chunks; ``rng`` is drawn in :func:`sense`'s order,
    so pass a copy of the generator the offline call gets). Before ``tare_s`` has passed nothing comes
    out (the tare is not known yet)."""

    def __init__(self, t0: float, duration: float, dt_phys: float, cfg: FTSensorConfig, rng: np.random.Generator):
        from scipy.signal import lfilter_zi

        self.cfg, self.dt = cfg, float(dt_phys)
        self.t0 = float(t0)
        self.ts = sample_times(duration, cfg, t0)
        m = len(self.ts)
        bias, drift, noise = _draws(cfg, rng, m)
        self.res = _per_axis(cfg.resolution_force, cfg.resolution_torque)
        self.q_all = bool(np.all(self.res > 0))  # every axis quantised (_quantise's test, once)
        self.add = bias + drift * (self.ts - self.ts[0])[:, None] + noise  # what sense() adds
        # the sensor's clock on every stride-th physics sample (1 kHz on 2 kHz physics): a pick, no interpolation
        ratio = 1.0 / (cfg.rate_hz * self.dt)
        self.stride = int(round(ratio)) if ratio >= 1 and abs(ratio - round(ratio)) < 1e-9 else 0
        self.ba = None
        if cfg.filter_hz > 0:
            self.ba = _butter(cfg, 1.0 / self.dt)
            self._zi0 = lfilter_zi(*self.ba)[:, None]
        self.zi = None
        self.n_phys = 0  # physics samples seen
        self.last = None  # (t, y) of the last filtered physics sample (for samples between chunks)
        self.j = 0  # next sensor sample to produce
        self.raw = np.zeros((m, 6))
        self.zero = None
        self.n_tare = int(np.count_nonzero(self.ts < self.ts[0] + cfg.tare_s)) or 1

    def push(self, reading: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The physics reading of the next physics steps (k, 6) -> (times, wrench on {R}) of the sensor
        samples they complete (tared; empty until the tare is known)."""
        j0 = self.j if self.zero is not None else 0
        self.feed(reading)
        if self.zero is None:
            return self.ts[:0], np.zeros((0, 6))
        return self.ts[j0 : self.j], self.tared(j0, self.j)

    def tared(self, j0: int, j1: int) -> np.ndarray:
        """The wrench on {R} of samples j0..j1-1 (produced and tared)."""
        return -(self.raw[j0:j1] - self.zero)

    def feed(self, reading: np.ndarray) -> None:
        """The physics reading of the next physics steps (k, 6): produces the sensor samples they complete
        (``self.j`` of them so far; the tare ``self.zero`` once tare_s has passed)."""
        from scipy.signal import lfilter

        x = np.asarray(reading, float)
        if not len(x):
            return
        t = None if self.stride else self.t0 + (self.n_phys + np.arange(len(x))) * self.dt
        if self.ba is None:
            y = x
        else:
            if self.zi is None:
                self.zi = self._zi0 * x[:1]
            y, self.zi = lfilter(*self.ba, x, axis=0, zi=self.zi)
        n0 = self.n_phys
        self.n_phys += len(x)
        j0 = self.j
        if self.stride:
            j1 = min(len(self.ts), (self.n_phys - 1) // self.stride + 1)
            out = y[j0 * self.stride - n0 : (j1 - 1) * self.stride - n0 + 1 : self.stride] if j1 > j0 else None
        else:
            if self.last is not None:
                t, y = np.concatenate((self.last[0], t)), np.concatenate((self.last[1], y))
            self.last = (t[-1:], y[-1:])
            j1 = int(np.searchsorted(self.ts, t[-1] + 1e-12, side="right"))
            out = _interp_rows(self.ts[j0:j1], t, y) if j1 > j0 else None
        if j1 > j0:
            self.raw[j0:j1] = _quantise(out + self.add[j0:j1], self.res, self.q_all)
            self.j = j1
        if self.zero is None and self.j >= self.n_tare:
            self.zero = self.raw[: self.n_tare].mean(0)
