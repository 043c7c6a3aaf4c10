"""Libraries beside the project's former own code (issue 26, move 6): DTW (dtaidistance) and CMA-ES (cmaes).

    .venv/bin/python -m benchmarks.run -k libraries

The former implementations are kept in benchmarks/own_peers.py as the peers. DTW: the wrench comparison's
size (two standardised 6-axis signals of 300 points, band 0.1), the same paths and their time. CMA-ES: the
generations each needs to bring a 3-D function below 1e-8 from the same start and step (the placement
refinement's dimension), over 20 seeds each, medians.
"""

from __future__ import annotations

import time

import numpy as np


def _signals(rng, n=300):
    t = np.linspace(0, 1, n)
    base = np.stack([np.sin((3 + k) * t + 0.3 * np.sin((2 + k) * t)) for k in range(6)], 1)
    other = np.stack([np.sin((3 + k) * (t + 0.05 * np.sin(np.pi * t))) for k in range(6)], 1)
    return base + 0.05 * rng.standard_normal(base.shape), other + 0.05 * rng.standard_normal(base.shape)


def bench_dtw(pairs: int = 20) -> list[dict]:
    from benchmarks.own_peers import own_dtw_path
    from lfd.stats.align import dtw_path

    rng = np.random.default_rng(0)
    ours, peer, same = [], [], 0
    for _ in range(pairs):
        a, b = _signals(rng)
        t0 = time.perf_counter()
        p_lib = dtw_path(a, b, 0.1)
        t1 = time.perf_counter()
        p_own = own_dtw_path(a, b, 0.1)
        t2 = time.perf_counter()
        ours.append(1e3 * (t1 - t0))
        peer.append(1e3 * (t2 - t1))
        same += p_lib.shape == p_own.shape and bool((p_lib == p_own).all())
    return [
        {
            "name": "DTW path, 2 x 300 points x 6 axes, band 0.1 (dtaidistance vs the former own NumPy DP)",
            "ours": float(np.median(ours)),
            "peer": float(np.median(peer)),
            "peer_name": "own anti-diagonal NumPy DP",
            "unit": "ms",
            "higher_is_better": False,
            "notes": f"the same path in {same} of {pairs} pairs; medians over the pairs, interleaved",
        }
    ]


def _generations_lib(f, x0, sigma, popsize, seed, tol=1e-8, cap=400) -> int:
    from cmaes import CMA

    es = CMA(mean=x0.copy(), sigma=sigma, population_size=popsize, seed=seed)
    for g in range(1, cap + 1):
        X = np.stack([es.ask() for _ in range(popsize)])
        fx = f(X)
        if fx.min() < tol:
            return g
        es.tell(list(zip(X, fx)))
    return cap


def _generations_own(f, x0, sigma, popsize, seed, tol=1e-8, cap=400) -> int:
    from benchmarks.own_peers import OwnCMAES

    es = OwnCMAES(x0, np.full(len(x0), sigma), popsize, np.random.default_rng(seed))
    for g in range(1, cap + 1):
        X = es.ask()
        fx = f(X)
        if fx.min() < tol:
            return g
        es.tell(X, fx)
    return cap


def bench_cmaes(seeds: int = 20, popsize: int = 12) -> list[dict]:
    R = np.linalg.qr(np.random.default_rng(7).standard_normal((3, 3)))[0]
    funcs = {
        "rotated ellipsoid (cond 1e4)": lambda X: ((X @ R.T) ** 2 * np.array([1, 1e2, 1e4])).sum(1),
        "Rosenbrock": lambda X: (100 * (X[:, 1:] - X[:, :-1] ** 2) ** 2 + (1 - X[:, :-1]) ** 2).sum(1),
    }
    x0, sigma = np.array([-1.0, 1.5, 0.5]), 0.5
    out = []
    for name, f in funcs.items():
        gl = [_generations_lib(f, x0, sigma, popsize, s) for s in range(seeds)]
        go = [_generations_own(f, x0, sigma, popsize, s) for s in range(seeds)]
        out.append(
            {
                "name": f"CMA-ES generations to f < 1e-8, 3-D {name}, lambda={popsize} (cmaes vs former own)",
                "ours": float(np.median(gl)),
                "peer": float(np.median(go)),
                "peer_name": "own (mu/mu_w, lambda)-CMA-ES",
                "unit": "generations",
                "higher_is_better": False,
                "notes": f"{seeds} seeds, start {x0.tolist()}, sigma {sigma}; ranges ours [{min(gl)}, {max(gl)}], "
                f"own [{min(go)}, {max(go)}]",
            }
        )
    return out


if __name__ == "__main__":
    for e in bench_dtw() + bench_cmaes():
        print(e)
