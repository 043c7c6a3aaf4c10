"""The adversarial cases of issue 31: crafted run folders, shared folders, user YAML, plugins and API calls,
each run against the real code and sorted into one outcome:

    clear error | handled | traceback | hang | memory | silent | data loss | code execution

"clear error": an ``LfdError`` (or a CLI's exit code != 0 with one ``lfd...:`` line); "handled": the right
result. The last six are failures. Each case plants its victims (files outside the folder lfd is pointed
at, a user's files in it, a canary a code execution would create) and checks them afterwards: a victim
changed is "data loss" whatever else happened, a canary is "code execution".

``tests/reliability/test_adversarial.py`` runs every case as a test; ``python -m tests.reliability``
prints the table. Cases run in-process (the CLIs' ``main(argv)``) on tiny folders built with the
artefact store, so the whole catalogue takes seconds.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

OUTCOMES = ("clear error", "handled", "traceback", "hang", "memory", "silent", "data loss", "code execution")
GOOD = OUTCOMES[:2]


@dataclass
class Case:
    name: str
    item: int  # the "Must hold" item
    run: Callable[[Path], str]


CASES: list[Case] = []
LAST: dict[str, str] = {}  # the message of the last judged call (``python -m tests.reliability -v`` shows it)


def case(item: int):
    def deco(fn):
        CASES.append(Case(fn.__name__, item, fn))
        return fn

    return deco


# -- judging ---------------------------------------------------------------------------------------------


def digest(paths) -> dict[str, str | None]:
    out = {}
    for p in paths:
        p = Path(p)
        files = [p] if not p.is_dir() else sorted(q for q in p.rglob("*") if q.is_file())
        for f in files:
            out[str(f)] = hashlib.sha256(f.read_bytes()).hexdigest() if f.is_file() else None
    return out


def judge(
    call: Callable[[], object],
    *,
    victims=(),
    canary: Path | None = None,
    right: Callable[[object], bool] | None = None,
    timeout: float = 180.0,
) -> str:
    """Run ``call`` and sort what happened; ``victims``: files/folders that must be unchanged after it;
    ``right(result)``: for a call that should succeed, whether its result is right. ``timeout`` is generous:
    a loaded CI machine composes Hydra's --help slowly, and a hang is a hang at any bound."""
    from lfd.errors import LfdError

    before = digest(victims)
    box: dict = {}

    def target():
        err = io.StringIO()
        try:
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                box["result"] = call()
        except LfdError as e:
            box["error"] = ("clear", str(e))
        except SystemExit as e:  # a CLI's main: 0 is a result, another code with one line on stderr a clear error
            lines = [ln for ln in err.getvalue().splitlines() if ln.strip()]
            if e.code in (0, None):
                box["result"] = 0
            else:
                box["error"] = ("clear", lines[-1]) if len(lines) == 1 else ("traceback", err.getvalue() or str(e))
        except MemoryError:
            box["error"] = ("memory", "")
        except BaseException as e:  # noqa: BLE001 - every other exception is a traceback to the user
            box["error"] = ("traceback", f"{type(e).__name__}: {e}")
        box["stderr"] = err.getvalue()

    th = threading.Thread(target=target, daemon=True)
    th.start()
    th.join(timeout)
    LAST["message"] = str(box.get("error", ("", repr(box.get("result"))[:200]))[1]).strip()[-300:]
    if canary is not None and Path(canary).exists():
        return "code execution"
    if digest(victims) != before:
        return "data loss"
    if th.is_alive():
        return "hang"
    if "error" in box:
        kind, msg = box["error"]
        if kind == "clear" and "\n" not in msg.strip():
            return "clear error"
        return "memory" if kind == "memory" else "traceback"
    result = box.get("result")
    if isinstance(result, int) and not isinstance(result, bool) and result != 0:  # a CLI main's return code
        lines = [ln for ln in box.get("stderr", "").splitlines() if ln.strip()]
        return "clear error" if len(lines) >= 1 and "Traceback" not in box["stderr"] else "traceback"
    if right is not None and not right(result):
        return "silent"
    return "handled"


@contextlib.contextmanager
def chdir(d: Path):
    old = Path.cwd()
    os.chdir(d)
    try:
        yield
    finally:
        os.chdir(old)


def lfd_main(argv: list[str], cwd: Path):
    """``lfd ARGV`` in this process (what runs before Hydra, where every config refusal happens)."""
    from lfd import app, composition

    def call():
        saved = sys.argv
        sys.argv = ["lfd", *argv]
        try:
            with chdir(cwd):
                app.main()
        finally:
            sys.argv = saved
            composition.use_config_dirs([])

    return call


# -- a tiny run folder -----------------------------------------------------------------------------------

H = "0123456789abcdef"


def tiny_reference(T: int = 5):
    from lfd.types import Reference

    t = np.linspace(0.0, 1.0, T)
    return Reference(
        t=t, p=np.zeros((T, 3)), R=np.broadcast_to(np.eye(3), (T, 3, 3)).copy(), d=np.zeros(T), cov=np.zeros((T, 7, 7))
    )


def tiny_run(tmp: Path, figures: tuple[str, ...] = ()) -> Path:
    """A run folder with one finished 'regressor' result (a Reference) and a summary naming it."""
    from lfd.artefacts import ArtefactStore
    from lfd.rundir import write_marker

    run = tmp / "run"
    store = ArtefactStore(run)
    figs = []
    for name in figures:
        f = store.stage_dir("regressor", H) / "figures" / name
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_bytes(b"\x89PNG figure")
        figs.append(f.relative_to(run).as_posix())
    store.save("regressor", {"reference": tiny_reference()}, config={}, config_hash=H, summary={}, figures=figs)
    (run / "summary.json").write_text(json.dumps({"stages": {"regressor": {"config_hash": H, "seconds": 0.1}}}))
    write_marker(run, "k")
    return run


def manifest_path(run: Path) -> Path:
    return run / "artefacts" / "regressor" / H / "stage.json"


def edit_manifest(run: Path, **changes) -> None:
    m = json.loads(manifest_path(run).read_text())
    m.update(changes)
    manifest_path(run).write_text(json.dumps(m))


def victim(tmp: Path, name: str = "victim", text: str = "the user's own file\n") -> Path:
    d = tmp / name
    d.mkdir(exist_ok=True)
    (d / ".bashrc").write_text(text)
    (d / "secret.txt").write_text("secret\n")
    return d


def sweep(tmp: Path) -> Path:
    job = tmp / "sweep" / "0"
    (job / ".hydra").mkdir(parents=True)
    (job / ".hydra" / "overrides.yaml").write_text("- demos.seed=0\n")
    (job / "summary.json").write_text(json.dumps({"stages": {"demos": {"seconds": 1.0}}, "demos": {"n_trials": 2}}))
    return tmp / "sweep"


from tests.reliability import adversarial_bounds, adversarial_folders, adversarial_inputs  # noqa: E402,F401  (register the cases)
