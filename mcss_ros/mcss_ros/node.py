"""What every MCSS rclpy node shares (architecture §6): parameters declared from their one definition,
start-up errors as one readable line, callback guards, the Jazzy main() with a clean stop, and the
threads that keep a node cheap.

Parameters. Each node has one table of :class:`mcss_core.params.ParamSpec` (its package's
``node_params`` module, or ``mcss_drivers.driver_core.NODE_PARAMS``); :func:`declare_specs` declares
every entry with its description and range (read-only: a node reads its parameters at start) and
returns the checked values. Two rcl quirks are straightened out for every node the same way
(:func:`run_node` computes the overrides before the node exists):

* rcl applies a params-file section keyed by a bare node name (``supervisor:``) only to a node in the
  root namespace, so in ``/mcss`` such a section would be silently ignored. Here a bare section of the
  node's name is applied on top of ``/**`` (``mcss_core.graph.node_params`` reads files the same way).
  Sections keyed ``/**/<name>`` or ``/<ns>/<name>`` are applied by rcl as usual.
* rcl files ``-p name:=value`` under ``/**``, so a node-specific section would beat it. Here a ``-p``
  on the command line always wins (its value read as YAML, as rcl reads it).

CPU. An rclpy executor wake-up (timer or subscription) costs about 1 ms of Python here, so a socket
polled by a timer would cost a node several per cent of a core before any work: a node waits on its
socket in a :class:`UdpReceiver` thread (``select``; it wakes only when a datagram arrives) and
publishes from there (rclpy publishers are thread-safe); periodic work at tens of Hz runs in a
:class:`Ticker` thread.

Stopping. SIGINT/SIGTERM are handled by :class:`mcss_core.process.StopRequest`, not by rclpy's
handler: the executor spins in 0.1 s slices until a stop is asked, then the node's ``close()`` stops its
threads, then the executor, the node and the context go (a publish from a thread raced rclpy's own
shutdown and crashed a driver with SIGSEGV).
"""
from __future__ import annotations

import functools
import select
import socket
import sys
import threading
import time
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

from mcss_core.graph import ParamsError, load_params
from mcss_core.params import ParameterError, ParamSpec, load_graph_scenario, specs_by_name

__all__ = ["StartupError", "declare_specs", "load_world", "run_node", "guarded", "wants_help",
           "params_file_defaults", "overrides_from", "help_text", "UdpReceiver", "Ticker"]


class StartupError(ParameterError):
    """A node cannot start (bad parameter or file); the message names the parameter."""


# --------------------------------------------------------------------------------------------------
# command line and parameters
def _ros_args(argv: Sequence[str]) -> List[str]:
    out: List[str] = []
    inside = False
    for tok in argv:
        if tok == "--ros-args":
            inside = True
            continue
        if tok == "--":
            inside = False
            continue
        if inside:
            out.append(tok)
    return out


def wants_help(argv: Sequence[str]) -> bool:
    """``--help`` / ``-h`` among the non-ROS arguments (``argv`` with the program name first)."""
    ros = set()
    toks = list(argv[1:])
    inside = False
    for i, tok in enumerate(toks):
        if tok == "--ros-args":
            inside = True
        elif tok == "--":
            inside = False
        elif inside:
            ros.add(i)
    return any(tok in ("--help", "-h") and i not in ros for i, tok in enumerate(toks))


def params_file_defaults(argv: Sequence[str], node_name: str) -> Tuple[Dict[str, Any], Dict[str, Any], List[str]]:
    """(values of the bare ``<node_name>:`` sections of every ``--params-file``, the ``-p`` values of the
    command line, the files read). Raises :class:`StartupError` for an unreadable file."""
    import yaml

    ros = _ros_args(argv)
    files: List[str] = []
    cli: Dict[str, Any] = {}
    for i, tok in enumerate(ros):
        nxt = ros[i + 1] if i + 1 < len(ros) else None
        if tok == "--params-file" and nxt is not None:
            files.append(nxt)
        elif tok in ("-p", "--param") and nxt is not None and ":=" in nxt:
            name, text = nxt.split(":=", 1)
            try:
                cli[name] = yaml.safe_load(text)
            except yaml.YAMLError:
                cli[name] = text
    values: Dict[str, Any] = {}
    for f in files:
        try:
            params = load_params(f)
        except ParamsError as exc:
            raise StartupError(f"--params-file: {exc}") from None
        values.update(params.get(node_name, {}))
    return values, cli, files


