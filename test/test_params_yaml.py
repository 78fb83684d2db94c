"""One definition per parameter: mcss_control/config/mcss.yaml says exactly what the nodes declare.

Every node declares its parameters from one table of mcss_core.params.ParamSpec (name, type, default,
description, range; a field of a pure settings dataclass takes the field's default). This test reads the
params file every process of the graph is started with and fails when any name, type or value in it
disagrees with the declaration, or when a declared parameter is missing from it, so that what a user reads
(and edits) in mcss.yaml is what the nodes run with.
"""
from pathlib import Path

import pytest

from mcss_control.node_params import COORDINATOR_PARAMS, MISSION_PARAMS, SUPERVISOR_PARAMS
from mcss_core.graph import load_params
from mcss_core.params import specs_by_name
from mcss_drivers.driver_core import NODE_PARAMS
from mcss_drivers.fake.process import FAKE_RIG_PARAMS
from mcss_planning.node_params import GLOBAL_PLANNER_PARAMS, LOCAL_PLANNER_PARAMS

YAML = Path(__file__).resolve().parents[1] / "mcss_control" / "config" / "mcss.yaml"

DECLARED = {
    "global_planner": GLOBAL_PLANNER_PARAMS, "local_planner": LOCAL_PLANNER_PARAMS,
    "coordinator": COORDINATOR_PARAMS, "supervisor": SUPERVISOR_PARAMS, "mission": MISSION_PARAMS,
    "fake_rig": FAKE_RIG_PARAMS, **NODE_PARAMS,
}
#: set per process by `mcss bringup` / the launch file (one driver per robot), so not in the shared file
PER_INSTANCE = {"robot_index"}
_TYPES = {"string": (str,), "bool": (bool,), "int": (int,), "float": (float, int)}


def _section(params, node):
    keys = [k for k in params if k != "/**" and k.rstrip("/").split("/")[-1] == node]
    assert len(keys) <= 1, f"{node}: more than one section ({keys})"
    return params[keys[0]] if keys else {}


def _agrees(spec, value) -> str:
    ok_type = isinstance(value, _TYPES[spec.kind]) and not (spec.kind != "bool" and isinstance(value, bool))
    if not ok_type:
        return f"type {type(value).__name__}, declared {spec.kind}"
    if value != spec.default:
        return f"value {value!r}, declared default {spec.default!r}"
    return ""


@pytest.fixture(scope="module")
def params():
    return load_params(YAML)


def test_every_section_is_a_node_that_declares_its_names_types_and_values(params):
    problems = []
    for key, body in params.items():
        if key == "/**":
            continue
        node = key.rstrip("/").split("/")[-1]
        if node not in DECLARED:
            problems.append(f"{key}: no node of that name")
            continue
        specs = specs_by_name(DECLARED[node])
        for name, value in body.items():
            if name not in specs:
                problems.append(f"{key}.{name}: not a parameter of {node}")
            elif _agrees(specs[name], value):
                problems.append(f"{key}.{name}: {_agrees(specs[name], value)}")
    assert not problems, "mcss.yaml disagrees with the declarations:\n" + "\n".join(problems)


def test_the_common_section_agrees_with_every_node_that_declares_the_name(params):
    problems = []
    for name, value in params.get("/**", {}).items():
        users = [n for n, specs in DECLARED.items() if name in specs_by_name(specs)]
        if not users:
            problems.append(f"/**.{name}: no node declares it")
        for node in users:
            if name in _section(params, node):
                continue  # the node's own section decides (checked above)
            why = _agrees(specs_by_name(DECLARED[node])[name], value)
            if why:
                problems.append(f"/**.{name} for {node}: {why}")
    assert not problems, "mcss.yaml's /** section disagrees with the declarations:\n" + "\n".join(problems)


def test_every_declared_parameter_is_in_the_file(params):
    missing = []
    common = params.get("/**", {})
    for node, specs in DECLARED.items():
        own = _section(params, node)
        missing += [f"{node}.{s.name}" for s in specs
                    if s.name not in own and s.name not in common and s.name not in PER_INSTANCE]
    assert not missing, "declared but not in mcss.yaml (a user cannot see them): " + ", ".join(missing)


def test_a_disagreement_is_caught():
    """The check itself: a wrong value, a wrong type and an unknown name are each reported."""
    spec = specs_by_name(SUPERVISOR_PARAMS)["rate_hz"]
    assert _agrees(spec, spec.default) == ""
    assert "value" in _agrees(spec, spec.default + 1.0)
    assert "type" in _agrees(spec, "20")
    assert "type" in _agrees(specs_by_name(SUPERVISOR_PARAMS)["check_clearance"], 1)
