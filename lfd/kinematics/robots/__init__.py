"""The built-in robots (kind ``robot``): each module holds one arm's published numbers, writes its URDF
and registers its config model; ``urdf`` takes any serial arm's URDF (docs/robots.md)."""

from lfd.kinematics.robots import gen3, panda, ur5e, user_urdf  # noqa: F401  (registration)
