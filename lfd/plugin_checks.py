"""Checks on what a plugin's implementation returns, and where a plugin's exception came from.

``checked(entry, obj)`` (called by ``registry.build`` for implementations that are not built-in)
wraps the methods whose outputs a stage relies on, so a wrong shape ends in one line naming the
plugin, the method, the expected and the received shapes, at the stage boundary instead of as an
IndexError deep inside a later stage:

* regressor ``predict(t)`` -> mean (T, 7), cov (T, 7, 7) for T query times;
* filter ``process(rec, markers)`` -> (PoseTrajectory with t (N,), p_R_G (N, 3), R_R_G (N, 3, 3),
  d_G (N,), valid (N,)), report dict);
* cost ``value_grad``: called once when the cost is bound to the robot, on a batch of 2 home
  poses, before the solver compiles its step: h (B,), dh/dq (B, n);
* adaptation ``__call__(obs)`` -> a ``Command`` (offset (6,), rate);
* controller ``__call__(k, state)`` -> joint torques of the shape of ``state.q``;
* calibration ``__call__(...)`` -> (``lfd.types.Calibration``, info dict);
* base_optimiser ``optimise(...)`` -> an ``OptimiseResult`` (``best``, ``best_score``, ``grid``).

Built-in implementations are not wrapped (no cost, results unchanged).
"""

from __future__ import annotations

import contextlib
import functools
import inspect
import os
import traceback
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from lfd.errors import InputError, LfdError
from lfd.plugin_deadline import deadline
from lfd.types import Calibration

CHART_DIM = 7  # [p (3), r (3), d]


class PluginOutputError(InputError):
    """A plugin returned something of the wrong shape or type (one line naming it)."""


def _shape(x) -> tuple | str:
    try:
        return tuple(np.shape(x))
    except Exception:  # e.g. a ragged list
        return type(x).__name__


def _fmt(s) -> str:
    return str(s) if isinstance(s, str) else "(" + ", ".join(map(str, s)) + ("," if len(s) == 1 else "") + ")"


def _refuse(entry, method: str, what: str, expected, received) -> PluginOutputError:
    return PluginOutputError(
        f"plugin {entry.origin}: {entry.kind} {entry.name!r}: {method} returned {what} of shape "
        f"{_fmt(received)}; expected {_fmt(expected)}"
    )


def _finite(entry, method: str, what: str, value) -> None:
    """Refuse NaN or inf of the right shape: it would be stored (and cached) as a finished result."""
    bad = int(np.size(value) - np.count_nonzero(np.isfinite(np.asarray(value, float))))
    if bad:
        raise PluginOutputError(
            f"plugin {entry.origin}: {entry.kind} {entry.name!r}: {method} returned {what} with "
            f"{bad} non-finite values (NaN or inf) of {np.size(value)}; expected finite numbers"
        )


def _timed(entry, obj, method: str) -> None:
    """``obj.method`` run under the per-call limit on plugin code (``lfd.plugin_deadline``)."""
    fn = getattr(obj, method, None)
    if fn is None:
        return

    @functools.wraps(fn)
    def timed(*args, **kwargs):
        with deadline(entry, method):
            return fn(*args, **kwargs)

    setattr(obj, method, timed)


def _check_regressor(entry, obj) -> None:
    _timed(entry, obj, "fit")
    _timed(entry, obj, "predict")
    predict = obj.predict

    @functools.wraps(predict)
    def checked_predict(t, *args, **kwargs):
        out = predict(t, *args, **kwargs)
        if not isinstance(out, tuple) or len(out) != 2:
            raise PluginOutputError(
                f"plugin {entry.origin}: regressor {entry.name!r}: predict returned "
                f"{type(out).__name__}; expected a tuple (mean (T, 7), cov (T, 7, 7))"
            )
        T = len(np.atleast_1d(t))
        for what, value, want in (("mean", out[0], (T, CHART_DIM)), ("cov", out[1], (T, CHART_DIM, CHART_DIM))):
            if _shape(value) != want:
                raise _refuse(entry, "predict", what, want, _shape(value))
            _finite(entry, "predict", what, value)
        return out

    obj.predict = checked_predict


