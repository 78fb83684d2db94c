"""The graph contract (mcss_core.graph): topics and QoS, the UDP port plan, the params file."""
from pathlib import Path

import pytest

from mcss_core.graph import TOPICS, ParamsError, UdpPorts, load_params, node_params, robot_ns, topic_qos

PARAMS = Path(__file__).resolve().parents[2] / "mcss_control" / "config" / "mcss.yaml"


def test_topics_and_qos():
    assert topic_qos("robot_3/joint_states") == TOPICS["robot_<k>/joint_states"][1]
    assert topic_qos("global_path").durability == "transient_local"
    assert topic_qos("system_status").durability == "transient_local"
    with pytest.raises(KeyError, match="not in"):
        topic_qos("nope")
    assert robot_ns(2) == "robot_2"
    with pytest.raises(ValueError, match="robot index"):
        robot_ns(0)


def test_port_plan_is_unique_and_checked():
    p = UdpPorts(30000)
    ports = [p.motion_card(k) for k in range(1, 6)] + [p.motion_card_driver(k) for k in range(1, 6)] + \
            [p.tension_sensor_driver(k) for k in range(1, 6)] + [p.object_tracker(), p.obstacle_tracker(), p.sensor_source()]
    assert len(set(ports)) == len(ports)
    with pytest.raises(ValueError, match="udp_base_port"):
        UdpPorts(80)


def test_shipped_params_file_loads_and_overlays():
    params = load_params(PARAMS)
    for node in ("global_planner", "local_planner", "coordinator", "supervisor", "mission", "fake_rig",
                 "motion_card_driver", "tension_sensor_driver"):
        assert f"/**/{node}" in params
    lp = node_params(params, "local_planner")
    assert lp["scenario"] == "scenario1" and lp["dt_s"] == 0.1
    assert node_params({"/mcss/local_planner": {"dt_s": 0.2}}, "local_planner")["dt_s"] == 0.2


def test_params_errors_name_file_and_field(tmp_path):
    bad = tmp_path / "p.yaml"
    bad.write_text("a:\n  params: {}\n")
    with pytest.raises(ParamsError, match="p.yaml: a: expected exactly one key 'ros__parameters'"):
        load_params(bad)
    bad.write_text("a:\n  ros__parameters:\n    x: {y: 1}\n")
    with pytest.raises(ParamsError, match=r"a\.x: expected a scalar"):
        load_params(bad)
    bad.write_text("a:\n  ros__parameters:\n    x: .nan\n")
    with pytest.raises(ParamsError, match=r"a\.x: must be finite"):
        load_params(bad)
    with pytest.raises(ParamsError, match="cannot read"):
        load_params(tmp_path / "missing.yaml")


def test_overrides_reach_every_section_that_sets_them(tmp_path):
    from mcss_core.graph import effective_params, parse_override, write_params

    params = {"/**": {"scenario": "scenario1"}, "/**/local_planner": {"dt_s": 0.1}, "/**/mission": {"x": 1}}
    out = effective_params(params, dict([parse_override("dt_s:=0.05"), parse_override("scenario:=lab")]))
    assert out["/**"] == {"scenario": "lab", "dt_s": 0.05}
    assert out["/**/local_planner"]["dt_s"] == 0.05 and "dt_s" not in out["/**/mission"]
    assert params["/**/local_planner"]["dt_s"] == 0.1  # input untouched
    path = write_params(out, tmp_path / "p.yaml")
    assert load_params(path) == out
    with pytest.raises(ParamsError, match="expected NAME:=VALUE"):
        parse_override("dt_s=0.1")


def test_shared_validators_name_the_field_and_refuse_what_they_should():
    from mcss_core import validation as v

    assert v.number(2, "x", gt=1) == 2.0 and v.positive("3.5", "x") == 3.5 and v.non_negative(0, "x") == 0.0
    for bad, text in ((True, "expected a number"), ("a", "expected a number"), (float("nan"), "must be finite")):
        with pytest.raises(ValueError, match=f"^x: {text}"):
            v.number(bad, "x")
    with pytest.raises(ValueError, match=r"^x: must be > 0.0"):
        v.positive(0.0, "x")
    with pytest.raises(ValueError, match=r"^x: must be >= 0 and <= 1"):
        v.number(2, "x", ge=0, le=1)
    with pytest.raises(ValueError, match="^n: expected an integer"):
        v.integer(1.0, "n")
    with pytest.raises(ValueError, match="^n: must be >= 2"):
        v.integer(1, "n", ge=2)
    with pytest.raises(ValueError, match="^b: expected a bool"):
        v.boolean(1, "b")
    with pytest.raises(ValueError, match="^m: must be one of a, b"):
        v.one_of("c", "m", ("a", "b"))
    with pytest.raises(ValueError, match=r"^p\[1\]: must be finite"):
        v.vector3([0, float("inf"), 0], "p")
    with pytest.raises(ValueError, match=r"^q: expected shape \(n, 3\)"):
        v.array([[1, 2]], "q", (None, 3))
    with pytest.raises(ValueError, match=r"^q\[0, 1\]: must be finite"):
        v.array([[1, float("nan"), 3]], "q", (None, 3))
    with pytest.raises(ValueError, match="^rng: expected a numpy.random.Generator"):
        v.rng(42)
