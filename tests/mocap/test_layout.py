import pytest
from pydantic import ValidationError

from lfd.world.markers import MarkersConfig
from tests.helpers import composed


def test_defaults_match_composed_config_and_contract():
    m = MarkersConfig(**composed("markers", "default"))
    assert m == MarkersConfig()
    assert m.gripper["G4"] == (0.010, 0.000, -0.180)
    assert m.receptacle["R4"] == (0.075, -0.045, 0.020)
    assert m.fingers == ("F1", "F2") and m.finger_marker_offset == 0.012
    assert m.gripper_points().shape == (4, 3) and m.all_names[:4] == ["G1", "G2", "G3", "G4"]


def test_section_registered():
    from lfd.registry import sections

    assert sections()["markers"] is MarkersConfig


@pytest.mark.parametrize(
    "change, match",
    [
        ({"gripper": {"G1": [0, 0, 0], "G2": [0.1, 0, 0], "G3": [0, 0.1, 0]}}, ">= 4 gripper markers"),
        ({"gripper": {"G1": [0, 0, 0], "G2": [0.1, 0, 0], "G3": [0, 0.1, 0], "G4": [0.1, 0.1, 0]}}, "coplanar"),
        ({"fingers": ["F1"]}, "fingers"),
        ({"receptacle": {"R1": [0, 0, 0], "R2": [0.1, 0, 0], "R3": [0.2, 0, 0.0001]}}, "collinear"),
        ({"receptacle": {"R1": [0, 0, 0], "R2": [0.1, 0, 0]}}, ">= 3 receptacle"),
        ({"fingers": ["F1", "G2"]}, "repeated: G2"),
        ({"weights": {"G9": 2.0}}, "unknown markers G9"),
        ({"weights": {"G1": 0.0}}, "> 0"),
        ({"gripper_typo": {}}, "Extra inputs"),
    ],
)
def test_validation_errors(change, match):
    with pytest.raises(ValidationError, match=match):
        MarkersConfig(**change)
