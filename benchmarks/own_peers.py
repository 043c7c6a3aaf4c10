"""The project's former hand-written CMA-ES and DTW, kept only as the peers of benchmarks.bench_libraries
(issue 26, move 6: a library replaces own code unless a benchmark row beside it shows the own code better).
"""

from __future__ import annotations

import math

import numpy as np


def own_dtw_path(a: np.ndarray, b: np.ndarray, band: float | None = None) -> np.ndarray:
    """Optimal DTW path between sequences a (n, F) and b (m, F) (Euclidean cost).

    Dynamic programming over anti-diagonals (vectorised along each diagonal); ``band`` limits
    |i/n - j/m| <= band (Sakoe-Chiba, as a fraction). Returns the path as (L, 2) index pairs from
    (0, 0) to (n-1, m-1).
    """
    a = np.asarray(a, dtype=np.float64).reshape(len(a), -1)
    b = np.asarray(b, dtype=np.float64).reshape(len(b), -1)
    n, m = len(a), len(b)
    cost = np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(-1))
    if band is not None:
        ii, jj = np.meshgrid(np.arange(n) / max(n - 1, 1), np.arange(m) / max(m - 1, 1), indexing="ij")
        cost = np.where(np.abs(ii - jj) <= band, cost, np.inf)
    D = np.full((n + 1, m + 1), np.inf)
    D[0, 0] = 0.0
    for s in range(2, n + m + 1):  # cells (i, j) with i + j = s, 1-based, on one anti-diagonal
        i = np.arange(max(1, s - m), min(n, s - 1) + 1)
        j = s - i
        D[i, j] = cost[i - 1, j - 1] + np.minimum(np.minimum(D[i - 1, j - 1], D[i - 1, j]), D[i, j - 1])
    if not np.isfinite(D[n, m]):
        raise ValueError(f"dtw: no path within band={band}")
    # backtrack (length <= n + m)
    path = [(n - 1, m - 1)]
    i, j = n, m
    while (i, j) != (1, 1):
        steps = ((i - 1, j - 1), (i - 1, j), (i, j - 1))
        i, j = min(steps, key=lambda ij: D[ij])
        path.append((i - 1, j - 1))
    return np.array(path[::-1])


class OwnCMAES:
    """Minimal (mu/mu_w, lambda)-CMA-ES (Hansen's tutorial defaults) in coordinates scaled by ``scale``."""

    def __init__(self, x0, scale, popsize, rng):
        self.n = n = len(x0)
        self.m = np.asarray(x0, float) / scale
        self.scale = np.asarray(scale, float)
        self.lam = popsize
        self.mu = popsize // 2
        w = math.log(self.mu + 0.5) - np.log(np.arange(1, self.mu + 1))
        self.w = w / w.sum()
        self.mueff = 1.0 / (self.w**2).sum()
        self.cc = (4 + self.mueff / n) / (n + 4 + 2 * self.mueff / n)
        self.cs = (self.mueff + 2) / (n + self.mueff + 5)
        self.c1 = 2 / ((n + 1.3) ** 2 + self.mueff)
        self.cmu = min(1 - self.c1, 2 * (self.mueff - 2 + 1 / self.mueff) / ((n + 2) ** 2 + self.mueff))
        self.damps = 1 + 2 * max(0.0, math.sqrt((self.mueff - 1) / (n + 1)) - 1) + self.cs
        self.chin = math.sqrt(n) * (1 - 1 / (4 * n) + 1 / (21 * n * n))
        self.sigma = 1.0
        self.C = np.eye(n)
        self.pc = np.zeros(n)
        self.ps = np.zeros(n)
        self.rng = rng
        self.gen = 0

    def ask(self) -> np.ndarray:
        vals, vecs = np.linalg.eigh(self.C)
        self._B, self._D = vecs, np.sqrt(np.maximum(vals, 1e-20))
        self._z = self.rng.standard_normal((self.lam, self.n))
        y = self._z * self._D @ self._B.T
        return (self.m + self.sigma * y) * self.scale

    def tell(self, X: np.ndarray, f: np.ndarray) -> None:
        x = np.asarray(X) / self.scale
        idx = np.argsort(f, kind="stable")[: self.mu]
        y = (x[idx] - self.m) / self.sigma
        yw = self.w @ y
        self.m = self.m + self.sigma * yw
        self.gen += 1
        Cinv_sqrt = self._B @ np.diag(1 / self._D) @ self._B.T
        self.ps = (1 - self.cs) * self.ps + math.sqrt(self.cs * (2 - self.cs) * self.mueff) * (Cinv_sqrt @ yw)
        hsig = np.linalg.norm(self.ps) / math.sqrt(1 - (1 - self.cs) ** (2 * self.gen)) / self.chin < 1.4 + 2 / (
            self.n + 1
        )
        self.pc = (1 - self.cc) * self.pc + hsig * math.sqrt(self.cc * (2 - self.cc) * self.mueff) * yw
        self.C = (
            (1 - self.c1 - self.cmu) * self.C
            + self.c1 * (np.outer(self.pc, self.pc) + (1 - hsig) * self.cc * (2 - self.cc) * self.C)
            + self.cmu * (y.T * self.w) @ y
        )
        self.sigma *= math.exp((self.cs / self.damps) * (np.linalg.norm(self.ps) / self.chin - 1))
