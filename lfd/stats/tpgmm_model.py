"""Task-parameterised GMM (Calinon 2016) on plain arrays: the skill seen from several task frames at once.

Every sample of trial i is expressed in each task frame j of that trial (pose A_ij, b_ij in {R}, the
frame of the trajectories): p_j = A^T (p - b), R_j = A^T R, d unchanged. The rotation goes to a
local tangent chart of the frame, r_j = log(C_j^T R_j), centred at the Karcher mean C_j of that
frame's local rotations (so r_j stays far from |r| = pi whatever the frame's own orientation), and
unwrapped along time. One GMM over the stacked xi = [t, p_1, r_1, d, t, p_2, r_2, d, ...] with
block-diagonal covariances (one 8x8 block per frame) is fitted by EM over all trials together:
each component is the product of its frame-wise Gaussians, with shared weights and
responsibilities (:func:`lfd.stats.em.run_em` with a block mask; standardised features, started
from K equal-count time bins).

Reproduction for new frames: GMR of each frame's block given t (in the frame's local coordinates,
independent of the new frames, so computed once per query grid), each frame's Gaussian moved into
{R} by its new (A_j, b_j) -- the rotation block becomes a right perturbation at the frame's mean
rotation R_j(t) = A_j C_j exp(r_j(t)) through J_r -- and the product of the frame-wise Gaussians per
time step: in the tangent space at the current estimate x(t), e_j = log(x^T R_j) and the
covariance carried by J_r^-1(e_j); precisions add, x <- x exp(mean), a few iterations. The
result is a mean pose and a covariance in the tangent space at it (a ``Reference``'s convention),
well defined for any orientation of the frames (180 deg included).
The reproduction's move and product live in :mod:`lfd.stats.tpgmm_product`; the registered
regressor ``tpgmm`` that wraps this model is :mod:`lfd.stats.tpgmm`.
"""

from __future__ import annotations

import numpy as np
from threadpoolctl import threadpool_limits

from lfd.geometry import karcher_mean_so3, so3_exp, so3_log, so3_right_jacobian
from lfd.stats.dataset import unwrap_rotvec
from lfd.stats.em import run_em
from lfd.stats.gmr import Standardiser, time_binned_init
from lfd.stats.mixture import Conditioner, Mixture
from lfd.stats.tpgmm_product import FrameGaussians, move, product

BLOCK = 8  # [t, p (3), r (3), d] per frame


