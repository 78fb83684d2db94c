"""Test harness: the whole graph on the fake rig (`mcss bringup` as a subprocess) and an rclpy client.

Everything runs in this session's private ROS_DOMAIN_ID with localhost-only discovery (root
conftest.py); the fake rig's UDP port plan gets a random free base port on 127.0.0.1.
"""
from __future__ import annotations

import contextlib
import json
import os
import random
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import List, Optional

import numpy as np
import rclpy
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor

from mcss_core.graph import UdpPorts, free_udp_base


class RunningGraph:
    """`mcss bringup` in its own process group; :meth:`stop` sends SIGINT like Ctrl-C."""

    def __init__(self, workdir: Path, extra_args: Optional[List[str]] = None, record: bool = False):
        self.extra_args = list(extra_args or [])
        self.workdir = Path(workdir)
        self.log_dir = self.workdir / "logs"
        self.truth = self.workdir / "truth.jsonl"
        self.mcap = self.workdir / "run.mcap" if record else None
        self.base = free_udp_base()
        args = [sys.executable, "-m", "mcss_control.cli", "bringup", "--udp-base-port", str(self.base),
                "--log-dir", str(self.log_dir), "--truth-log", str(self.truth)] + list(extra_args or [])
        if self.mcap is not None:
            args += ["--record", str(self.mcap)]
        self.out_path = self.workdir / "bringup.out"
        self._out = open(self.out_path, "w")
        self.proc = subprocess.Popen(args, stdout=self._out, stderr=subprocess.STDOUT, env=dict(os.environ),
                                     start_new_session=True)

    def output(self) -> str:
        return self.out_path.read_text(errors="replace")

    def wait_ready(self, timeout_s: float = 150.0) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            out = self.output()
            if "processes ready" in out:
                return
            if self.proc.poll() is not None:
                raise RuntimeError(f"mcss bringup exited ({self.proc.returncode}):\n{out}\n{self.logs_tail()}")
            time.sleep(0.2)
        raise RuntimeError(f"mcss bringup not ready after {timeout_s} s:\n{self.output()}\n{self.logs_tail()}")

    def logs_tail(self, n: int = 8) -> str:
        parts = []
        for p in sorted(self.log_dir.glob("*.log")) if self.log_dir.exists() else []:
            lines = p.read_text(errors="replace").splitlines()[-n:]
            parts.append(f"--- {p.name}\n" + "\n".join(lines))
        return "\n".join(parts)

    def stop(self, timeout_s: float = 40.0) -> int:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)
            try:
                self.proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        self._out.close()
        return self.proc.returncode

    def set_faults(self, timeout_s: float = 5.0, **faults) -> dict:
        """Switch the fake rig's faults (FaultSwitches fields; none = clear all) over its control port."""
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            s.settimeout(timeout_s)
            s.sendto(json.dumps({"faults": faults}).encode(), ("127.0.0.1", UdpPorts(self.base).fault_control()))
            return json.loads(s.recvfrom(65536)[0].decode())
        finally:
            s.close()

    def truth_rows(self) -> list:
        if not self.truth.exists():
            return []
        rows = []
        for line in self.truth.read_text().splitlines():
            if line.strip():
                rows.append(json.loads(line))
        return rows


@contextlib.contextmanager
def graph_and_client(workdir: Path, record: bool = False, extra_args: Optional[List[str]] = None):
    """A ready graph on the fake rig and a client of it; both stopped at the end."""
    g = RunningGraph(workdir, extra_args=extra_args, record=record)
    try:
        g.wait_ready()
    except Exception:
        g.stop()
        raise
    client = GraphClient()
    try:
        yield g, client
    finally:
        client.close()
        g.stop()


