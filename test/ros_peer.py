#!/usr/bin/env python3
"""One side of a cross-process middleware check (used by test_middleware.py).

Modes (each a separate OS process):
  talker N           publish mcss_msgs/CableTensions with tensions [k, k+0.5, k+1] for k = 0, 1, ...
  listener N         print the first N CableTensions received as JSON lines, then exit 0
  server             serve mcss_msgs/SolveConfiguration: ends = object position + (k, 2k, 3k) for k=1..3
  client X Y Z       call it once and print the response as JSON
  action_server      serve mcss_msgs/PlanPath: feedback for `iterations` steps, result length = |goal - start|
  action_client I    send a goal with I iterations, print feedback count and result as JSON
Exits non-zero on timeout, so a broken middleware fails the test instead of hanging it.
"""
import json
import math
import sys
import time

import rclpy
from rclpy.action import ActionClient, ActionServer
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from geometry_msgs.msg import Point, PoseStamped
from mcss_msgs.action import PlanPath
from mcss_msgs.msg import CableTensions
from mcss_msgs.srv import SolveConfiguration

TIMEOUT_S = 20.0


def talker(node: Node, count: int) -> int:
    pub = node.create_publisher(CableTensions, "tensions", 10)
    k = 0
    deadline = time.monotonic() + TIMEOUT_S
    while rclpy.ok() and time.monotonic() < deadline:
        msg = CableTensions()
        msg.header.stamp = node.get_clock().now().to_msg()
        msg.tensions_n = [float(k), k + 0.5, k + 1.0]
        msg.valid = [True, True, True]
        msg.min_n, msg.max_n = 5.0, 100.0
        pub.publish(msg)
        k += 1
        rclpy.spin_once(node, timeout_sec=0.05)
        if k >= count and pub.get_subscription_count() == 0:
            break
    return 0


def listener(node: Node, count: int) -> int:
    got = []
    node.create_subscription(CableTensions, "tensions",
                             lambda m: got.append({"tensions_n": list(m.tensions_n), "min_n": m.min_n,
                                                   "max_n": m.max_n}), 10)
    deadline = time.monotonic() + TIMEOUT_S
    while len(got) < count and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    for item in got[:count]:
        print(json.dumps(item), flush=True)
    return 0 if len(got) >= count else 1


def server(node: Node) -> int:
    def solve(req, resp):
        p = req.object_position
        resp.robot_ends = [Point(x=p.x + k, y=p.y + 2 * k, z=p.z + 3 * k) for k in (1.0, 2.0, 3.0)]
        resp.feasible = True
        resp.tensions_n = [p.x, p.y, p.z]
        return resp

    node.create_service(SolveConfiguration, "solve_configuration", solve)
    deadline = time.monotonic() + TIMEOUT_S
    while rclpy.ok() and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    return 0


def client(node: Node, x: float, y: float, z: float) -> int:
    cli = node.create_client(SolveConfiguration, "solve_configuration")
    if not cli.wait_for_service(timeout_sec=TIMEOUT_S):
        return 1
    req = SolveConfiguration.Request()
    req.object_position = Point(x=x, y=y, z=z)
    future = cli.call_async(req)
    rclpy.spin_until_future_complete(node, future, timeout_sec=TIMEOUT_S)
    if not future.done():
        return 1
    r = future.result()
    print(json.dumps({"feasible": r.feasible, "tensions_n": list(r.tensions_n),
                      "ends": [[e.x, e.y, e.z] for e in r.robot_ends]}), flush=True)
    return 0


def action_server(node: Node) -> int:
    def execute(handle):
        g = handle.request
        for i in range(g.iterations):
            fb = PlanPath.Feedback()
            fb.iteration = i + 1
            fb.best_fitness = 100.0 / (i + 1)
            handle.publish_feedback(fb)
            time.sleep(0.02)
        handle.succeed()
        res = PlanPath.Result()
        res.length_m = math.dist((g.start.x, g.start.y, g.start.z), (g.goal.x, g.goal.y, g.goal.z))
        res.path.header.frame_id = "world"
        for p in (g.start, g.goal):
            ps = PoseStamped()
            ps.pose.position = p
            res.path.poses.append(ps)
        res.convergence = [100.0 / (i + 1) for i in range(g.iterations)]
        return res

    ActionServer(node, PlanPath, "plan_path", execute)
    deadline = time.monotonic() + TIMEOUT_S
    while rclpy.ok() and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    return 0


def action_client(node: Node, iterations: int) -> int:
    cli = ActionClient(node, PlanPath, "plan_path")
    if not cli.wait_for_server(timeout_sec=TIMEOUT_S):
        return 1
    feedback = []
    goal = PlanPath.Goal()
    goal.start = Point(x=0.0, y=2.0, z=1.0)
    goal.goal = Point(x=0.0, y=-2.0, z=3.0)
    goal.planner_id = "sdbo"
    goal.iterations = iterations
    send = cli.send_goal_async(goal, feedback_callback=lambda fb: feedback.append(fb.feedback.iteration))
    rclpy.spin_until_future_complete(node, send, timeout_sec=TIMEOUT_S)
    handle = send.result()
    if handle is None or not handle.accepted:
        return 1
    res_future = handle.get_result_async()
    rclpy.spin_until_future_complete(node, res_future, timeout_sec=TIMEOUT_S)
    if not res_future.done():
        return 1
    r = res_future.result().result
    print(json.dumps({"feedback": feedback, "length_m": r.length_m, "n_poses": len(r.path.poses),
                      "convergence_len": len(r.convergence)}), flush=True)
    return 0


def main() -> int:
    mode, args = sys.argv[1], sys.argv[2:]
    rclpy.init()
    node = Node(f"mcss_peer_{mode}")
    try:
        if mode == "talker":
            return talker(node, int(args[0]))
        if mode == "listener":
            return listener(node, int(args[0]))
        if mode == "server":
            return server(node)
        if mode == "client":
            return client(node, *map(float, args))
        if mode == "action_server":
            return action_server(node)
        if mode == "action_client":
            return action_client(node, int(args[0]))
        print(f"unknown mode {mode!r}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
