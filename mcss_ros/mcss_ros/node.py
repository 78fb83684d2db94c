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

CPU. An rclpy executor wake-up (timer or subscription) costs about 1 ms of Python here (a process
wake-up on this VM alone about 100 us, a thread hand-off 230 us), so a socket polled by a timer would
cost a node several per cent of a core before any work: a node waits on its socket in a
:class:`UdpReceiver` thread (``select``; it wakes only when a datagram arrives; several sockets of one
process share a :class:`UdpMux`), publishes from there (rclpy publishers are thread-safe) and does its
periodic work there too (``housekeeping``); periodic work at tens of Hz runs in a :class:`Ticker`
thread, paused while there is nothing to do; streams needed only at a tick are
:class:`mcss_ros.inbox.Inbox` es; heavy solves run below everything else (:func:`lower_priority`,
:class:`BackgroundWorker`).

Stopping. SIGINT/SIGTERM are handled by :class:`mcss_core.process.StopRequest`, not by rclpy's
handler: the executor spins in slices of SPIN_SLICE_S (1 s: each empty slice is a wake-up, 10 a second
cost 0.1-0.2 % of a core per process here) until a stop is asked, then the node's ``close()`` stops its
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
           "params_file_defaults", "overrides_from", "help_text", "UdpReceiver", "UdpMux", "Ticker", "BACKGROUND_NICE",
           "lower_priority", "BackgroundWorker"]


