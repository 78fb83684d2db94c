"""What the mcss_drivers nodes share beyond :mod:`mcss_ros.node` (the framework every node uses): the
parameters of :data:`mcss_drivers.driver_core.NODE_PARAMS`, the UDP endpoints and their receive
threads, the health reports, and a clean close. Each node waits on its UDP socket in a
:class:`mcss_ros.node.UdpReceiver` thread and publishes from there; periodic publications run in a
:class:`mcss_ros.node.Ticker` thread; the executor keeps the subscriptions and the slow timers
(heartbeat, reports). State shared between the threads is guarded by the node's lock.
"""
from __future__ import annotations

import re
import threading
import time
from typing import Callable, List, Optional, Tuple

from mcss_drivers.driver_core import NODE_PARAMS, DriverConfigError, check_params, format_help, load_graph_scenario
from mcss_ros.node import Ticker, UdpReceiver, declare_specs, run_node

__all__ = ["run_driver", "check_namespace", "DriverNodeBase"]


def run_driver(node_name: str, factory: Callable, args: Optional[List[str]] = None) -> int:
    """main() of a driver node (:func:`mcss_ros.node.run_node` with the driver's parameter table)."""
    return run_node(node_name, factory, NODE_PARAMS[node_name], format_help(node_name), args)


def check_namespace(namespace: str, robot_index: int) -> None:
    """A namespace ending in ``robot_<j>`` must name this driver's robot (a mismatch would drive the
    wrong arm)."""
    m = re.search(r"/robot_(\d+)$", namespace)
    if m and int(m.group(1)) != robot_index:
        raise DriverConfigError(f"parameter robot_index: {robot_index} does not match the namespace {namespace}")


class DriverNodeBase:
    """Mixin for the driver nodes (used with rclpy ``Node``): declared parameters in ``self.params``,
    the scenario in ``self.scenario``, the port plan in ``self.ports``; endpoints and threads stopped
    by :meth:`close`."""

    NODE_NAME = ""

    def setup_common(self, mux=None) -> None:
        from mcss_core.graph import UdpPorts

        self._mux = mux
        self.params = check_params(self.NODE_NAME, declare_specs(self, NODE_PARAMS[self.NODE_NAME]))
        self.scenario = load_graph_scenario(self.params["scenario"], self.params["rig"])
        self.rig = self.scenario.rig
        self.ports = UdpPorts(self.params["udp_base_port"])
        self._endpoints = []
        self._threads = []
        self.lock = threading.Lock()

    def setup_robot(self) -> int:
        """The checked robot index of a per-robot driver (1..n, matching a ``robot_<k>`` namespace)."""
        from mcss_drivers.driver_core import check_robot_index

        k = check_robot_index(self.params["robot_index"], self.rig.n_robots)
        check_namespace(self.get_namespace(), k)
        self.robot_index = k
        return k

    def announce(self, text: str) -> None:
        """Log the start-up lines, the last one ``ready: <text>`` (after every check passed, so that a bad
        parameter ends the process with exactly one line on stderr; ``mcss bringup`` waits for
        ``ready`` in every process's log)."""
        self.get_logger().info(f"ready: {text}")

    def start_health_reports(self, device: str, core, rate_param: str) -> None:
        """Once a second (executor timer): warn when ``device`` has been silent for longer than its
        stream's freshness window (:func:`mcss_core.freshness.stale_after_s` of the rate parameter
        ``rate_param``; once per silence), and every 5 s the rejected-frame counts if they grew."""
        from mcss_core.freshness import stale_after_s

        self._health = {"device": device, "core": core, "warned": False, "next_s": time.monotonic() + 5.0,
                        "reported": 0, "window_s": stale_after_s(self.params[rate_param], rate_param)}
        self.create_timer(1.0, self._report_health)

    def _report_health(self) -> None:
        h = self._health
        now = time.monotonic()
        with self.lock:
            silent = h["core"].silent_for(now)
            rejected = dict(h["core"].frames.rejected)
        stale = h["window_s"]
        if silent is not None and silent > stale:
            if not h["warned"]:
                self.get_logger().warning(f"no frame from {h['device']} for {silent:.2f} s (window {stale:.2f} s)")
                h["warned"] = True
        else:
            h["warned"] = False
        if now >= h["next_s"]:
            h["next_s"] = now + 5.0
            total = sum(rejected.values())
            if total != h["reported"]:
                h["reported"] = total
                self.get_logger().warning(f"rejected frames from {h['device']} so far: {rejected}")

    def _thread_error(self, exc: BaseException) -> None:
        try:
            self.get_logger().error(f"{type(exc).__name__}: {exc}", throttle_duration_sec=2.0)
        except Exception:  # noqa: BLE001 - the context may be shutting down
            pass

    def receive_on(self, endpoint, handler, housekeeping=None) -> None:
        """Serve ``endpoint`` (with the node's periodic ``housekeeping``): in the process's shared
        :class:`UdpMux` when the node was built with one (the drivers container), else in a
        :class:`UdpReceiver` thread of its own."""
        if self._mux is not None:
            self._mux.add(endpoint, handler, housekeeping)
            return
        self._threads.append(UdpReceiver(endpoint, handler, name=f"{self.NODE_NAME}-udp",
                                         on_error=self._thread_error, housekeeping=housekeeping).start())

    def every(self, period_s: float, tick) -> None:
        """Start a :class:`Ticker`."""
        self._threads.append(Ticker(period_s, tick, name=f"{self.NODE_NAME}-tick", on_error=self._thread_error).start())

    def bind(self, port: int, peer: Optional[Tuple[str, int]] = None):
        from mcss_drivers.transport import TransportError, UdpEndpoint

        try:
            ep = UdpEndpoint(("127.0.0.1", port), peer)
        except OSError as exc:
            raise DriverConfigError(f"parameter udp_base_port: cannot bind 127.0.0.1:{port}: "
                                    f"{exc.strerror or exc}") from None
        except TransportError as exc:
            raise DriverConfigError(f"parameter device_host: {exc}") from None
        self._endpoints.append(ep)
        return ep

    def close(self) -> None:
        """Stop the threads (the shared UdpMux too: the first node of a container to close stops it, so
        no endpoint is closed under its select), then close the sockets (called before destroy_node)."""
        if getattr(self, "_mux", None) is not None:
            self._mux.stop()
        for t in getattr(self, "_threads", []):
            t.stop()
        for ep in getattr(self, "_endpoints", []):
            ep.close()