def local_data(T_R_G: np.ndarray, d: np.ndarray, T_R_F: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One trial seen from frame F: local p (N, 3), local R (N, 3, 3), d (N,)."""
    A, b = T_R_F[:3, :3], T_R_F[:3, 3]
    p = (T_R_G[:, :3, 3] - b) @ A  # A^T (p - b)
    R = A.T @ T_R_G[:, :3, :3]
    return p, R, d


def block_mask(n_frames: int) -> np.ndarray:
    D = BLOCK * n_frames
    m = np.zeros((D, D))
    for j in range(n_frames):
        m[BLOCK * j : BLOCK * (j + 1), BLOCK * j : BLOCK * (j + 1)] = 1.0
    return m


class TPGMM:
    """TP-GMM over P task frames on plain arrays: ``fit``, ``local_gmr``, ``predict``
    (:func:`move`, :func:`product`)."""

    def __init__(
        self, n_components: int = 16, reg_covar: float = 1e-5, max_iter: int = 200, tol: float = 1e-3, coarse: int = 4
    ):
        self.n_components, self.reg_covar, self.max_iter, self.tol, self.coarse = (
            n_components,
            reg_covar,
            max_iter,
            tol,
            coarse,
        )

    # ---------------------------------------------------------------------------------- fitting
    def fit(self, t: list[np.ndarray], T_R_G: list[np.ndarray], d: list[np.ndarray], frames: list[np.ndarray]) -> TPGMM:
        """t[i] (N_i,), T_R_G[i] (N_i, 4, 4), d[i] (N_i,), frames[i] (P, 4, 4): trial i's frames in {R}."""
        P = len(frames[0])
        self.n_frames = P
        local = [[local_data(T, di, F[j]) for T, di, F in zip(T_R_G, d, frames)] for j in range(P)]
        # each frame's chart centre: the Karcher mean of its local rotations over all trials
        self.C = np.stack([karcher_mean_so3(np.concatenate([R for _, R, _ in local[j]])) for j in range(P)])
        cols = []
        for j in range(P):
            rows = [
                np.column_stack([ti, p, unwrap_rotvec(so3_log(self.C[j].T @ R)), di])
                for ti, (p, R, di) in zip(t, local[j])
            ]
            cols.append(np.concatenate(rows))
        X = np.concatenate(cols, axis=1)  # (N, 8 P)
        self.scaler_ = Standardiser.fit(X)
        Z = self.scaler_(X)
        mask = block_mask(P)
        K = self.n_components
        kw = dict(reg_covar=self.reg_covar, max_iter=self.max_iter, tol=self.tol, mask=mask)
        with threadpool_limits(1, user_api="blas"):
            start = None
            self.coarse_iter_ = 0
            if self.coarse > 1 and len(Z) // self.coarse >= (BLOCK + 1) * K:
                Zc = Z[:: self.coarse]
                w, mu, S = time_binned_init(Zc, K, self.reg_covar)
                res = run_em(Zc, w, mu, S * mask, **kw)
                start, self.coarse_iter_ = (res.weights, res.means, res.covariances), res.n_iter
            if start is None:
                w, mu, S = time_binned_init(Z, K, self.reg_covar)
                start = (w, mu, S * mask)
            self.em_ = run_em(Z, *start, **kw)
        self.mixture_z_ = Mixture(self.em_.weights, self.em_.means, self.em_.covariances)
        self._build_conditioners()
        return self

    def _build_conditioners(self) -> None:
        m = self.mixture_z_
        self._cond = []
        for j in range(self.n_frames):
            blk = slice(BLOCK * j, BLOCK * (j + 1))
            mj = Mixture(m.weights, m.means[:, blk], m.covariances[:, blk, blk])
            self._cond.append(Conditioner(mj, [0]))

    # ---------------------------------------------------------------------------- reproduction
    def local_chart(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """GMR of every frame's block given t in the frame's chart: mean (P, T, 7), cov (P, T, 7, 7) of
        [p_j, r_j, d] (R_j = C_j exp(r_j))."""
        t = np.asarray(t, np.float64)
        sh, sc = self.scaler_.shift, self.scaler_.scale
        means, covs = [], []
        for j, cond in enumerate(self._cond):
            o = BLOCK * j
            mz, cz = cond(((t - sh[o]) / sc[o])[:, None])
            so = sc[o + 1 : o + BLOCK]
            means.append(mz * so + sh[o + 1 : o + BLOCK])
            covs.append(cz * so[:, None] * so[None, :])
        return np.stack(means), np.stack(covs)

    def local_gmr(self, t: np.ndarray) -> FrameGaussians:
        """:meth:`local_chart` as pose Gaussians in the frames' local coordinates (R = C_j exp(r_j), the
        chart covariance carried to a right perturbation by J_r(r_j)): what does not depend on where the
        frames are, so new frames cost only :func:`move` and the product."""
        m, S = self.local_chart(t)
        M = np.zeros(S.shape)
        M[..., :3, :3] = np.eye(3)
        M[..., 3:6, 3:6] = so3_right_jacobian(m[..., 3:6])
        M[..., 6, 6] = 1.0
        cov = M @ S @ np.swapaxes(M, -1, -2)
        cov = 0.5 * (cov + np.swapaxes(cov, -1, -2))
        return FrameGaussians(
            m[..., :3].copy(), self.C[:, None] @ so3_exp(m[..., 3:6]), m[..., 6].copy(), cov, np.linalg.inv(cov)
        )

    def predict(self, t: np.ndarray, frames: np.ndarray, local: FrameGaussians | None = None):
        """Mean p (T, 3), R (T, 3, 3), d (T,) and cov (T, 7, 7) (right perturbation at R) for frames (P, 4, 4)."""
        # tiny matrices in batches: one BLAS thread (threads only contend here)
        with threadpool_limits(1, user_api="blas"):
            return product(move(self.local_gmr(t) if local is None else local, np.asarray(frames, np.float64)))

    # ------------------------------------------------------------------------------- storage
    def arrays(self) -> dict[str, np.ndarray]:
        m = self.mixture_z_
        return {
            "weights": m.weights,
            "means_z": m.means,
            "covariances_z": m.covariances,
            "shift": self.scaler_.shift,
            "scale": self.scaler_.scale,
            "chart_centres": self.C,
            "converged": np.array(bool(self.em_.converged)),
            "n_iter": np.array(int(self.em_.n_iter)),
        }

    @classmethod
    def from_arrays(cls, a: dict[str, np.ndarray]) -> TPGMM:
        """The fitted model back from :meth:`arrays` (e.g. the regressor stage's ``gmm`` artefact)."""
        self = cls(n_components=len(a["weights"]))
        self.mixture_z_ = Mixture(a["weights"], a["means_z"], a["covariances_z"])
        self.scaler_ = Standardiser(np.asarray(a["shift"], float), np.asarray(a["scale"], float))
        self.C = np.asarray(a["chart_centres"], float)
        self.n_frames = len(self.C)
        self._build_conditioners()
        return self
