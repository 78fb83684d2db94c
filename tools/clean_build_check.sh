#!/usr/bin/env bash
# Does every package build and run from its own package files, the way `colcon build` in the Docker image
# (or on a lab machine) builds it? The development workspace ros2_ws/ is a --symlink-install, which reads
# package data and modules from the source tree and so hides files that setup.py does not install.
#
#   tools/clean_build_check.sh        (about 2 minutes on 2 cores; not part of `make test`)
#
# 1. copies the six packages, only the files git sees (tracked, or untracked and not ignored: no build
#    products, caches or local leftovers), into $MCSS_CLEAN_BUILD_DIR/src (default /tmp/mcss-clean-build);
# 2. builds them there with colcon, NOT --symlink-install, tests off;
# 3. in a fresh environment (env -i, only that install sourced; the venv supplies ROS itself, there being no
#    apt ROS here), checks that every module is imported from that install and not from the sources, every
#    console script answers --help, every shipped rig and scenario loads from the installed package data,
#    the config and launch files are in share/, the launch file plans the graph from the installed config,
#    and the mcss_msgs types import.
# Exit 0 when all of that holds. Builds run under nice -n 19.
set -eo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
WORK="${MCSS_CLEAN_BUILD_DIR:-/tmp/mcss-clean-build}"
VENV="$REPO/.venv"
PACKAGES=(mcss_msgs mcss_core mcss_ros mcss_planning mcss_control mcss_drivers)
[[ -f "$VENV/local_setup.bash" ]] || { echo "clean_build_check: run 'make setup' first (no $VENV)"; exit 2; }

start=$(date +%s)
rm -rf "$WORK" && mkdir -p "$WORK/src"
(cd "$REPO" && git ls-files --cached --others --exclude-standard -- "${PACKAGES[@]}" \
   | while read -r f; do [[ -f "$f" ]] && printf '%s\0' "$f"; done \
   | xargs -0 cp --parents -t "$WORK/src")
echo "clean_build_check: $(find "$WORK/src" -type f | wc -l) files copied into $WORK/src"

# shellcheck source=/dev/null
(source "$VENV/local_setup.bash" && cd "$WORK" && nice -n 19 colcon build --base-paths src \
   --event-handlers console_cohesion- status- summary+ \
   --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE="$VENV/bin/python" > "$WORK/build.log" 2>&1) \
  || { tail -n 40 "$WORK/build.log"; echo "clean_build_check: FAILED: colcon build (log: $WORK/build.log)"; exit 1; }
echo "clean_build_check: colcon build done in $(( $(date +%s) - start )) s"

env -i HOME="$WORK" PATH=/usr/bin:/bin ROS_LOG_DIR="$WORK/roslog" MCSS_CACHE_DIR="$WORK/cache" \
    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST WORK="$WORK" REPO="$REPO" bash -c '
set -eo pipefail
source "$WORK/install/setup.bash"
cd "$WORK"   # not the repository: nothing may come from the sources by accident
python - <<"EOF"
import importlib, importlib.util, os, subprocess, sys
from pathlib import Path

work, repo = Path(os.environ["WORK"]).resolve(), Path(os.environ["REPO"]).resolve()
bad = []
for pkg in ("mcss_core", "mcss_planning", "mcss_control", "mcss_drivers", "mcss_msgs"):
    f = Path(importlib.import_module(pkg).__file__).resolve()
    if work / "install" not in f.parents:
        bad.append(f"{pkg} imported from {f}, not from the clean install")
from ament_index_python.packages import get_package_prefix, get_package_share_directory
n_scripts = 0
for pkg in ("mcss_core", "mcss_planning", "mcss_control", "mcss_drivers"):
    lib = Path(get_package_prefix(pkg)) / "lib" / pkg
    for exe in sorted(lib.iterdir()):
        p = subprocess.run([str(exe), "--help"], capture_output=True, text=True, timeout=120)
        n_scripts += 1
        if p.returncode != 0 or "usage" not in p.stdout.lower():
            bad.append(f"ros2 run {pkg} {exe.name} --help: exit {p.returncode}: {p.stderr.strip()[-300:]}")
from mcss_core.config import list_rigs, list_scenarios, load_rig, load_scenario
rigs, scenarios = list_rigs(), list_scenarios()
for r in rigs:
    load_rig(r)
for s in scenarios:
    load_scenario(s)
share = Path(get_package_share_directory("mcss_control"))
for rel in ("config/mcss.yaml", "launch/bringup.launch.py"):
    if not (share / rel).is_file():
        bad.append(f"share/mcss_control/{rel} not installed")
spec = importlib.util.spec_from_file_location("launch_file", share / "launch" / "bringup.launch.py")
mod = importlib.util.module_from_spec(spec); spec.loader.exec_module(mod)
eff, n = mod.resolve(str(share / "config" / "mcss.yaml"), out_dir=str(work / "launch"))
plan = mod.plan(eff, n)
from mcss_msgs.msg import SystemStatus  # noqa: F401
from mcss_msgs.action import MoveObject  # noqa: F401
print(f"clean_build_check: {n_scripts} console scripts, {len(rigs)} rigs, {len(scenarios)} scenarios, "
      f"launch plan of {len(plan)} processes for {n} robots, mcss_msgs imported; {len(bad)} problems")
for b in bad:
    print("clean_build_check: PROBLEM: " + b)
sys.exit(1 if bad else 0)
EOF
'
rc=$?
echo "clean_build_check: total $(( $(date +%s) - start )) s, exit $rc"
exit $rc