def _check_filter(entry, obj) -> None:
    _timed(entry, obj, "process")
    process = obj.process

    @functools.wraps(process)
    def checked_process(rec, markers, *args, **kwargs):
        out = process(rec, markers, *args, **kwargs)
        if not isinstance(out, tuple) or len(out) != 2 or not isinstance(out[1], dict):
            raise PluginOutputError(
                f"plugin {entry.origin}: filter {entry.name!r}: process returned "
                f"{type(out).__name__}; expected a tuple (PoseTrajectory, report dict)"
            )
        traj = out[0]
        t = getattr(traj, "t", None)
        if t is None or np.ndim(t) != 1:
            raise _refuse(entry, "process", "trajectory.t", ("N",), _shape(t))
        N = len(t)
        for field, want in (("p_R_G", (N, 3)), ("R_R_G", (N, 3, 3)), ("d_G", (N,)), ("valid", (N,))):
            got = _shape(getattr(traj, field, None))
            if got != want:
                raise _refuse(entry, "process", f"trajectory.{field}", want, got)
        _finite(entry, "process", "trajectory.t", t)
        return out

    obj.process = checked_process


def probe_cost(entry, cost, robot) -> None:
    """Call a bound cost once on 2 home poses with J, H, K = (J J^T)^-1 J and log det(J J^T), in the
    first array family it declares (``cost.arrays``: torch unless it says numpy only)."""
    import torch

    n = len(robot.home)
    q = torch.as_tensor(np.stack([robot.home, robot.home]), dtype=torch.float64)
    kin = robot.kernel
    R_E, p_E, z, o = kin.fk(q)
    J = kin.jacobian(z, o, p_E)
    A = J @ J.transpose(1, 2)  # the solver's pieces, for their shapes: K = (J J^T)^-1 J, log det(J J^T)
    K, logdet = torch.linalg.solve(A, J), torch.logdet(A)
    H = kin.hessian(J) if getattr(cost, "needs_hessian", False) else None
    args = (q, J, H, K, logdet)
    if "torch" not in tuple(getattr(cost, "arrays", ("torch",))):
        args = tuple(None if x is None else x.numpy() for x in args)
    out = cost.value_grad(*args)
    if not isinstance(out, tuple) or len(out) != 2:
        raise PluginOutputError(
            f"plugin {entry.origin}: cost {entry.name!r}: value_grad returned "
            f"{type(out).__name__}; expected a tuple (h (B,), dh/dq (B, {n}))"
        )
    for what, value, want in (("h", out[0], (2,)), ("dh/dq", out[1], (2, n))):
        if _shape(value) != want:
            raise _refuse(entry, "value_grad (on a batch of B = 2)", what, want, _shape(value))


def _check_cost(entry, obj) -> None:
    _timed(entry, obj, "bind")
    bind = obj.bind

    @functools.wraps(bind)
    def checked_bind(robot, *args, **kwargs):
        bound = bind(robot, *args, **kwargs)
        probe_cost(entry, bound if bound is not None else obj, robot)
        return bound

    obj.bind = checked_bind


def _wrong(entry, method: str, out, expected: str) -> PluginOutputError:
    return PluginOutputError(
        f"plugin {entry.origin}: {entry.kind} {entry.name!r}: {method} returned "
        f"{type(out).__name__}; expected {expected}"
    )


def _on_call(obj, check, timed_as=None):
    """``obj`` whose ``__call__`` results go through ``check(out, args)``: a special method is looked up on
    the type, so the instance gets a subclass of its own class (same name, same behaviour). ``timed_as``:
    the registry entry whose per-call limit the call runs under (None: per-step methods, no limit)."""
    limit = (lambda: deadline(timed_as, "__call__")) if timed_as is not None else contextlib.nullcontext
    if inspect.isroutine(obj) or isinstance(obj, functools.partial):
        fn = obj

        @functools.wraps(fn)
        def checked_fn(*args, **kwargs):
            with limit():
                out = fn(*args, **kwargs)
            return check(out, args)

        return checked_fn
    cls = type(obj)

    def __call__(self, *args, **kwargs):
        with limit():
            out = cls.__call__(self, *args, **kwargs)
        return check(out, args)

    obj.__class__ = type(
        cls.__name__, (cls,), {"__call__": __call__, "__module__": cls.__module__, "__qualname__": cls.__qualname__}
    )
    return obj


