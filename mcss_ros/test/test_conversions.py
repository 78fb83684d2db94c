"""mcss_drivers.conversions: QoS profiles from the graph table, shapes <-> mcss_msgs/Obstacle, messages."""
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

from mcss_core.geometry import Cuboid, Cylinder, Sphere
from mcss_ros import conversions as cv
from mcss_msgs.msg import Obstacle


def test_qos_profiles_follow_the_graph_table():
    q = cv.qos("static_obstacles")
    assert q.durability == DurabilityPolicy.TRANSIENT_LOCAL and q.reliability == ReliabilityPolicy.RELIABLE
    assert q.depth == 1
    q = cv.qos("robot_3/joint_states")
    assert q.durability == DurabilityPolicy.VOLATILE and q.depth == 10
    with pytest.raises(KeyError, match="not in mcss_core.graph.TOPICS"):
        cv.qos("no_such_topic")


coords = st.floats(-10, 10)
sizes = st.floats(0.01, 5)


@settings(max_examples=100, deadline=None)
@given(kind=st.sampled_from(["sphere", "cylinder", "cuboid"]), p=st.tuples(coords, coords, coords),
       d=st.tuples(sizes, sizes, sizes), v=st.tuples(coords, coords, coords))
def test_shapes_round_trip_through_the_message(kind, p, d, v):
    shape = {"sphere": lambda: Sphere(p, d[0]), "cylinder": lambda: Cylinder(p, d[0], d[1]),
             "cuboid": lambda: Cuboid(p, d)}[kind]()
    msg = cv.shape_to_msg(shape, "X1", v, False, 1_500_000_000)
    assert msg.id == "X1" and not msg.is_static
    assert (msg.stamp.sec, msg.stamp.nanosec) == (1, 500_000_000)
    assert (msg.velocity.x, msg.velocity.y, msg.velocity.z) == v
    assert msg.pose.orientation.w == 1.0
    assert cv.msg_to_shape(msg) == shape


def test_message_layout_per_shape():
    m = cv.shape_to_msg(Cylinder((1.0, 2.0, 0.5), 0.3, 1.2), "C1", is_static=True)
    assert m.shape == Obstacle.SHAPE_CYLINDER and list(m.dimensions) == [0.3, 1.2, 0.0] and m.is_static
    assert (m.pose.position.x, m.pose.position.y, m.pose.position.z) == (1.0, 2.0, 0.5)  # bottom centre
    m = cv.shape_to_msg(Sphere((0.0, 0.0, 1.0), 0.4), "S1")
    assert m.shape == Obstacle.SHAPE_SPHERE and list(m.dimensions) == [0.4, 0.0, 0.0]
    m = cv.shape_to_msg(Cuboid((0.0, 0.0, 1.0), (0.1, 0.2, 0.3)), "B")
    assert m.shape == Obstacle.SHAPE_CUBOID and list(m.dimensions) == [0.1, 0.2, 0.3]


def _msg(**kw):
    m = cv.shape_to_msg(Cylinder((1.0, 2.0, 0.5), 0.3, 1.2), "C1")
    for k, v in kw.items():
        if k == "qz":
            m.pose.orientation.z, m.pose.orientation.w = v, math.sqrt(1 - v * v)
        elif k == "x":
            m.pose.position.x = v
        else:
            setattr(m, k, v)
    return m


@pytest.mark.parametrize("kw,words", [
    ({"shape": 7}, "Obstacle.shape: expected SHAPE_SPHERE"),
    ({"dimensions": [0.3, 0.0, 0.0]}, "Obstacle.dimensions[1]: must be > 0"),
    ({"dimensions": [math.nan, 1.0, 0.0]}, "Obstacle.dimensions[0]: must be finite"),
    ({"x": math.inf}, "Obstacle.pose.position[0]: must be finite"),
    ({"qz": 0.5}, "Obstacle.pose.orientation: shapes are axis-aligned"),
])
def test_bad_obstacle_messages_name_the_field(kw, words):
    with pytest.raises(ValueError) as err:
        cv.msg_to_shape(_msg(**kw))
    assert words in str(err.value)


def test_unsupported_shape_and_bad_velocity():
    with pytest.raises(ValueError, match="shape: expected Sphere, Cylinder or Cuboid"):
        cv.shape_to_msg(object(), "x")
    with pytest.raises(ValueError, match=r"velocity\[1\]: must be finite"):
        cv.shape_to_msg(Sphere((0.0, 0.0, 0.0), 1.0), "x", (0.0, math.nan, 0.0))


def test_message_builders():
    t = cv.cable_tensions_msg([37.0, math.nan], [True, False], (5.0, 100.0), 3_000_000_001)
    assert t.tensions_n[0] == 37.0 and math.isnan(t.tensions_n[1]) and list(t.valid) == [True, False]
    assert (t.min_n, t.max_n) == (5.0, 100.0) and (t.header.stamp.sec, t.header.stamp.nanosec) == (3, 1)
    j = cv.joint_state_msg(("a", "b", "c"), (1.0, 2.0, 3.0), (0.0, 0.1, 0.2), 0)
    assert list(j.name) == ["a", "b", "c"] and list(j.velocity) == [0.0, 0.1, 0.2]
    assert cv.joint_command_fields(j) == ([1.0, 2.0, 3.0], [0.0, 0.1, 0.2])
    o = cv.object_state_msg((0.0, 2.0, 1.0), (0.0, 0.0, 0.0), True, 0)
    assert o.header.frame_id == "world" and o.valid and o.position.y == 2.0
    a = cv.obstacle_array([("S1", Sphere((0.0, 0.0, 1.0), 0.4), (0.1, 0.0, 0.0))], False, 7)
    assert a.header.frame_id == "world" and [x.id for x in a.obstacles] == ["S1"]
    assert a.obstacles[0].stamp.nanosec == 7
