"""Without a C++ compiler, or when inductor fails, the solver runs its eager step: one line on
stderr, the same placement result."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np

from lfd.kinematics import compile_support, pmp
from lfd.kinematics.costs import make_cost
from lfd.kinematics.pmp import PMPParams, PMPSolver
from lfd.placement.problem import base_matrix
from lfd.testing.placement import synthetic_reference
from lfd.types import Reference

ROOT = Path(__file__).resolve().parents[2]
BASES = np.array([[-0.5, 0.0, 0.0], [-0.4, 0.3, -0.6], [0.5, 0.2, 3.0]])

# the same small solve, in a child process whose PATH holds no compiler
CHILD = textwrap.dedent("""
    import sys
    import numpy as np
    import lfd.kinematics.costs, lfd.kinematics.pmp
    from lfd.kinematics.costs import make_cost
    from lfd.kinematics.pmp import PMPParams, PMPSolver
    from lfd.kinematics.robot import load_robot
    from lfd.placement.problem import base_matrix
    from lfd.testing.placement import synthetic_reference
    from lfd.types import Reference
    r = synthetic_reference(duration=25.0)
    ref = Reference(t=r.t[:31], p=r.p[:31], R=r.R[:31], d=r.d[:31], cov=r.cov[:31])
    robot = load_robot()
    s = PMPSolver(PMPParams(compile=True, converge_s=0.2))
    bases = np.array({bases})
    out = s.solve(robot, make_cost({{"name": "manipulability"}}, robot), base_matrix(bases, -0.05), ref)
    np.savez(sys.argv[1], q=out.q, m=out.manipulability, e=out.err_pos)
""").format(bases=BASES.tolist())


def _ref():
    r = synthetic_reference(duration=25.0)
    return Reference(t=r.t[:31], p=r.p[:31], R=r.R[:31], d=r.d[:31], cov=r.cov[:31])


def _solve(robot, compile_):
    s = PMPSolver(PMPParams(compile=compile_, converge_s=0.2))
    return s.solve(robot, make_cost({"name": "manipulability"}, robot), base_matrix(BASES, -0.05), _ref())


def _no_compiler_child(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("CXX", "CC")}
    env["PATH"] = str(Path(sys.executable).parent)  # python, but no gcc / g++ / cc / clang
    env["PYTHONPATH"] = os.pathsep.join(
        [str(ROOT)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    )
    env["TORCHINDUCTOR_CACHE_DIR"] = str(tmp_path / "inductor")  # a new machine: nothing cached
    out = tmp_path / "child.npz"
    p = subprocess.run([sys.executable, "-c", CHILD, str(out)], env=env, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    return p, np.load(out)


def test_no_cxx_compiler_falls_back_with_one_line(tmp_path, robot):
    """The fallback is the eager step to the bit; the compiled one equals the eager one to 1e-9
    (tests/kinematics/test_pmp.py::test_compiled_step_matches_eager), so the fallback's placement is the
    compiled one's too."""
    p, child = _no_compiler_child(tmp_path)
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, p.stderr
    assert lines[0].startswith("lfd: solver.compile: no C++ compiler") and "eagerly" in lines[0]
    assert "same results" in lines[0] and "slower" in lines[0]
    eager = _solve(robot, False)
    np.testing.assert_array_equal(child["q"], eager.q)  # exactly the eager path
    np.testing.assert_array_equal(child["m"], eager.manipulability)


def test_inductor_failure_falls_back_once(robot, monkeypatch, capsys):
    import torch

    def broken_compile(fn, **kw):
        def run(*a):
            raise RuntimeError("C++ compile error: cc1plus: fatal error\nmore detail")

        return run

    monkeypatch.setattr(torch, "compile", broken_compile)
    monkeypatch.setattr(pmp, "compile_unavailable", lambda: None)
    monkeypatch.setattr(compile_support, "_SAID", set())
    a = _solve(robot, True)
    b = _solve(robot, True)  # a second solver in the same process says nothing more
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert err == [
        "lfd: solver.compile: torch.compile failed (RuntimeError: C++ compile error: cc1plus: fatal error); "
        "running the solver step eagerly instead (same results to float rounding, only slower)"
    ]
    eager = _solve(robot, False)
    np.testing.assert_array_equal(a.q, eager.q)
    np.testing.assert_array_equal(b.q, eager.q)


def test_env_var_disables_compile(robot, monkeypatch, capsys):
    monkeypatch.setenv("LFD_NO_COMPILE", "1")
    monkeypatch.setattr(compile_support, "_SAID", set())
    a = _solve(robot, True)
    assert "LFD_NO_COMPILE is set" in capsys.readouterr().err
    np.testing.assert_array_equal(a.q, _solve(robot, False).q)
