"""Resource limits: a pre-flight memory estimate of a validated config, checked before any stage runs.

Each config field that sets a count, rate or size has a physical upper bound of its own (pydantic
``le=``); their products can still exceed the machine (a 200 x 200 base grid following a 1 kHz
reference of 10 minutes), so :func:`preflight` estimates the largest arrays each stage holds and
refuses, in one line, a run whose estimate exceeds the memory available now. The estimates are
deliberately rough (the dominant arrays only, float64); they err on the small side so that no run
that fits is refused.
"""

from __future__ import annotations

import math
import os
from typing import Any

from lfd.errors import ConfigError, InputError

F64 = 8
# recorded demonstrations state their count and common duration (``recorded_span``: read from the files'
# headers, first and last rows, a bag's metadata.yaml); where they cannot, this typical length and count
# stand in (the synthetic source states its own duration)
FILE_DEMO_DURATION_S = 60.0
FILE_DEMO_TRIALS = 4
# a (plugin) regressor without a query rate: a typical one, so that the estimate errs small
TYPICAL_RATE_HZ = 100.0
# a run may use at most this fraction of the memory available when it starts
MEMORY_FRACTION = 0.8
# the 8 features of the GMM (t, p, r, d)
GMM_DIM = 8


def available_memory_bytes() -> int | None:
    """MemAvailable from /proc/meminfo (Linux), else free physical pages; None when unknown."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def _field(section: Any, name: str, otherwise):
    """``section.name`` where the chosen implementation has that field, else what the estimate assumes
    (a file source states no duration; a regressor without K is one component)."""
    return getattr(section, name) if name in type(section).model_fields else otherwise


def estimates(cfg: Any) -> dict[str, tuple[float, str]]:
    """Stage -> (estimated peak bytes of its largest arrays, what dominates) for the configured stages of a
    validated config."""
    stages = set(cfg.stages)
    duration = float(_field(cfg.demos, "duration", FILE_DEMO_DURATION_S))
    n_demos = int(_field(cfg.demos, "n_trials", FILE_DEMO_TRIALS))
    span = getattr(cfg.demos, "recorded_span", None)  # recordings: their count and common duration
    if callable(span) and (found := span()) is not None:
        n_demos, duration = found
    rate = float(_field(cfg.regressor, "rate_hz", TYPICAL_RATE_HZ))
    T = duration * rate + 1  # reference samples
    out: dict[str, tuple[float, str]] = {}
    if "regressor" in stages:
        K = int(_field(cfg.regressor, "n_components", 1))
        # GMR: per query time and component a conditional mean and covariance; the reference's
        # (T, 7, 7) covariance; the resampled trials and their rotations (n, T, 7 + 2 x 9)
        per_t = K * (GMM_DIM * GMM_DIM + GMM_DIM) + 4 * 7 * 7 + n_demos * (7 + 18)
        out["regressor"] = (
            T * per_t * F64,
            f"{T:.3g} reference samples (regressor.rate_hz x the demonstrations' {duration:g} s) x K={K}",
        )
    if "placement" in stages:
        P = cfg.base_optimiser
        B = int(_field(P, "nx", 1)) * int(_field(P, "ny", 1)) * len(_field(P, "yaw_offsets", [0.0]))
        # PMP keeps q, qd (7 each) and 4 scalars per candidate base and reference sample
        out["placement"] = (
            B * T * 18 * F64,
            f"{B} candidate bases (base_optimiser.nx x ny x yaw_offsets) x {T:.3g} reference samples",
        )
    if "replay" in stages:
        r = cfg.replay
        span = duration + float(r.settle_s) + float(r.start_s)
        # per trial and logged sample: q, qd, tau (7 each), wrench 6, box pose 7, reference 7
        out["replay"] = (
            r.n_trials * span * r.log_rate_hz * 48 * F64,
            f"{r.n_trials} trials (replay.n_trials) x {span * r.log_rate_hz:.3g} logged samples",
        )
    return out


def _gb(b: float) -> str:
    return f"{b / 1e9:.3g} GB"


def preflight(cfg: Any, available: int | None = None) -> dict[str, float]:
    """Refuse (ConfigError, one line) a run whose estimated memory exceeds what is available.

    Returns the estimates in bytes (stage -> bytes); ``available`` overrides the machine's figure.
    """
    est = estimates(cfg)
    avail = available_memory_bytes() if available is None else available
    if avail:
        budget = MEMORY_FRACTION * avail
        for stage, (b, why) in est.items():
            if not math.isfinite(b) or b > budget:
                raise ConfigError(
                    f"config error: {stage} would need about {_gb(b)} of memory for {why}; "
                    f"{_gb(avail)} are available: lower these settings"
                )
    return {k: v[0] for k, v in est.items()}


def check_fits(need_bytes: float, what: str) -> None:
    """Refuse (InputError, one line naming ``what``) an allocation of ``need_bytes`` beyond MEMORY_FRACTION
    of the memory available now: a reader sizes its arrays from a file before it allocates them."""
    avail = available_memory_bytes()
    if avail and not need_bytes <= MEMORY_FRACTION * avail:
        raise InputError(f"{what} would need about {_gb(need_bytes)} of memory; {_gb(avail)} are available")


def check_samples_per_component(
    n_samples: int, n_components: int, dim: int = GMM_DIM, where: str = "regressor.n_components"
) -> None:
    """A full covariance in ``dim`` dimensions needs at least dim + 1 samples per component;
    fewer fit noise (or a singular matrix) and EM on many components takes hours. One line."""
    need = dim + 1
    if n_samples < need * n_components:
        raise InputError(
            f"{where}={n_components}: {n_samples} valid samples are "
            f"{n_samples / max(n_components, 1):.1f} per component; expected at least {need} per "
            f"component (full {dim}x{dim} covariances): use at most {max(n_samples // need, 1)} components"
        )
