"""The core stays ROS-free: no pure module imports rclpy or a message package, directly or not.

Pure = every module of every package except `<pkg>/nodes/` and `<pkg>/conversions.py`, and the modules
listed in ROS_SIDE below (each one a thin ROS-facing tool by design).
"""
import ast
import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ["mcss_core", "mcss_planning", "mcss_control", "mcss_drivers"]
ROS_SIDE = {"mcss_control.cli.ros_tools"}  # the rclpy clients of `mcss goal | echo | record`
FORBIDDEN_ROOTS = {"rclpy", "builtin_interfaces", "ament_index_python", "launch", "launch_ros",
                   "rosidl_runtime_py", "rosidl_parser", "rosbag2_py", "mcap_ros2"}


def _forbidden(name: str) -> bool:
    root = name.split(".")[0]
    return root in FORBIDDEN_ROOTS or root.endswith("_msgs") or root.endswith("_srvs")


def pure_modules():
    mods = []
    for pkg in PACKAGES:
        base = REPO / pkg / pkg
        for path in sorted(base.rglob("*.py")):
            rel = path.relative_to(REPO / pkg)
            parts = rel.with_suffix("").parts
            if "nodes" in parts or parts[-1] == "conversions":
                continue
            name = ".".join(p for p in parts if p != "__init__")
            if name in ROS_SIDE:
                continue
            mods.append((name, path))
    return mods


def test_pure_modules_exist():
    names = {n for n, _ in pure_modules()}
    assert "mcss_core.geometry" in names and "mcss_control.cli" in names


def test_no_direct_ros_import_in_pure_modules():
    offenders = []
    for name, path in pure_modules():
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                offenders += [(name, a.name) for a in node.names if _forbidden(a.name)]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                if _forbidden(node.module):
                    offenders.append((name, node.module))
            elif isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "import_module":
                if node.args and isinstance(node.args[0], ast.Constant) and _forbidden(str(node.args[0].value)):
                    offenders.append((name, node.args[0].value))
    assert not offenders, f"pure modules importing ROS: {offenders}"


def test_importing_all_pure_modules_loads_no_ros():
    names = [n for n, _ in pure_modules()]
    code = (
        "import importlib, json, sys\n"
        f"for n in {names!r}: importlib.import_module(n)\n"
        "print(json.dumps(sorted(m for m in sys.modules)))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                          env=dict(os.environ))
    assert proc.returncode == 0, proc.stderr
    loaded = json.loads(proc.stdout.splitlines()[-1])
    leaked = [m for m in loaded if _forbidden(m)]
    assert not leaked, f"importing the pure modules pulled in: {leaked}"
