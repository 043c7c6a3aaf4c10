"""Probabilistic movement primitives (Paraschos et al. 2013) on plain arrays.

Each trial i is y_i(t) = Psi(t) w_i + eps, with normalised Gaussian basis functions of the phase
s = t / t_end (the same basis for every output dimension) and eps ~ N(0, Sigma_y). The weights of
each trial come from ridge regression; w ~ N(mu_w, Sigma_w) across trials, with Sigma_w the sample
covariance plus ``prior * I`` (few trials: the sample covariance alone is rank deficient).
Prediction: mean(t) = Psi(t) mu_w, cov(t) = Psi(t) Sigma_w Psi(t)^T + Sigma_y (optional).
"""

from __future__ import annotations

import numpy as np


def rbf_basis(s: np.ndarray, n_basis: int, width: float | None = None) -> np.ndarray:
    """(T, n_basis) normalised Gaussian RBFs on [0, 1] (centres evenly spaced, sigma = spacing)."""
    c = np.linspace(0.0, 1.0, n_basis)
    h = width if width is not None else 1.0 / max(n_basis - 1, 1)
    e = np.exp(-0.5 * ((np.asarray(s, np.float64)[:, None] - c[None]) / h) ** 2)
    return e / e.sum(axis=1, keepdims=True)


class ProMP:
    def __init__(
        self,
        n_basis: int = 25,
        width: float | None = None,
        ridge: float = 1e-8,
        prior: float = 1e-10,
        observation_noise: bool = True,
    ):
        self.n_basis, self.width, self.ridge, self.prior = n_basis, width, ridge, prior
        self.observation_noise = observation_noise

    def fit(self, ts: list[np.ndarray], ys: list[np.ndarray], t_end: float | None = None) -> ProMP:
        """ts: per-trial times (N_i,); ys: per-trial outputs (N_i, D). Phase s = t / t_end."""
        self.t_end_ = float(t_end if t_end is not None else max(t[-1] for t in ts))
        D = ys[0].shape[1]
        W, res = [], []
        for t, y in zip(ts, ys):
            P = rbf_basis(t / self.t_end_, self.n_basis, self.width)
            A = P.T @ P + self.ridge * len(t) * np.eye(self.n_basis)
            w = np.linalg.solve(A, P.T @ y)  # (nb, D)
            W.append(w)
            res.append(y - P @ w)
        W = np.stack(W)  # (n, nb, D)
        self.mu_w_ = W.mean(axis=0)  # (nb, D)
        Wf = np.swapaxes(W, 1, 2).reshape(len(W), -1)  # (n, D*nb), dimension-major
        Wc = Wf - Wf.mean(axis=0)
        S = Wc.T @ Wc / max(len(W) - 1, 1)
        self.Sigma_w_ = S + self.prior * np.eye(len(S))  # (D*nb, D*nb)
        self._Wc = np.swapaxes(W - self.mu_w_, 1, 2) / np.sqrt(max(len(W) - 1, 1))  # (n, D, nb): Sigma_w's factor
        R = np.concatenate(res)
        self.Sigma_y_ = R.T @ R / len(R) if self.observation_noise else np.zeros((D, D))
        self.D_ = D
        return self

    def predict(self, t: np.ndarray, return_cov: bool = True):
        P = rbf_basis(np.asarray(t, np.float64) / self.t_end_, self.n_basis, self.width)  # (T, nb)
        mean = P @ self.mu_w_
        if not return_cov:
            return mean
        # Psi Sigma_w Psi^T through the low-rank factor of Sigma_w (n trials) plus prior * |phi|^2 I
        dev = np.einsum("ta,nda->tnd", P, self._Wc)  # (T, n, D)
        cov = np.swapaxes(dev, 1, 2) @ dev
        cov += (self.prior * np.sum(P * P, axis=1))[:, None, None] * np.eye(self.D_) + self.Sigma_y_
        return mean, cov