def overrides_from(specs: Sequence[ParamSpec], bare_values: Dict[str, Any], cli_values: Dict[str, Any]):
    """rclpy ``Parameter`` overrides (they beat every rcl override): the bare-section values, then the
    ``-p`` values on top. Values are checked (:class:`ParameterError` naming the parameter)."""
    from rclpy.parameter import Parameter

    by_name = specs_by_name(specs)
    merged = {**bare_values, **cli_values}
    out = []
    for name, value in merged.items():
        if name not in by_name:
            continue
        if value is None and by_name[name].kind == "string":  # `-p rig:=` (empty YAML scalar)
            value = ""
        out.append(Parameter(name, value=by_name[name].check(value)))
    return out


def declare_specs(node, specs: Sequence[ParamSpec]) -> Dict[str, Any]:
    """Declare every parameter of ``specs`` on ``node`` (descriptor with description and range,
    read-only) and return {name: checked value}. Raises :class:`ParameterError` naming the parameter."""
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
    from rclpy.exceptions import ParameterException

    out: Dict[str, Any] = {}
    for name, spec in specs_by_name(specs).items():
        desc = ParameterDescriptor(name=name, description=spec.description, read_only=True)
        if spec.kind == "float" and (spec.min_value is not None or spec.max_value is not None):
            desc.floating_point_range = [FloatingPointRange(
                from_value=float(-1e300 if spec.min_value is None else spec.min_value),
                to_value=float(1e300 if spec.max_value is None else spec.max_value), step=0.0)]
        elif spec.kind == "int" and (spec.min_value is not None or spec.max_value is not None):
            desc.integer_range = [IntegerRange(
                from_value=int(-2 ** 31 if spec.min_value is None else spec.min_value),
                to_value=int(2 ** 31 - 1 if spec.max_value is None else spec.max_value), step=1)]
        try:
            param = node.declare_parameter(name, spec.default, desc)
        except ParameterException as exc:
            raise StartupError(f"parameter {name}: {exc}") from None
        except Exception as exc:  # rclpy's type errors for a value of another type
            raise StartupError(f"parameter {name}: {exc}") from None
        out[name] = spec.check(param.value)
    return out


def load_world(values: Dict[str, Any]):
    """The scenario of the ``scenario`` parameter with the rig of ``rig`` (if set), from declared values."""
    return load_graph_scenario(values["scenario"], values["rig"])


def help_text(node_name: str, summary: str, specs: Sequence[ParamSpec], usage_extra: str = "") -> str:
    """The ``--help`` text of a node executable: usage, what it does, every parameter."""
    lines = [f"usage: {node_name} [--help] --ros-args -r __ns:=/mcss --params-file <mcss.yaml>{usage_extra} "
             "[-p NAME:=VALUE ...]", "", summary.strip(), "",
             "parameters (ROS parameters; the params file's /** and its section, then -p overrides):"]
    lines += [s.help_line() for s in specs]
    lines += ["", "A bad parameter or file ends the process at start with one line on stderr and exit code 2."]
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------------
# main()
def run_node(node_name: str, factory: Callable[..., Any], specs: Sequence[ParamSpec], help_: str,
             args: Optional[List[str]] = None, multithreaded: bool = False) -> int:
    """main() of a node: ``--help`` (no rclpy needed), then rclpy.init, ``factory(overrides)`` (the
    overrides of the module docstring), spin until SIGINT/SIGTERM, clean stop. A
    :class:`ParameterError` at start is printed as one line on stderr and returns 2."""
    argv = list(sys.argv if args is None else [sys.argv[0]] + list(args))
    if wants_help(argv):
        print(help_)
        return 0
    try:
        bare, cli, _files = params_file_defaults(argv, node_name)
        overrides = overrides_from(specs, bare, cli)
    except ParameterError as exc:
        print(f"{node_name}: {exc}", file=sys.stderr, flush=True)
        return 2

    import rclpy
    from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from mcss_core.process import StopRequest

    stop = StopRequest.install()
    try:
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # rcl refuses the arguments (e.g. a malformed --ros-args tail)
        print(f"{node_name}: cannot start: {str(exc).splitlines()[0]}", file=sys.stderr, flush=True)
        return 2
    node = None
    executor = None
    try:
        try:
            node = factory(overrides)
        except ParameterError as exc:
            print(f"{node_name}: {exc}", file=sys.stderr, flush=True)
            return 2
        executor = MultiThreadedExecutor(num_threads=4) if multithreaded else SingleThreadedExecutor()
        executor.add_node(node)
        try:
            while not stop.requested:
                executor.spin_once(timeout_sec=0.1)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        return 0
    finally:
        if node is not None:
            try:
                if hasattr(node, "close"):
                    node.close()
            finally:
                if executor is not None:
                    executor.shutdown(timeout_sec=2.0)
                node.destroy_node()
        rclpy.try_shutdown()


