"""Child process of the C3D fuzz tests: corrupt a small C3D many ways, read each with lfd's reader.

    python -m tests.reliability.c3d_fuzz_child MODE N FOLDER [SEED]

MODE: ``data`` (byte flips in the data section), ``truncate`` (cut anywhere) or ``params`` (a run
of random bytes in the parameter section). Prints one JSON line per file *before* reading it
({"k": .., "try": true}) and one after ({"k": .., "result": "ok" | "input_error" | "other", ...}),
so that the parent can tell which file crashed or hung the process. Each read is bounded: SIGALRM
(default action: terminate) after 10 s, and the address space is limited to 3 GiB.
"""

from __future__ import annotations

import json
import resource
import signal
import sys
from pathlib import Path

import numpy as np


def corrupt(raw: bytes, mode: str, rng: np.random.Generator) -> bytes:
    data_start = 512 * (int.from_bytes(raw[16:18], "little") - 1)  # header word 9: first data block
    b = bytearray(raw)
    if mode == "data":
        for _ in range(int(rng.integers(1, 50))):
            b[int(rng.integers(data_start, len(b)))] = int(rng.integers(256))
    elif mode == "truncate":
        b = b[: int(rng.integers(0, len(b)))]
    elif mode == "params":
        i = int(rng.integers(512, data_start))
        n = int(rng.integers(1, 64))
        b[i : i + n] = rng.integers(0, 256, len(b[i : i + n]), dtype=np.uint8).tobytes()
    else:
        raise SystemExit(f"unknown mode {mode}")
    return bytes(b)


def main(mode: str, n: int, folder: Path, seed: int = 2024) -> None:
    resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))
    from lfd.errors import InputError
    from lfd.mocap.readers.c3d import read_c3d
    from lfd.mocap.writers import write_c3d
    from lfd.testing.mocap import make_recording
    from lfd.world.markers import MarkersConfig

    rec = make_recording(MarkersConfig(), np.random.default_rng(0), duration=1.0, trial="x")
    rec.wrench_t = np.arange(0, 1.0, 1 / 960)
    rec.wrench = np.zeros((len(rec.wrench_t), 6))
    raw = write_c3d(rec, folder / "clean.c3d", truth=False).read_bytes()
    rng = np.random.default_rng(seed)
    for k in range(n):
        q = folder / f"fuzz_{mode}_{k:03d}.c3d"
        q.write_bytes(corrupt(raw, mode, rng))
        print(json.dumps({"k": k, "try": True, "file": str(q)}), flush=True)
        signal.alarm(4)
        try:
            r = read_c3d(q)
            assert r.markers.shape == (r.t.size, len(r.labels), 3)
            out = {"result": "ok"}
        except InputError as e:
            one = "\n" not in str(e) and str(q) in str(e)
            out = {"result": "input_error" if one else "other", "msg": str(e)[:300]}
        except Exception as e:  # noqa: BLE001 - anything else is what the test looks for
            out = {"result": "other", "msg": f"{type(e).__name__}: {str(e)[:300]}"}
        signal.alarm(0)
        print(json.dumps({"k": k, **out}), flush=True)
        if out["result"] == "ok":
            q.unlink()
        elif out["result"] == "input_error":
            q.unlink()


if __name__ == "__main__":
    a = sys.argv[1:]
    main(a[0], int(a[1]), Path(a[2]), int(a[3]) if len(a) > 3 else 2024)