SPIN_SLICE_S = 1.0  # s; the longest a stop request waits for the executor (see "Stopping" above)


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
    nodes: List[Any] = []
    executor = None
    try:
        try:
            made = factory(overrides)  # one node, or a list of them sharing this process's executor
            nodes = list(made) if isinstance(made, (list, tuple)) else [made]
        except ParameterError as exc:
            print(f"{node_name}: {exc}", file=sys.stderr, flush=True)
            return 2
        executor = MultiThreadedExecutor(num_threads=4) if multithreaded else SingleThreadedExecutor()
        for node in nodes:
            executor.add_node(node)
        try:
            while not stop.requested:
                executor.spin_once(timeout_sec=SPIN_SLICE_S)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        return 0
    finally:
        try:
            for node in nodes:
                if hasattr(node, "close"):
                    node.close()
        finally:
            if executor is not None:
                executor.shutdown(timeout_sec=2.0)
            for node in nodes:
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
    goes on (a node never dies on bad input).

    ``housekeeping(monotonic_now_s) -> next_s``, if given, is the node's periodic work (heartbeats, link
    reports, a fallback publication when the device is silent): it is called after every batch and
    whenever the wait reaches the time it returned last, so while the device streams it runs in the
    wake-ups the datagrams cause anyway (one wake-up costs about 100 us here, a thread hand-off 230 us)
    and only a silent device makes the thread wake for it alone."""

    def __init__(self, endpoint, handler: Callable, *, name: str, on_error: Callable[[BaseException], None],
                 batch: int = 64, housekeeping: Optional[Callable[[float], float]] = None):
        self._ep = endpoint
        self._handler = handler
        self._housekeeping = housekeeping
        self._on_error = on_error
        self._batch = batch
        self._wake_r, self._wake_w = socket.socketpair()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)

    def start(self) -> "UdpReceiver":
        self._thread.start()
        return self

    def _run(self) -> None:
        next_s = time.monotonic() if self._housekeeping is not None else None
        while not self._stop.is_set():
            timeout = 1.0 if next_s is None else min(1.0, max(0.0, next_s - time.monotonic()))
            try:
                ready, _, _ = select.select([self._ep, self._wake_r], [], [], timeout)
            except (OSError, ValueError):  # the endpoint was closed under us
                return
            if self._stop.is_set():
                return
            try:
                if self._ep in ready:
                    got = self._ep.recv_many(self._batch)
                    if got:
                        self._handler(got, time.monotonic())
                if next_s is not None:
                    now = time.monotonic()
                    next_s = float(self._housekeeping(now))
            except Exception as exc:  # noqa: BLE001 - logged, never fatal
                if self._stop.is_set():
                    return
                self._on_error(exc)
                if next_s is not None:
                    next_s = time.monotonic() + 0.1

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


class UdpMux:
    """One daemon thread serving several UDP endpoints (the drivers of one process, see
    ``mcss_drivers.nodes.container``): one ``select`` over all of them, each ready endpoint's batch to its
    handler, each endpoint's housekeeping when due (as :class:`UdpReceiver`, whose contract it keeps). The
    fake rig (like a rig's devices on one clock) sends the frames that fall due together in one burst, so
    one wake-up here serves several devices where a thread per device would wake once each."""

    def __init__(self, *, name: str, on_error: Callable[[BaseException], None], batch: int = 64):
        self._entries: List[list] = []  # [endpoint, handler, housekeeping, next_s]
        self._on_error = on_error
        self._batch = batch
        self._lock = threading.Lock()
        self._wake_r, self._wake_w = socket.socketpair()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._started = False

    def add(self, endpoint, handler: Callable, housekeeping: Optional[Callable[[float], float]] = None) -> None:
        with self._lock:
            self._entries.append([endpoint, handler, housekeeping, time.monotonic() if housekeeping else None])
        self._poke()
        if not self._started:
            self._started = True
            self._thread.start()

    def _poke(self) -> None:
        try:
            self._wake_w.send(b"x")
        except OSError:
            pass

    def _run(self) -> None:
        while not self._stop.is_set():
            with self._lock:
                entries = list(self._entries)
            due = [e[3] for e in entries if e[3] is not None]
            timeout = 1.0 if not due else min(1.0, max(0.0, min(due) - time.monotonic()))
            try:
                ready, _, _ = select.select([e[0] for e in entries] + [self._wake_r], [], [], timeout)
            except (OSError, ValueError):  # an endpoint was closed under us
                return
            if self._stop.is_set():
                return
            if self._wake_r in ready:
                try:
                    self._wake_r.recv(64)
                except OSError:
                    pass
            now = time.monotonic()
            for e in entries:
                try:
                    if e[0] in ready:
                        got = e[0].recv_many(self._batch)
                        if got:
                            e[1](got, now)
                    if e[2] is not None and (e[0] in ready or time.monotonic() >= e[3]):
                        e[3] = float(e[2](time.monotonic()))
                except Exception as exc:  # noqa: BLE001 - logged, never fatal
                    if self._stop.is_set():
                        return
                    self._on_error(exc)
                    if e[2] is not None:
                        e[3] = time.monotonic() + 0.1

    def stop(self) -> None:
        """Stop the thread and wait for it (idempotent)."""
        if self._stop.is_set():
            return
        self._stop.set()
        self._poke()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout=2.0)
        self._wake_r.close()
        self._wake_w.close()


class Ticker:
    """A daemon thread calling ``tick()`` every ``period_s`` (monotonic schedule, missed ticks skipped);
    cheaper than an rclpy timer at tens of Hz. Exceptions go to ``on_error``. :meth:`pause` (from the
    tick or any thread) stops the ticks until :meth:`resume`: a paused ticker costs no wake-up."""

    def __init__(self, period_s: float, tick: Callable[[], None], *, name: str,
                 on_error: Callable[[BaseException], None], paused: bool = False):
        self._period = float(period_s)
        self._tick = tick
        self._on_error = on_error
        self._stop = threading.Event()
        self._running = threading.Event()
        if not paused:
            self._running.set()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)

    def start(self) -> "Ticker":
        self._thread.start()
        return self

    def pause(self) -> None:
        self._running.clear()

    def resume(self) -> None:
        self._running.set()

    @property
    def paused(self) -> bool:
        return not self._running.is_set()

    def _run(self) -> None:
        nxt = time.monotonic() + self._period
        while True:
            if not self._running.is_set():
                self._running.wait()
                if self._stop.is_set():
                    return
                nxt = time.monotonic()  # the first tick after a resume comes at once
            if self._stop.wait(max(0.0, nxt - time.monotonic())):
                return
            if not self._running.is_set():
                continue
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
        self._running.set()  # a paused ticker wakes to see the stop
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout=2.0)


# --------------------------------------------------------------------------------------------------
# priorities
#: nice increment of heavy solves (global planning, the coordinator's configuration service): below the
#: drivers, the supervisor, the local planner and the fake rig, which stay at the default 0
BACKGROUND_NICE = 10


def lower_priority(increment: int = BACKGROUND_NICE, thread: bool = False) -> int:
    """Raise the nice value of this process (every thread created after) or, with ``thread``, of the calling
    thread only (Linux: a thread is a task with its own nice value). Needs no privilege; it cannot be
    undone without one. Returns the new nice value."""
    import os

    tid = threading.get_native_id() if thread else 0
    now = os.getpriority(os.PRIO_PROCESS, tid)
    os.setpriority(os.PRIO_PROCESS, tid, min(19, now + int(increment)))
    return os.getpriority(os.PRIO_PROCESS, tid)


class BackgroundWorker:
    """One daemon thread at :data:`BACKGROUND_NICE` that runs submitted calls in order; :meth:`submit`
    returns an rclpy Future (await it in an async callback, so the executor serves everything else while
    the heavy call runs at the lower priority). A guard condition of ``node`` wakes the executor when a
    call is done, so the awaiting task resumes at once."""

    def __init__(self, node, name: str):
        import queue

        self._wake = node.create_guard_condition(lambda: None)
        self._q: "queue.Queue" = queue.Queue()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        lower_priority(thread=True)
        while True:
            item = self._q.get()
            if item is None:
                return
            fn, fut = item
            try:
                fut.set_result(fn())
            except BaseException as exc:  # noqa: BLE001 - handed to the awaiting callback
                fut.set_exception(exc)
            self._wake.trigger()

    def submit(self, fn: Callable[[], Any]):
        from rclpy.task import Future

        fut = Future()
        self._q.put((fn, fut))
        return fut

    def stop(self) -> None:
        self._q.put(None)
        self._thread.join(timeout=2.0)
