"""`mcss bringup`: the whole graph as separate processes, stopped together (architecture §3, §5).

Pure process management (no rclpy): one process per node, each started like ``ros2 run`` would (the
node's module with ``--ros-args``, the namespace, the params file and the command line's overrides), a
log file per process, and a clean stop of all of them on Ctrl-C / SIGTERM (SIGINT to every child in the
reverse order of the start, then SIGTERM after ``stop_timeout_s``, SIGKILL after twice that).
``ros2 launch mcss_control bringup.launch.py`` starts the same graph from the same params file on a real Jazzy install.

Start-up: the command waits until every process has logged its ready line (the word ``ready``); a
process that exits during start-up stops the whole graph with its last error line (exit 2). A process
that dies later is reported on stderr with its exit code; the rest keeps running (the supervisor sees
the missing sensor), unless ``--exit-on-failure``.
"""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Sequence

__all__ = ["ProcessSpec", "graph_processes", "Graph", "find_params_file"]


@dataclass(frozen=True)
class ProcessSpec:
    name: str
    argv: tuple
    ready_marker: str = r"\bready\b"  # regular expression searched in the process log


def find_params_file() -> Path:
    """config/mcss.yaml of mcss_control: the installed share (AMENT_PREFIX_PATH) or the source tree."""
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        cand = Path(prefix) / "share" / "mcss_control" / "config" / "mcss.yaml"
        if prefix and cand.is_file():
            return cand.resolve()
    cand = Path(__file__).resolve().parents[2] / "config" / "mcss.yaml"
    if cand.is_file():
        return cand
    raise FileNotFoundError("config/mcss.yaml of mcss_control not found (is the workspace built and sourced?)")


def graph_processes(params_file: Path, n_robots: int, *, fake: bool = True, namespace: str = "mcss",
                    python: str = sys.executable, fake_rig_log: Optional[Path] = None,
                    shared_drivers: bool = True) -> List[ProcessSpec]:
    """The processes of one graph, every one reading ``params_file`` (with the command line's overrides
    already merged in: :func:`mcss_core.graph.effective_params`). ``shared_drivers``: the driver nodes
    in one process (``mcss_drivers.nodes.container``, one executor and one UDP thread; issue 15), else
    one process per driver."""
    ns = "/" + namespace.strip("/")

    def node(name: str, module: str, node_ns: str, extra: Sequence[str] = ()) -> ProcessSpec:
        argv = [python, "-m", module, "--ros-args", "-r", f"__ns:={node_ns}", "--params-file", str(params_file)]
        for p in extra:
            argv += ["-p", p]
        return ProcessSpec(name, tuple(argv))

    procs: List[ProcessSpec] = []
    if fake:
        argv = [python, "-m", "mcss_drivers.fake.process", "--params", str(params_file)]
        if fake_rig_log is not None:
            argv += ["--log", str(fake_rig_log)]
        procs.append(ProcessSpec("fake_rig", tuple(argv)))
    if shared_drivers:
        procs.append(ProcessSpec("drivers", (python, "-m", "mcss_drivers.nodes.container", "--namespace", ns,
                                             "--ros-args", "--params-file", str(params_file)),
                                 ready_marker=r"ready: \d+ driver nodes in one process"))
    for k in range(1, 0 if shared_drivers else n_robots + 1):
        procs.append(node(f"robot_{k}/motion_card_driver", "mcss_drivers.nodes.motion_card_driver", f"{ns}/robot_{k}",
                          [f"robot_index:={k}"]))
        procs.append(node(f"robot_{k}/tension_sensor_driver", "mcss_drivers.nodes.tension_sensor_driver",
                          f"{ns}/robot_{k}", [f"robot_index:={k}"]))
    trackers = () if shared_drivers else (("object_tracker", "mcss_drivers.nodes.object_tracker"),
                                          ("obstacle_tracker", "mcss_drivers.nodes.obstacle_tracker"))
    for name, module in trackers + (("global_planner", "mcss_planning.nodes.global_planner"),
                         ("local_planner", "mcss_planning.nodes.local_planner"),
                         ("coordinator", "mcss_control.nodes.coordinator"),
                         ("supervisor", "mcss_control.nodes.supervisor"),
                         ("mission", "mcss_control.nodes.mission")):
        procs.append(node(name, module, ns))
    return procs


