"""The model table shipped in the package against `vectors/models.json`."""

from __future__ import annotations

import math

import pytest

from arosctl.protocol.errors import UnknownModel
from arosctl.protocol.models import MODELS, get_model, model_for_subclass
from conftest import load_vectors

VECTOR_MODELS = load_vectors("models.json")["models"]


@pytest.mark.parametrize("name", sorted(VECTOR_MODELS))
def test_every_vector_model_is_shipped_with_its_factors_and_poses(name):
    v = VECTOR_MODELS[name]
    m = get_model(name)
    assert m.robot_class == v["Class"]
    assert (m.dist_conv, m.angle_conv, m.vel_conv, m.range_conv, m.diff_conv, m.vel2_divisor) == (
        v["DistConvFactor"], v["AngleConvFactor"], v["VelConvFactor"], v["RangeConvFactor"],
        v["DiffConvFactor"], v["Vel2Divisor"])
    assert (m.max_vel_mm_s, m.max_rvel_deg_s, m.sonar_num) == (v["MaxVelocity"], v["MaxRVelocity"], v["SonarNum"])
    assert (m.radius_mm, m.width_mm, m.length_mm) == (v["RobotRadius"], v["RobotWidth"], v["RobotLength"])
    poses = [(p.number, p.x_mm, p.y_mm, p.heading_deg) for p in m.sonar_poses]
    assert poses == [(p["index"], p["x_mm"], p["y_mm"], p["heading_deg"]) for p in v["sonar_poses"]]


def test_headings_use_the_exact_factor():
    assert math.isclose(get_model("p3dx-sh").heading_rad_per_unit, 2 * math.pi / 4096)
    assert math.isclose(get_model("psos1m").heading_rad_per_unit, 2 * math.pi / 1024)


def test_lookup_by_subclass_is_case_insensitive_with_default():
    assert model_for_subclass("P3DX-SH") == (MODELS["p3dx-sh"], True)
    assert model_for_subclass("no-such-robot") == (MODELS["p3dx-sh"], False)
    assert model_for_subclass(None, default="amigo-sh")[0].subclass == "amigo-sh"


def test_unknown_model_suggests_close_names():
    with pytest.raises(UnknownModel) as info:
        get_model("p3dxsh")
    assert "p3dx-sh" in (info.value.hint or "")


def test_overrides_make_a_changed_copy():
    m = get_model("p3dx-sh").with_overrides(dist_conv=0.5)
    assert m.dist_conv == 0.5 and get_model("p3dx-sh").dist_conv == 1.0
    with pytest.raises(UnknownModel):
        get_model("p3dx-sh").with_overrides(warp_factor=9)


def test_placeholder_poses_are_not_transducers():
    powerbot = get_model("powerbot-sh")
    assert 7 not in powerbot.transducers and 15 not in powerbot.transducers
    assert len(powerbot.transducers) == 28
    assert get_model("p3dx-sh").transducers == tuple(range(16))


def test_polling_numbers_sonar_from_one():
    from arosctl.protocol.commands import polling
    from arosctl.protocol.packet import parse_hex

    vectors = {v["name"]: v for v in load_vectors("commands.json")["vectors"]}
    assert polling([0, 7, 3, 4]) == parse_hex(vectors["POLLING 1,8,4,5 (comStrN)"]["hex"])


def test_a_sonar_echo_lies_along_its_transducer_and_no_echo_is_none():
    from arosctl.protocol.models import SONAR_NO_ECHO_MM, get_model

    m = get_model("p3dx-sh")
    pose = m.sonar_pose(4)  # a front transducer facing forward
    assert pose is not None and pose.is_transducer
    x, y = m.sonar_echo(4, 1000)
    h = math.radians(pose.heading_deg)
    assert (x, y) == pytest.approx((pose.x_mm + 1000 * math.cos(h), pose.y_mm + 1000 * math.sin(h)))
    assert m.sonar_echo(4, SONAR_NO_ECHO_MM) is None and m.sonar_echo(4, 0) is None
    assert m.sonar_echo(99, 1000) is None
