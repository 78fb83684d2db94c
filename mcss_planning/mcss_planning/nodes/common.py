"""What every MCSS rclpy node shares: parameter declaration with ranges, the scenario/rig parameters,
startup errors as one readable line, and the Jazzy main() (architecture §6)."""
from __future__ import annotations

import math
import sys
from typing import Callable, Optional

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.node import Node

from mcss_core.config import ConfigError, load_rig, load_scenario

__all__ = ["StartupError", "declare", "declare_specs", "load_world", "run_node"]


class StartupError(Exception):
    """A node cannot start (bad parameter or file); the message names the parameter."""


def declare(node: Node, name: str, default, description: str, lo: Optional[float] = None,
            hi: Optional[float] = None):
    """Declare a parameter with a descriptor (and a range for numbers); return its value, checked."""
    d = ParameterDescriptor(description=description)
    if isinstance(default, bool):
        pass
    elif isinstance(default, int) and (lo is not None or hi is not None):
        d.integer_range = [IntegerRange(from_value=int(lo if lo is not None else -2 ** 31),
                                        to_value=int(hi if hi is not None else 2 ** 31 - 1), step=1)]
    elif isinstance(default, float) and (lo is not None or hi is not None):
        d.floating_point_range = [FloatingPointRange(from_value=float(lo if lo is not None else -1e300),
                                                     to_value=float(hi if hi is not None else 1e300), step=0.0)]
    try:
        value = node.declare_parameter(name, default, d).value
    except Exception as exc:  # rclpy raises InvalidParameterValueException / type errors
        raise StartupError(f"parameter {name}: {exc}") from None
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if isinstance(default, (int, float)) and not isinstance(default, bool):
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
            raise StartupError(f"parameter {name}: expected a finite number, got {value!r}")
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise StartupError(f"parameter {name}: {value!r} outside [{lo}, {hi}]")
    return value


def declare_specs(node: Node, specs) -> dict:
    """Declare every parameter of ``specs`` (a sequence of :class:`mcss_core.params.ParamSpec`, the one
    definition of each) with its description and range; return {name: checked value}."""
    from mcss_core.params import ParameterError, specs_by_name

    out = {}
    for name, spec in specs_by_name(specs).items():
        value = declare(node, name, spec.default, spec.description, spec.min_value, spec.max_value)
        try:
            out[name] = spec.check(value)
        except ParameterError as exc:
            raise StartupError(str(exc)) from None
    return out


def load_world(node: Node, values: Optional[dict] = None):
    """The scenario of the `scenario` parameter, with the rig of `rig` if set (else the scenario's).
    ``values``: the node's declared parameters (:func:`declare_specs`); without them both are declared here."""
    import dataclasses

    if values is None:
        from mcss_core.params import WORLD_PARAMS

        values = declare_specs(node, WORLD_PARAMS)
    name, rig_name = values["scenario"], values["rig"]
    try:
        scenario = load_scenario(name)
        if rig_name:
            rig = load_rig(rig_name)
            scenario = dataclasses.replace(scenario, rig=rig, rig_ref=rig_name)
    except (ConfigError, ValueError, OSError) as exc:
        raise StartupError(f"parameter scenario/rig: {exc}") from None
    return scenario


def run_node(factory: Callable[[], Node], doc: str, args=None, multithreaded: bool = False) -> int:
    """Jazzy main(): --help prints the node's docstring; startup errors exit 2 with one line.

    SIGINT/SIGTERM are handled by :class:`mcss_core.process.StopRequest`, not by rclpy's handler: the
    executor spins in 0.1 s slices until a stop is asked, then the node's ``close()`` (if it has one)
    runs before the executor, the node and the context go (see that module for why)."""
    from mcss_core.process import StopRequest
    from rclpy.signals import SignalHandlerOptions

    argv = sys.argv[1:] if args is None else list(args)
    ros_part = argv[argv.index("--ros-args"):] if "--ros-args" in argv else []
    if any(a in ("-h", "--help") for a in argv[:len(argv) - len(ros_part)]):
        exe = sys.argv[0].split("/")[-1]
        print(f"usage: {exe} [--ros-args -r __ns:=/mcss --params-file mcss.yaml -p NAME:=VALUE ...]\n")
        print(doc.strip())
        return 0
    stop = StopRequest.install()
    rclpy.init(args=[sys.argv[0]] + argv, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    executor = None
    try:
        node = factory()
        executor = MultiThreadedExecutor(num_threads=4) if multithreaded else SingleThreadedExecutor()
        executor.add_node(node)
        while not stop.requested:
            executor.spin_once(timeout_sec=0.1)
    except StartupError as exc:
        print(f"{sys.argv[0].split('/')[-1]}: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None and hasattr(node, "close"):
            node.close()
        if executor is not None:
            executor.shutdown(timeout_sec=2.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def guarded(fn):
    """Decorator for node callbacks: an exception is logged (with the callback's name) and counted in
    ``node.callback_errors``; it never escapes into the executor, so one bad message cannot kill the node."""
    import functools

    @functools.wraps(fn)
    def wrapper(self, *args, **kwargs):
        try:
            return fn(self, *args, **kwargs)
        except Exception as exc:  # noqa: BLE001 - the point is to keep serving
            self.callback_errors = getattr(self, "callback_errors", 0) + 1
            self.get_logger().error(f"{fn.__name__}: {type(exc).__name__}: {exc}", throttle_duration_sec=1.0)
            return None
    return wrapper
