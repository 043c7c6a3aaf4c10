"""Batched SO(3) exp/log in torch (float64), for the kinematics hot path.

lfd.geometry.so3 is the numpy reference; these follow the same conventions (rotation vectors,
angle in [0, pi]) and are written with elementwise ops and ``torch.where`` only, so that
``torch.compile`` fuses them (no data-dependent Python branches).
"""

from __future__ import annotations

import torch


def vee(W: torch.Tensor) -> torch.Tensor:
    return torch.stack([W[..., 2, 1], W[..., 0, 2], W[..., 1, 0]], dim=-1)


def hat(w: torch.Tensor) -> torch.Tensor:
    z = torch.zeros_like(w[..., 0])
    x, y, zz = w[..., 0], w[..., 1], w[..., 2]
    return torch.stack(
        [
            torch.stack([z, -zz, y], -1),
            torch.stack([zz, z, -x], -1),
            torch.stack([-y, x, z], -1),
        ],
        -2,
    )


def so3_exp(w: torch.Tensor) -> torch.Tensor:
    """Rodrigues: (..., 3) rotation vectors -> (..., 3, 3)."""
    th2 = (w * w).sum(-1)
    th = torch.sqrt(th2 + 1e-300)
    small = th2 < 1e-12
    s = torch.where(small, 1.0 - th2 / 6.0, torch.sin(th) / th)
    c = torch.where(small, 0.5 - th2 / 24.0, (1.0 - torch.cos(th)) / torch.where(small, 1.0, th2))
    W = hat(w)
    eye = torch.eye(3, dtype=w.dtype, device=w.device).expand(W.shape)
    return eye + s[..., None, None] * W + c[..., None, None] * (W @ W)


def so3_log(R: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) -> rotation vectors (..., 3), angle in [0, pi]; robust near 0 and near pi."""
    tr = R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2]
    cos = ((tr - 1.0) * 0.5).clamp(-1.0, 1.0)
    v = 0.5 * torch.stack(
        [R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1
    )  # sin(th) * axis
    sin = torch.sqrt((v * v).sum(-1) + 1e-300)
    th = torch.atan2(sin, cos)
    # generic / small angle: r = th / sin(th) * v
    small = th < 1e-6
    f = torch.where(small, 1.0 + th * th / 6.0, th / torch.where(small, 1.0, sin))
    r_gen = f[..., None] * v
    # near pi: axis from the symmetric part  S = (R + R^T)/2 - cos I = (1 - cos) a a^T
    d = torch.stack([R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]], -1) - cos[..., None]
    k = d.argmax(-1, keepdim=True)  # the best-conditioned column
    S = 0.5 * (R + R.transpose(-1, -2))
    col = torch.gather(S, -1, k[..., None].expand(*S.shape[:-1], 1)).squeeze(-1)  # S[:, k]
    col = col - cos[..., None] * torch.nn.functional.one_hot(k.squeeze(-1), 3).to(R.dtype)
    a = col / torch.sqrt((col * col).sum(-1, keepdim=True) + 1e-300)
    sgn = torch.where((a * v).sum(-1, keepdim=True) < 0, -1.0, 1.0)
    r_pi = (sgn * th[..., None]) * a
    near_pi = (th > 3.0)[..., None]
    return torch.where(near_pi, r_pi, r_gen)
