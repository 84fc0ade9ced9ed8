"""Parameter tables: pure checks, and the rclpy declaration with descriptors and validation."""

import math
from array import array
from dataclasses import dataclass

import pytest
from rclpy.parameter import Parameter

from crawler_control.params import ParamSpec, check_all, declare
from crawler_model.params import defaults, from_fields, resolve

SPECS = (
    ParamSpec("timeout_s", 0.2, "command watchdog, s", lo=0.01, hi=5.0),
    ParamSpec("rate_hz", 100, "loop rate, Hz", lo=1, hi=2000),
    ParamSpec("backend", "sim", "which backend", read_only=True, choices=("sim", "can")),
    ParamSpec("gui", False, "open the pybullet GUI"),
    ParamSpec("gains", [1.0, 0.1], "PI gains", lo=0.0, hi=100.0),
)


@pytest.mark.parametrize(
    ("values", "reason"),
    [
        ({"timeout_s": 0.5}, None),
        ({"timeout_s": 1}, None),  # an int where a float is declared is fine
        ({"timeout_s": 0.0}, "timeout_s: 0.0 is below the minimum 0.01"),
        ({"timeout_s": 9.0}, "timeout_s: 9.0 is above the maximum 5.0"),
        ({"timeout_s": math.nan}, "timeout_s: nan is not finite"),
        ({"timeout_s": "fast"}, "timeout_s: expected float, got str"),
        ({"rate_hz": 2.5}, "rate_hz: expected int, got float"),
        ({"rate_hz": True}, "rate_hz: expected int, got bool"),
        ({"backend": "gazebo"}, "backend: 'gazebo' is not one of ['sim', 'can']"),
        ({"gui": 1}, "gui: expected bool, got int"),
        ({"gains": [1.0, -1.0]}, "gains: -1.0 is below the minimum 0.0"),
        ({"gains": 3.0}, "gains: expected a list, got float"),
        ({"nope": 1}, "nope: not a parameter of this node"),
    ],
)
def test_check_table(values, reason):
    assert check_all(SPECS, values) == ([] if reason is None else [reason])


def test_resolve_fills_in_the_defaults_and_checks_every_value():
    assert resolve(SPECS) == defaults(SPECS)
    assert resolve(SPECS, {"rate_hz": 50}) == {**defaults(SPECS), "rate_hz": 50}
    with pytest.raises(ValueError, match=r"^invalid parameters: timeout_s: 9\.0 is above .*; nope"):
        resolve(SPECS, {"timeout_s": 9.0, "nope": 1})


def test_from_fields_builds_a_config_named_like_its_parameters():
    @dataclass(frozen=True)
    class Loop:
        timeout_s: float
        rate_hz: int

    assert from_fields(Loop, resolve(SPECS)) == Loop(0.2, 100)
    assert from_fields(Loop, {"x.timeout_s": 1.0, "x.rate_hz": 5}, "x.") == Loop(1.0, 5)


def test_declare_describes_and_validates(ros_context):
    import rclpy

    node = rclpy.create_node("params_probe", context=ros_context)
    seen = []
    try:
        values = declare(node, SPECS, on_change=seen.append)
        assert values["timeout_s"] == 0.2 and values["backend"] == "sim"
        desc = node.describe_parameter("timeout_s")
        assert desc.description == "command watchdog, s"
        assert desc.floating_point_range[0].to_value == 5.0
        assert node.describe_parameter("rate_hz").integer_range[0].to_value == 2000
        assert node.describe_parameter("backend").read_only
        bad = node.set_parameters([Parameter("timeout_s", value=7.0)])[0]
        assert not bad.successful
        assert node.get_parameter("timeout_s").value == 0.2
        good = node.set_parameters([Parameter("timeout_s", value=0.5)])[0]
        assert good.successful and seen == [{"timeout_s": 0.5}]
        assert not node.set_parameters([Parameter("backend", value="can")])[0].successful
        # arrays arrive as array.array from rclpy (and `ros2 param set`): valid ones are taken
        gains = Parameter("gains", value=array("d", [2.0, 0.5]))
        assert node.set_parameters([gains])[0].successful
        assert seen[-1] == {"gains": [2.0, 0.5]} and isinstance(seen[-1]["gains"], list)
        assert not node.set_parameters([Parameter("gains", value=[2.0, -0.5])])[0].successful
    finally:
        node.destroy_node()


def test_declare_refuses_a_bad_start_value(ros_context):
    import rclpy

    node = rclpy.create_node(
        "params_probe_bad",
        context=ros_context,
        parameter_overrides=[Parameter("timeout_s", value=50.0)],
    )
    try:
        with pytest.raises(ValueError, match=r"invalid parameters: timeout_s"):
            declare(node, SPECS)
    finally:
        node.destroy_node()