#: one BLAS/OpenMP thread per process: a node's numpy must not spread over both cores and take them from
#: the drivers and the supervisor (issue 15); the graph's parallelism is its processes
SINGLE_THREADED_MATH = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def process_env() -> Dict[str, str]:
    """The environment of every graph process: this one's, with :data:`SINGLE_THREADED_MATH` unless set."""
    env = dict(os.environ)
    for k, v in SINGLE_THREADED_MATH.items():
        env.setdefault(k, v)
    return env


@dataclass
class _Running:
    spec: ProcessSpec
    proc: subprocess.Popen
    log_path: Path
    ready: bool = False
    reported: bool = False


def _tail(path: Path, n: int = 3) -> str:
    try:
        lines = [l for l in path.read_text(errors="replace").splitlines() if l.strip()]
    except OSError:
        return ""
    return " | ".join(lines[-n:])


#: how long the ordered SIGINT of `Graph.stop` waits for one process before it goes on to the next (s)
ORDERED_STOP_S = 2.0


@dataclass
class Graph:
    """Start, watch and stop a list of processes (see the module docstring)."""

    specs: Sequence[ProcessSpec]
    log_dir: Path
    stop_timeout_s: float = 5.0
    out: object = sys.stdout
    running: List[_Running] = field(default_factory=list)

    def start(self, ready_timeout_s: float = 90.0) -> None:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        for spec in self.specs:
            log_path = self.log_dir / (spec.name.replace("/", "_") + ".log")
            fh = open(log_path, "w")
            proc = subprocess.Popen(list(spec.argv), stdout=fh, stderr=subprocess.STDOUT, env=process_env(),
                                    start_new_session=True)
            fh.close()
            self.running.append(_Running(spec, proc, log_path))
        deadline = time.monotonic() + ready_timeout_s
        while True:
            for r in self.running:
                if r.proc.poll() is not None:
                    raise RuntimeError(f"{r.spec.name} exited during start-up (code {r.proc.returncode}): "
                                       f"{_tail(r.log_path)}")
                if not r.ready:
                    try:
                        r.ready = re.search(r.spec.ready_marker, r.log_path.read_text(errors="replace")) is not None
                    except OSError:
                        pass
            if all(r.ready for r in self.running):
                return
            if time.monotonic() > deadline:
                waiting = ", ".join(r.spec.name for r in self.running if not r.ready)
                raise RuntimeError(f"not ready after {ready_timeout_s:.0f} s: {waiting} (logs in {self.log_dir})")
            time.sleep(0.1)

    def check(self) -> List[str]:
        """Names of processes that died since the last check (reported once each)."""
        dead = []
        for r in self.running:
            if r.proc.poll() is not None and not r.reported:
                r.reported = True
                dead.append(f"{r.spec.name} (exit {r.proc.returncode}): {_tail(r.log_path)}")
        return dead

    def stop(self) -> Dict[str, Optional[int]]:
        """SIGINT to every process group in the reverse order of the start (the supervisor and the mission
        first, the drivers and the fake rig last: stopped together, the supervisor used to log stale-stream
        faults of the drivers it outlived), each given up to ``ORDERED_STOP_S`` to exit before the next;
        then SIGTERM, then SIGKILL to what is left; returns the exit codes."""
        for r in reversed(self.running):
            if r.proc.poll() is None:
                try:
                    os.killpg(r.proc.pid, signal.SIGINT)
                except ProcessLookupError:
                    continue
                deadline = time.monotonic() + ORDERED_STOP_S
                while time.monotonic() < deadline and r.proc.poll() is None:
                    time.sleep(0.02)
        for sig, wait in ((signal.SIGINT, self.stop_timeout_s), (signal.SIGTERM, self.stop_timeout_s),
                          (signal.SIGKILL, self.stop_timeout_s)):
            alive = [r for r in self.running if r.proc.poll() is None]
            if not alive:
                break
            for r in alive:
                try:
                    os.killpg(r.proc.pid, sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + wait
            while time.monotonic() < deadline and any(r.proc.poll() is None for r in alive):
                time.sleep(0.05)
        return {r.spec.name: r.proc.poll() for r in self.running}