def guarded(fn):
    """Decorator for node callbacks: an exception is logged (with the callback's name) and counted in
    ``node.callback_errors``; it never escapes into the executor, so one bad message cannot kill the node."""

    @functools.wraps(fn)
    def wrapper(self, *args, **kwargs):
        try:
            return fn(self, *args, **kwargs)
        except Exception as exc:  # noqa: BLE001 - the point is to keep serving
            self.callback_errors = getattr(self, "callback_errors", 0) + 1
            self.get_logger().error(f"{fn.__name__}: {type(exc).__name__}: {exc}", throttle_duration_sec=1.0)
            return None
    return wrapper


# --------------------------------------------------------------------------------------------------
# threads
class UdpReceiver:
    """A daemon thread that waits for datagrams on ``endpoint`` and calls ``handler(datagrams,
    monotonic_now_s)`` with each batch (at most ``batch`` at once). ``stop()`` wakes it at once (a
    socket pair) and joins it. An exception in the handler is passed to ``on_error`` and the thread
    goes on (a node never dies on bad input)."""

    def __init__(self, endpoint, handler: Callable, *, name: str, on_error: Callable[[BaseException], None],
                 batch: int = 64):
        self._ep = endpoint
        self._handler = handler
        self._on_error = on_error
        self._batch = batch
        self._wake_r, self._wake_w = socket.socketpair()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)

    def start(self) -> "UdpReceiver":
        self._thread.start()
        return self

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                ready, _, _ = select.select([self._ep, self._wake_r], [], [], 1.0)
            except (OSError, ValueError):  # the endpoint was closed under us
                return
            if self._stop.is_set():
                return
            if self._ep in ready:
                try:
                    got = self._ep.recv_many(self._batch)
                    if got:
                        self._handler(got, time.monotonic())
                except Exception as exc:  # noqa: BLE001 - logged, never fatal
                    if self._stop.is_set():
                        return
                    self._on_error(exc)

    def stop(self) -> None:
        self._stop.set()
        try:
            self._wake_w.send(b"x")
        except OSError:
            pass
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout=2.0)
        self._wake_r.close()
        self._wake_w.close()


class Ticker:
    """A daemon thread calling ``tick()`` every ``period_s`` (monotonic schedule, missed ticks skipped);
    cheaper than an rclpy timer at tens of Hz. Exceptions go to ``on_error``."""

    def __init__(self, period_s: float, tick: Callable[[], None], *, name: str,
                 on_error: Callable[[BaseException], None]):
        self._period = float(period_s)
        self._tick = tick
        self._on_error = on_error
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)

    def start(self) -> "Ticker":
        self._thread.start()
        return self

    def _run(self) -> None:
        nxt = time.monotonic() + self._period
        while not self._stop.wait(max(0.0, nxt - time.monotonic())):
            try:
                self._tick()
            except Exception as exc:  # noqa: BLE001
                if self._stop.is_set():
                    return
                self._on_error(exc)
            nxt += self._period
            now = time.monotonic()
            if nxt <= now:
                nxt = now + self._period

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout=2.0)
