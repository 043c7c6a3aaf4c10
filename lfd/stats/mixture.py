"""A Gaussian mixture (weights, means, covariances) and vectorised Gaussian mixture regression on it:
the conditional mean and total covariance of some features given the others, with the per-component
factorisations computed once per (mixture, input/output split) by ``Conditioner``.

GMR (Ghahramani & Jordan 1994; Calinon 2007). For component k with blocks I (input), O (output)::

    A_k      = S_k[O,I] S_k[I,I]^-1                          regression matrix   (K, Do, Di)
    m_k(x)   = mu_k[O] + A_k (x - mu_k[I])                   component mean      (T, K, Do)
    C_k      = S_k[O,O] - A_k S_k[I,O]                       component cov       (K, Do, Do)
    h_k(x)   = w_k N(x | mu_k[I], S_k[I,I]) / sum_j ...      responsibility, in log space
    mean(x)  = sum_k h_k m_k
    cov(x)   = sum_k h_k C_k  +  sum_k h_k (m_k - mean)(m_k - mean)^T    (within + between)

Everything is batched over the T query points and the K components (no Python loop over either);
the per-component factorisations are computed once and cached (:class:`Conditioner`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

LOG_2PI = float(np.log(2.0 * np.pi))


@dataclass
class Mixture:
    """K Gaussians over D features: weights (K,), means (K, D), covariances (K, D, D)."""

    weights: np.ndarray
    means: np.ndarray
    covariances: np.ndarray

    def __post_init__(self):
        self.weights = np.asarray(self.weights, dtype=np.float64)
        self.means = np.asarray(self.means, dtype=np.float64)
        self.covariances = np.asarray(self.covariances, dtype=np.float64)
        K, D = self.means.shape
        if self.weights.shape != (K,) or self.covariances.shape != (K, D, D):
            raise ValueError(
                f"Mixture: weights {self.weights.shape}, means {self.means.shape}, covariances "
                f"{self.covariances.shape}; expected (K,), (K, D), (K, D, D)"
            )

    @property
    def n_components(self) -> int:
        return self.means.shape[0]

    @property
    def n_features(self) -> int:
        return self.means.shape[1]

    def affine(self, shift: np.ndarray, scale: np.ndarray) -> Mixture:
        """The mixture of ``x * scale + shift`` (per-feature scaling, e.g. un-standardising)."""
        scale = np.asarray(scale, dtype=np.float64)
        return Mixture(
            self.weights.copy(),
            self.means * scale + shift,
            self.covariances * scale[:, None] * scale[None, :],
        )

    def log_pdf(self, X: np.ndarray) -> np.ndarray:
        """log p(x) of (N, D) points."""
        from scipy.special import logsumexp

        X = np.atleast_2d(np.asarray(X, dtype=np.float64))
        idx = np.arange(self.n_features)
        return logsumexp(
            np.log(self.weights) + _log_gauss(X, self.means, np.linalg.cholesky(self.covariances), idx), axis=1
        )


def _log_gauss(X: np.ndarray, means: np.ndarray, chol: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """log N(X | means[:, idx], L L^T) for all points and components: (N, K)."""
    diff = X[:, None, :] - means[None, :, idx]  # (N, K, Di)
    # solve L z = diff for every component (batched triangular solve through the inverse factor)
    Linv = np.linalg.inv(chol)  # (K, Di, Di), small
    z = np.einsum("kij,nkj->nki", Linv, diff)
    logdet = 2.0 * np.sum(np.log(np.diagonal(chol, axis1=-2, axis2=-1)), axis=-1)  # (K,)
    return -0.5 * (len(idx) * LOG_2PI + logdet[None, :] + np.sum(z * z, axis=-1))


class Conditioner:
    """GMR of ``mixture`` for fixed input/output feature indices, factorisations precomputed.

    ``__call__(x)`` with x (T, Di) (or (T,) for one input feature) returns mean (T, Do), cov
    (T, Do, Do) and optionally the responsibilities h (T, K).
    """

    def __init__(self, mixture: Mixture, in_idx: Sequence[int], out_idx: Sequence[int] | None = None):
        D = mixture.n_features
        self.in_idx = np.asarray(in_idx, dtype=int).reshape(-1)
        if out_idx is None:
            out_idx = [i for i in range(D) if i not in set(self.in_idx.tolist())]
        self.out_idx = np.asarray(out_idx, dtype=int).reshape(-1)
        if len(set(self.in_idx) & set(self.out_idx)) or not len(self.in_idx) or not len(self.out_idx):
            raise ValueError(f"condition: input {self.in_idx} and output {self.out_idx} must be disjoint, non-empty")
        S = mixture.covariances
        I, O = self.in_idx, self.out_idx
        S_II = S[:, I][:, :, I]
        S_OI = S[:, O][:, :, I]
        S_OO = S[:, O][:, :, O]
        chol = np.linalg.cholesky(S_II)  # (K, Di, Di)
        self._Linv = np.linalg.inv(chol)
        S_II_inv = np.swapaxes(self._Linv, -1, -2) @ self._Linv
        self.A = S_OI @ S_II_inv  # (K, Do, Di)
        C = S_OO - self.A @ np.swapaxes(S_OI, -1, -2)
        self.C = 0.5 * (C + np.swapaxes(C, -1, -2))  # (K, Do, Do)
        self._logw = np.log(mixture.weights) - 0.5 * (
            len(I) * LOG_2PI + 2.0 * np.sum(np.log(np.diagonal(chol, axis1=-2, axis2=-1)), axis=-1)
        )  # log w_k - log normaliser of the input marginal, (K,)
        self.mu_I = mixture.means[:, I]
        self.mu_O = mixture.means[:, O]
        self._C_flat = self.C.reshape(len(self.C), -1)
        if len(I) == 1:  # one input (time): m_k(t) = b_k + a_k t, so every sum over k is a GEMM
            K, Do = self.mu_O.shape
            # centred coordinates (t - t_c, y - c_O) keep E[m m^T] - mean mean^T free of cancellation
            # from large offsets: its rounding error is ~eps * (data spread)^2, not eps * |y|^2
            self._t_c = float(mixture.weights @ self.mu_I[:, 0])
            self._c_O = mixture.weights @ self.mu_O
            a = self.A[:, :, 0]
            b = self.mu_O - self._c_O - a * (self.mu_I - self._t_c)
            self._ab = np.concatenate([b, a], axis=1)  # (K, 2 Do)
            outer = lambda u, v: (u[:, :, None] * v[:, None, :]).reshape(K, -1)  # noqa: E731
            # sum_k h_k (C_k + m_k m_k^T) = H (C + b b^T) + t H (a b^T + b a^T) + t^2 H a a^T: one
            # (T, K) @ (K, 2 Do + 3 Do^2) product gives the mean and these (small GEMMs are overhead-bound)
            self._W1 = np.concatenate(
                [b, a, self._C_flat + outer(b, b), outer(a, b) + outer(b, a), outer(a, a)], axis=1
            )

    def __call__(self, x: np.ndarray, return_cov: bool = True, return_h: bool = False):
        x = np.asarray(x, dtype=np.float64)
        if x.ndim == 1:
            x = x[:, None]
        if x.shape[1] != len(self.in_idx):
            raise ValueError(f"condition: query has {x.shape[1]} input features; expected {len(self.in_idx)}")
        diff = x[:, None, :] - self.mu_I[None]  # (T, K, Di)
        if diff.shape[2] == 1:
            return self._call_1d(x[:, 0], diff[:, :, 0], return_cov, return_h)
        else:
            z = np.einsum("kij,tkj->tki", self._Linv, diff)
            m = self.mu_O[None] + np.einsum("kij,tkj->tki", self.A, diff)
        logp = self._logw[None] - 0.5 * np.sum(z * z, axis=-1)  # (T, K) log w_k N(x | ...)
        logp -= logp.max(axis=1, keepdims=True)  # log-sum-exp normalisation of the weights
        h = np.exp(logp)
        h /= h.sum(axis=1, keepdims=True)
        mean = (h[:, None, :] @ m)[:, 0]
        out = [mean]
        if return_cov:
            T, Do = mean.shape
            within = (h @ self._C_flat).reshape(T, Do, Do)
            dm = (m - mean[:, None, :]) * np.sqrt(h)[:, :, None]  # (T, K, Do)
            cov = within + np.ascontiguousarray(np.swapaxes(dm, 1, 2)) @ dm  # between components
            out.append(cov)
        if return_h:
            out.append(h)
        return tuple(out) if len(out) > 1 else out[0]

    def _responsibilities(self, z2: np.ndarray) -> np.ndarray:
        logp = self._logw[None] - 0.5 * z2  # (T, K) log w_k N(x | ...)
        logp -= logp.max(axis=1, keepdims=True)  # log-sum-exp normalisation of the weights
        h = np.exp(logp)
        h /= h.sum(axis=1, keepdims=True)
        return h

    def _call_1d(self, t, diff, return_cov, return_h):
        """One input: moments as GEMMs over the components (cov = E[m m^T] + within - mean mean^T)."""
        z = diff * self._Linv[None, :, 0, 0]
        h = self._responsibilities(z * z)
        Do = self.mu_O.shape[1]
        tc = (t - self._t_c)[:, None]
        if not return_cov:
            hab = h @ self._ab  # (T, 2 Do)
            mean = hab[:, :Do] + tc * hab[:, Do:] + self._c_O
            return (mean, h) if return_h else mean
        G = h @ self._W1
        mean = G[:, :Do] + tc * G[:, Do : 2 * Do]  # centred
        out = [mean + self._c_O]
        if return_cov:
            T, q = len(t), Do * Do
            o = 2 * Do
            second = G[:, o : o + q] + tc * G[:, o + q : o + 2 * q] + (tc * tc) * G[:, o + 2 * q :]
            cov = second.reshape(T, Do, Do) - mean[:, :, None] * mean[:, None, :]
            out.append(0.5 * (cov + np.swapaxes(cov, 1, 2)))
        if return_h:
            out.append(h)
        return tuple(out) if len(out) > 1 else out[0]


def condition(
    mixture: Mixture,
    x: np.ndarray,
    in_idx: Sequence[int],
    out_idx: Sequence[int] | None = None,
    return_cov: bool = True,
):
    """One-shot GMR: conditional mean (T, Do) and total covariance (T, Do, Do) of ``out_idx`` given x."""
    return Conditioner(mixture, in_idx, out_idx)(x, return_cov=return_cov)