def _check_adaptation(entry, obj):
    def check(out, args):
        if not (hasattr(out, "offset") and hasattr(out, "rate")):
            raise _wrong(entry, "__call__(obs)", out, "a lfd.control.adaptation.Command (offset (6,) in {R}, rate)")
        if _shape(out.offset) != (6,):
            raise _refuse(entry, "__call__(obs)", "Command.offset", (6,), _shape(out.offset))
        return out

    return _on_call(obj, check)


def _check_controller(entry, obj):
    def check(out, args):
        want = _shape(getattr(args[1], "q", ())) if len(args) > 1 else (7,)
        if _shape(out) != want:
            raise _refuse(entry, "__call__(k, state)", "torques", want, _shape(out))
        return out

    return _on_call(obj, check)


def _check_calibration(entry, obj):
    def check(out, args):
        if not (
            isinstance(out, tuple) and len(out) == 2 and isinstance(out[0], Calibration) and isinstance(out[1], dict)
        ):
            raise _wrong(entry, "__call__", out, "a tuple (lfd.types.Calibration, info dict)")
        return out

    return _on_call(obj, check, timed_as=entry)


def _check_base_optimiser(entry, obj):
    _timed(entry, obj, "optimise")
    optimise = obj.optimise

    @functools.wraps(optimise)
    def checked_optimise(*args, **kwargs):
        out = optimise(*args, **kwargs)
        if not all(hasattr(out, a) for a in ("best", "best_score", "grid")):
            raise _wrong(entry, "optimise", out, "a lfd.placement.optimisers.OptimiseResult (best, best_score, grid)")
        return out

    obj.optimise = checked_optimise
    return obj


_CHECKS = {
    "regressor": _check_regressor,
    "filter": _check_filter,
    "cost": _check_cost,
    "adaptation": _check_adaptation,
    "controller": _check_controller,
    "calibration": _check_calibration,
    "base_optimiser": _check_base_optimiser,
}


def checked(entry, obj: Any) -> Any:
    """``obj`` (built from a plugin's ``entry``) with its outputs checked where the kind has a check."""
    check = _CHECKS.get(entry.kind)
    if check is not None:
        try:
            return check(entry, obj) or obj
        except (AttributeError, TypeError):  # __slots__ or a read-only attribute: left unchecked
            pass
    return obj


# ------------------------------------------------------------------------------------------------
def _frames(tb: TracebackType | None):
    while tb is not None:
        yield tb.tb_frame.f_code, tb.tb_lineno
        tb = tb.tb_next


def plugin_frame(exc: BaseException, entries) -> tuple[Any, str, int, str] | None:
    """The innermost frame of ``exc``'s traceback in a plugin's file: (entry, file, line, function).

    ``entries`` are the registry entries that are not built-in."""
    by_file: dict[str, list] = {}
    for e in entries:
        if e.file:
            by_file.setdefault(str(Path(e.file).resolve()), []).append(e)
    found = None
    for code, line in _frames(exc.__traceback__):
        f = str(Path(code.co_filename).resolve())
        if f in by_file:
            qual = getattr(code, "co_qualname", code.co_name)
            owners = by_file[f]
            entry = next((e for e in owners if qual.split(".")[0] == getattr(e.impl, "__qualname__", "")), owners[0])
            found = (entry, code.co_filename, line, qual)
    return found


def debug() -> bool:
    return os.environ.get("LFD_DEBUG", "") not in ("", "0")


def attribute(exc: Exception, stage: str, entries) -> LfdError | None:
    """One line for an exception raised inside plugin code during ``stage`` (None: not a plugin's).

    With LFD_DEBUG=1 the full traceback is printed first."""
    hit = plugin_frame(exc, entries)
    if hit is None:
        return None
    entry, file, line, func = hit
    if debug():
        traceback.print_exception(exc)
    msg = str(exc).splitlines()[0] if str(exc) else ""
    hint = "" if debug() else "; LFD_DEBUG=1 prints the traceback"
    return LfdError(
        f"stage {stage}: plugin {entry.kind} {entry.name!r} raised {type(exc).__name__}"
        f"{': ' + msg if msg else ''} at {file}:{line} (in {func}){hint}"
    )