class GraphClient:
    """An rclpy node in the test process, spun in a background thread."""

    def __init__(self, namespace: str = "/mcss"):
        from mcss_msgs.action import MoveObject, PlanPath
        from mcss_msgs.msg import CableTensions, SystemStatus
        from mcss_msgs.srv import SolveConfiguration

        from mcss_ros import conversions as cv

        self.cv = cv
        self.MoveObject, self.PlanPath, self.SolveConfiguration = MoveObject, PlanPath, SolveConfiguration
        if not rclpy.ok():
            rclpy.init()
        self.node = rclpy.create_node("mcss_test_client", namespace=namespace)
        self.tensions: list = []
        self.status = None
        self.status_log: list = []  # (arrival time.monotonic(), state_name, active_faults)
        self.last_feedback: list = []
        self.diagnostics: list = []  # (arrival, check name, level as int)
        self.diag_values: dict = {}  # check name -> its latest key/values
        from diagnostic_msgs.msg import DiagnosticArray
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, cv.qos("/diagnostics"))
        self.node.create_subscription(CableTensions, "tensions",
                                      lambda m: self.tensions.append((time.monotonic(), list(m.tensions_n), list(m.valid))),
                                      cv.qos("tensions"))
        self.node.create_subscription(SystemStatus, "system_status", self._on_status, cv.qos("system_status"))
        self.move = ActionClient(self.node, MoveObject, "move_object")
        self.plan = ActionClient(self.node, PlanPath, "plan_path")
        self.solve_client = self.node.create_client(SolveConfiguration, "solve_configuration")
        # one executor thread, and every action request sent from it (:meth:`in_executor`): rclpy's
        # ActionClient registers a request after sending it, unlocked, so a response taken by another
        # thread in between is dropped ("Ignoring unexpected goal response"); under load a goal then
        # waited 20 s for an acceptance that had come
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self.executor.spin, daemon=True)
        self._thread.start()

    def _on_diag(self, m) -> None:
        now = time.monotonic()
        for st in m.status:
            lvl = st.level if isinstance(st.level, int) else int.from_bytes(st.level, "little")
            self.diagnostics.append((now, st.name, lvl))
            self.diag_values[st.name] = {kv.key: kv.value for kv in st.values}

    def _on_status(self, m) -> None:
        self.status = m
        self.status_log.append((time.monotonic(), m.state_name, list(m.active_faults)))

    def trigger(self, name: str, timeout_s: float = 10.0):
        from std_srvs.srv import Trigger

        client = self.node.create_client(Trigger, name)
        assert client.wait_for_service(timeout_sec=timeout_s), f"service {name} not found"
        return self._wait(client.call_async(Trigger.Request()), timeout_s)

    def in_executor(self, fn, timeout_s: float = 20.0):
        """``fn()`` run in the executor's thread (for the action requests, see __init__); its result."""
        return self._wait(self.executor.create_task(fn), timeout_s)

    def send_goal(self, client, goal, timeout_s: float = 20.0, **kw):
        """The goal handle of ``goal`` sent on action ``client`` (race-free, see __init__)."""
        return self._wait(self.in_executor(lambda: client.send_goal_async(goal, **kw)), timeout_s)

    def result_of(self, handle, timeout_s: float):
        return self._wait(self.in_executor(handle.get_result_async), timeout_s).result

    def cancel(self, handle) -> None:
        self.in_executor(handle.cancel_goal_async)

    @staticmethod
    def _wait(fut, timeout_s: float):
        deadline = time.monotonic() + timeout_s
        while not fut.done():
            if time.monotonic() > deadline:
                raise TimeoutError(f"no answer after {timeout_s} s")
            time.sleep(0.02)
        return fut.result()

    def move_object(self, goal, planner: str = "", cancel_after_s: Optional[float] = None, timeout_s: float = 240.0):
        assert self.move.wait_for_server(timeout_sec=20.0), "move_object server not found"
        g = self.MoveObject.Goal()
        g.goal = self.cv.point(goal)
        g.planner_id = planner
        feedback = []
        self.last_feedback = feedback  # filled while the goal runs (another thread may watch it)
        handle = self.send_goal(self.move, g, feedback_callback=lambda f: feedback.append(f.feedback))
        assert handle.accepted
        t0 = time.monotonic()
        fut = self.in_executor(handle.get_result_async)
        if cancel_after_s is not None:  # seconds after the motion started (first "executing" feedback)
            t_exec = None
            while not fut.done() and (t_exec is None or time.monotonic() - t_exec < cancel_after_s):
                if t_exec is None and any(f.phase == "executing" for f in feedback):
                    t_exec = time.monotonic()
                if time.monotonic() - t0 > timeout_s:
                    raise TimeoutError("the motion never started")
                time.sleep(0.05)
            self.cancel(handle)
        return self._wait(fut, timeout_s).result, feedback

    def plan_path(self, start, goal, planner: str = "sdbo", seed: int = 1, execute: bool = False, timeout_s: float = 120.0):
        assert self.plan.wait_for_server(timeout_sec=20.0), "plan_path server not found"
        g = self.PlanPath.Goal()
        g.start, g.goal, g.planner_id, g.seed, g.execute = self.cv.point(start), self.cv.point(goal), planner, seed, execute
        handle = self.send_goal(self.plan, g)
        assert handle.accepted
        return self.result_of(handle, timeout_s)

    def solve(self, position, acceleration=(0.0, 0.0, 0.0)):
        assert self.solve_client.wait_for_service(timeout_sec=20.0), "solve_configuration not found"
        req = self.SolveConfiguration.Request()
        req.object_position = self.cv.point(position)
        req.object_acceleration = self.cv.vector(acceleration)
        return self._wait(self.solve_client.call_async(req), 30.0)

    def close(self) -> None:
        if self.node is None:
            return
        self.executor.shutdown()
        self._thread.join(timeout=5.0)  # spin() has returned before the node and the context go
        self.node.destroy_node()
        self.node = None
        rclpy.try_shutdown()


