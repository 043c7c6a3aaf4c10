"""The ``markers`` config section: rigid-body marker layouts of the gripper and the receptacle.

    gripper:    name -> [x, y, z] in {G} (m), >= 4 markers, not coplanar
    fingers:    [F1, F2], one marker per finger tip; d_G = |F1 - F2| - finger_marker_offset
    receptacle: name -> [x, y, z] in {R} (m), >= 3 markers, not collinear
    box:        name -> [x, y, z] in {B} (m), none (default) or >= 3 markers, not collinear: with them
                the filter recovers the box's start pose {B0} (``markers=box``: conf/markers/box.yaml)
    weights:    optional name -> relative weight in the pose fit (default 1 for every marker)

This is the one definition of the layout: the synthetic world, the scene, the filter and the
calibration's tool markers all read it. ``resolve_layout`` gives the numpy view the simulation uses.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydantic import Field, ValidationError, field_validator, model_validator

from lfd.config import format_validation_error
from lfd.errors import ConfigError
from lfd.registry import Params, register_section

Vec3 = tuple[float, float, float]

DEFAULT_GRIPPER: dict[str, Vec3] = {
    "G1": (0.030, 0.020, -0.100),
    "G2": (-0.030, 0.025, -0.120),
    "G3": (0.000, -0.035, -0.140),
    "G4": (0.010, 0.000, -0.180),
}
DEFAULT_RECEPTACLE: dict[str, Vec3] = {
    "R1": (0.060, 0.060, 0.050),
    "R2": (-0.060, 0.060, 0.050),
    "R3": (-0.060, -0.060, 0.050),
    "R4": (0.075, -0.045, 0.020),
}

# geometric tolerances of the validation (m): a marker set thinner than this is degenerate
_MIN_SPREAD = 0.005


def _spread(pts: np.ndarray) -> np.ndarray:
    """Singular values of the centred point set (descending): rank/thickness of the layout."""
    return np.linalg.svd(pts - pts.mean(0), compute_uv=False)


def _rigid_set(v: dict, what: str, expected: str) -> dict:
    """``v`` (name -> position) if it is >= 3 markers that are not collinear (a rigid body's pose needs them)."""
    if len(v) < 3:
        raise ValueError(f"needs {expected} {what} markers, got {len(v)} ({', '.join(v)})")
    s = _spread(np.asarray(list(v.values()), float))
    if s[1] < _MIN_SPREAD:
        raise ValueError(
            f"{what} markers are collinear (width {s[1]:.2g} m < {_MIN_SPREAD} m); expected >= 3 non-collinear markers"
        )
    return v


class MarkersConfig(Params):
    gripper: dict[str, Vec3] = Field(default_factory=lambda: dict(DEFAULT_GRIPPER), description="{G} coords, m")
    fingers: tuple[str, str] = Field(("F1", "F2"), description="finger-tip marker labels")
    finger_marker_offset: float = Field(0.012, ge=0, description="|F1-F2| minus the finger distance, m")
    receptacle: dict[str, Vec3] = Field(default_factory=lambda: dict(DEFAULT_RECEPTACLE), description="{R} coords, m")
    box: dict[str, Vec3] = Field(
        default_factory=dict, description="{B} coords, m (box bottom centre, z up); empty: the box carries no markers"
    )
    weights: dict[str, float] = Field(default_factory=dict, description="per-marker fit weight, default 1")

    @field_validator("gripper")
    @classmethod
    def _gripper_ok(cls, v):
        if len(v) < 4:
            raise ValueError(f"needs >= 4 gripper markers, got {len(v)} ({', '.join(v)})")
        pts = np.asarray(list(v.values()), float)
        s = _spread(pts)
        if s[2] < _MIN_SPREAD:
            raise ValueError(
                f"gripper markers are coplanar (thickness {s[2]:.2g} m < {_MIN_SPREAD} m); "
                "expected >= 4 non-coplanar markers"
            )
        return v

    @field_validator("receptacle")
    @classmethod
    def _receptacle_ok(cls, v):
        return _rigid_set(v, "receptacle", ">= 3")

    @field_validator("box")
    @classmethod
    def _box_ok(cls, v):
        return _rigid_set(v, "box", "none or >= 3") if v else v

    @model_validator(mode="after")
    def _unique(self):
        names = [*self.gripper, *self.fingers, *self.receptacle, *self.box]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(
                f"marker names must be unique across gripper, fingers, receptacle and box; repeated: {', '.join(dup)}"
            )
        unknown = sorted(set(self.weights) - set(names))
        if unknown:
            raise ValueError(f"weights name unknown markers {', '.join(unknown)}; known: {', '.join(names)}")
        bad = {k: w for k, w in self.weights.items() if not w > 0}
        if bad:
            raise ValueError(f"weights must be > 0, got {bad}")
        return self

    # ---------------------------------------------------------------- convenience arrays
    @property
    def gripper_names(self) -> list[str]:
        return list(self.gripper)

    @property
    def receptacle_names(self) -> list[str]:
        return list(self.receptacle)

    def gripper_points(self) -> np.ndarray:
        """(M, 3) gripper marker positions in {G}, in ``gripper_names`` order."""
        return np.asarray(list(self.gripper.values()), float)

    def receptacle_points(self) -> np.ndarray:
        return np.asarray(list(self.receptacle.values()), float)

    @property
    def box_names(self) -> list[str]:
        return list(self.box)

    def box_points(self) -> np.ndarray:
        """(M, 3) box marker positions in {B}, in ``box_names`` order ((0, 3) without box markers)."""
        return np.asarray(list(self.box.values()), float).reshape(-1, 3)

    def weight_of(self, names) -> np.ndarray:
        return np.asarray([self.weights.get(n, 1.0) for n in names], float)

    @property
    def all_names(self) -> list[str]:
        return [*self.gripper, *self.fingers, *self.receptacle, *self.box]


register_section("markers", MarkersConfig)

# Finger markers sit this far above the grasp centre (along -z of {G}), on the pads' outer faces.
FINGER_MARKER_HEIGHT = 0.004


@dataclass(frozen=True)
class Layout:
    """The layout as arrays, for the simulation (built by :func:`resolve_layout`)."""

    gripper: dict[str, np.ndarray]  # name -> (3,) in {G}
    fingers: tuple[str, str]  # F1 on the +x finger, F2 on the -x finger
    finger_marker_offset: float  # each finger marker sits half of it outside its pad's inner face
    receptacle: dict[str, np.ndarray]  # name -> (3,) in {R}
    box: dict[str, np.ndarray] = field(default_factory=dict)  # name -> (3,) in {B}; empty: no box markers

    @property
    def labels(self) -> list[str]:
        """All labels in recording order: gripper body, fingers, receptacle, box."""
        return [*self.gripper, *self.fingers, *self.receptacle, *self.box]

    @property
    def gripper_points(self) -> np.ndarray:
        return np.array([self.gripper[k] for k in self.gripper], dtype=float).reshape(-1, 3)

    @property
    def receptacle_points(self) -> np.ndarray:
        return np.array([self.receptacle[k] for k in self.receptacle], dtype=float).reshape(-1, 3)

    @property
    def box_points(self) -> np.ndarray:
        return np.array([self.box[k] for k in self.box], dtype=float).reshape(-1, 3)


def resolve_layout(markers: MarkersConfig | dict | None = None) -> Layout:
    """The :class:`Layout` of the ``markers`` section (a model, a dict of the same shape, or None = defaults)."""
    if markers is None:
        markers = MarkersConfig()
    elif isinstance(markers, dict):
        try:
            markers = MarkersConfig.model_validate(markers)
        except ValidationError as e:
            raise ConfigError(format_validation_error(e, prefix="markers", model=MarkersConfig)) from None
    elif not isinstance(markers, MarkersConfig):
        raise ConfigError(
            f"markers: expected a mapping with gripper/fingers/finger_marker_offset/receptacle, "
            f"got {type(markers).__name__}"
        )
    return Layout(
        gripper={k: np.asarray(v, float) for k, v in markers.gripper.items()},
        fingers=tuple(markers.fingers),
        finger_marker_offset=float(markers.finger_marker_offset),
        receptacle={k: np.asarray(v, float) for k, v in markers.receptacle.items()},
        box={k: np.asarray(v, float) for k, v in markers.box.items()},
    )
