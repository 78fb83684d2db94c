"""Every declared executable is where `ros2 run` looks for it, and it runs.

`ros2 run PKG EXE` resolves `get_package_prefix(PKG)` through the ament index (AMENT_PREFIX_PATH) and
executes `<prefix>/lib/PKG/EXE`. ros2cli has no pip wheel here, so this test does the same resolution.
"""
import importlib.metadata
import os
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from ament_index_python.packages import get_package_prefix, get_package_share_directory

REPO = Path(__file__).resolve().parents[1]
PYTHON_PACKAGES = ["mcss_core", "mcss_planning", "mcss_control", "mcss_drivers"]


def declared_executables():
    pairs = []
    for pkg in PYTHON_PACKAGES:
        for ep in importlib.metadata.distribution(pkg).entry_points:
            if ep.group == "console_scripts":
                pairs.append((pkg, ep.name))
    return pairs


def test_every_package_is_in_the_ament_index():
    for pkg in PYTHON_PACKAGES + ["mcss_msgs"]:
        share = Path(get_package_share_directory(pkg))
        manifest = ET.parse(share / "package.xml").getroot()
        assert manifest.findtext("name") == pkg


def test_there_are_declared_executables():
    names = {exe for _pkg, exe in declared_executables()}
    assert {"mcss", "generate_scenarios"} <= names


@pytest.mark.parametrize("pkg,exe", declared_executables())
def test_executable_resolves_like_ros2_run_and_runs(pkg, exe):
    path = Path(get_package_prefix(pkg)) / "lib" / pkg / exe
    assert path.is_file(), f"ros2 run {pkg} {exe} would not find {path}"
    assert os.access(path, os.X_OK)
    proc = subprocess.run([str(path), "--help"], capture_output=True, text=True, timeout=60,
                          env=dict(os.environ))
    assert proc.returncode == 0, proc.stderr
    assert "usage" in proc.stdout.lower()