def goal_in_motion(client, goal, seconds_in: float = 3.0, what: str = "the injection"):
    """Send a MoveObject goal from a thread and return (thread, result box) once the motion has run
    ``seconds_in`` s (pytest.fail if the goal ends before); the result lands in ``box["r"]``."""
    import pytest

    box: dict = {}
    th = threading.Thread(target=lambda: box.__setitem__("r", client.move_object(goal, timeout_s=240)[0]))
    th.start()
    deadline = time.monotonic() + 120
    while not any(f.phase == "executing" for f in client.last_feedback) and time.monotonic() < deadline:
        if not th.is_alive():
            pytest.fail(f"the goal ended before it moved: {box['r'].error_msg}")
        time.sleep(0.1)
    time.sleep(seconds_in)
    assert th.is_alive(), f"the goal ended before {what}: {box['r'].error_msg}"
    return th, box


def stop_and_check_the_emulator(g, client) -> dict:
    """Stop the graph and check the fake rig's own account of the whole run: no card received a command
    outside the joint limits, every card accepted commands, no physical tension left [T_min, T_max].
    Returns the final statistics."""
    client.close()
    assert g.stop() == 0, g.output()
    final = [r for r in g.truth_rows() if r.get("event") == "final"]
    assert final, "the fake rig wrote no final statistics"
    stats = final[-1]
    for card in stats["cards"]:
        assert card["out_of_limit_commands"] == 0, card
        assert card["commands_accepted"] > 0, card
    print(f"\nfake rig over the run: tensions {stats['tension_min_n']:.1f}..{stats['tension_max_n']:.1f} N, "
          f"out-of-limit commands {[c['out_of_limit_commands'] for c in stats['cards']]}, "
          f"rejected frames {[c['rejected'] for c in stats['cards']]}")
    assert stats["tension_left_limits"] is False, (stats["tension_min_n"], stats["tension_max_n"])
    return stats


def assert_recovered_goal(g, res, goal_m, tolerance_m: float = 0.05) -> None:
    """The goal after a fault's reset: the recovered graph ran it to the goal. NONE, or on the MuJoCo
    plant the mission's settle TIMEOUT with the payload (fake rig's truth) within the goal tolerance:
    the payload still swinging there is the motion's (issue 17; test_system_physics has it as a strict
    xfail), not the recovery's. Any other outcome fails."""
    from mcss_core.errors import ErrorCode

    if res.error_code == int(ErrorCode.NONE):
        return
    states = [r for r in g.truth_rows() if r.get("kind") == "state"]
    where = np.array(states[-1]["object_m"]) if states else None
    swinging = res.error_code == int(ErrorCode.TIMEOUT) and "did not settle" in res.error_msg \
        and g.truth_rows()[0].get("plant") == "mujoco"
    assert swinging and where is not None and np.linalg.norm(where - np.asarray(goal_m)) <= tolerance_m + 0.01, \
        f"{ErrorCode(res.error_code).name}: {res.error_msg}; payload at {where}"
    print(f"\nrecovered goal reached but the payload did not settle (issue 17): {res.error_msg}")
