"""Section ``solver`` (kind ``solver``, name ``pmp``): the PMP solver's parameters.

What each law and each addition computes: lfd.kinematics.pmp_law; docs/concepts.md lists what the
additions change against the paper's law.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from lfd.registry import Params


class PMPParams(Params):
    law: Literal["gauss_newton", "pmp"] = Field(
        "gauss_newton",
        description="'gauss_newton': one warm-started J^+ correction per reference sample "
        "(cost gradient in the null space kept); 'pmp': the first-order attractor law with substeps (the paper's "
        "with feedforward, project_cost and cost_limit false)",
    )
    k_l: float = Field(400.0, gt=0, description="position attractor gain (Pi = k_l (p_G - p))")
    k_r: float = Field(100.0, gt=0, description="orientation attractor gain")
    k_h: float = Field(1.0, ge=0, description="cost gradient gain (each cost also has its own weight)")
    gains: float | list[float] = Field(1.0, description="A: joint admittance, a number or one number per joint (> 0)")
    substeps: int = Field(4, ge=1, le=100, description="Euler substeps per reference sample")
    cost_speed: float = Field(
        0.25, gt=0, le=1.0, description="the cost term alone moves a joint at most this fraction of its limit"
    )
    feedforward: bool = Field(True, description="add J^+ V_ref (reference twist); false = the paper's law")
    project_cost: bool = Field(True, description="project the cost term into the null space of J")
    cost_limit: bool = Field(
        True,
        description="cap the cost term's joint speed at cost_speed and shrink it first "
        "when a velocity limit binds; false = the paper's sum, only scaled uniformly at a limit",
    )
    converge_s: float = Field(3.0, ge=0, le=60, description="initial convergence phase on the first pose, s")
    converge_dt: float = Field(0.0025, gt=0, le=0.05, description="time step of the convergence phase, s")
    max_dt: float = Field(
        0.0025, gt=0, le=0.05, description="largest Euler step: substeps = max(substeps, ceil(sample dt / max_dt))"
    )
    transient_s: float = Field(0.0, ge=0, le=600, description="tracking time excluded from error statistics, s")
    hold_unreachable: float = Field(
        0.05,
        ge=0,
        description="transient_s = 0: a candidate still this far (m) from the first pose after "
        "the convergence phase (infeasible whatever follows) is held at its posture instead of tracked; its errors "
        "are those of holding still; 0 = track every candidate",
    )
    gn_gain: float = Field(1.0, gt=0, le=1.0, description="gauss_newton: fraction of the error corrected per step")
    gn_max_dt: float = Field(
        0.02,
        gt=0,
        le=0.5,
        description="gauss_newton: largest step; more steps per sample when a sample interval is longer",
    )
    gn_stride: int = Field(
        1,
        ge=1,
        le=50,
        description="gauss_newton: one step per this many reference samples "
        "(steps at most gn_max_dt apart); the samples in between get the joint-space interpolation "
        "of the two steps' postures, their errors and manipulability evaluated in one batch; 1 = a "
        "step at every sample",
    )
    gn_converge_dt: float = Field(0.05, gt=0, le=0.5, description="gauss_newton: step of the convergence phase, s")
    compile: bool = Field(
        False,
        description="torch.compile the step (inductor CPU, needs a C++ compiler, cached on "
        "disk; falls back to eager with one line); false = the eager step",
    )
    threads: int = Field(
        1, ge=0, le=256, description="torch threads while solving (docs/scaling.md: why 1); 0 = leave torch's setting"
    )
