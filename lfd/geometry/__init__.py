"""Batched SO(3) / SE(3) in numpy (float64, leading batch dims, no Python loops over samples).

Conventions: rotations (..., 3, 3); rotation vectors (..., 3); poses (..., 4, 4) with frames in the
variable names (``T_R_G`` = pose of {G} in {R}); twists [rho, phi] (translation first);
quaternions only at I/O with the order named (``"wxyz"`` MuJoCo, ``"xyzw"`` scipy).

    from lfd.geometry import so3_exp, so3_log, se3_inv, karcher_mean_so3, quat_to_matrix
"""

from lfd.geometry.interp import interp_se3, interp_so3
from lfd.geometry.se3 import (
    se3_adjoint,
    se3_compose,
    se3_distance,
    se3_exp,
    se3_from_Rp,
    se3_interp,
    se3_inv,
    se3_log,
    se3_mean,
    se3_to_Rp,
    transform_points,
)
from lfd.geometry.so3 import (
    axis_angle_to_matrix,
    hat,
    is_rotation,
    karcher_mean_so3,
    matrix_to_quat,
    matrix_to_rotvec,
    project_to_so3,
    quat_to_matrix,
    random_rotation,
    rot_x,
    rot_y,
    rot_z,
    rotvec_apply,
    rotvec_relative,
    rotvec_to_matrix,
    slerp_so3,
    so3_angle,
    so3_distance,
    so3_exp,
    so3_left_jacobian,
    so3_left_jacobian_inv,
    so3_log,
    so3_right_jacobian,
    so3_right_jacobian_inv,
    vee,
)

__all__ = [n for n in dir() if not n.startswith("_") and n not in ("interp", "se3", "so3")]
