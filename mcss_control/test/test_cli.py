"""The `mcss` command line as a lab person types it (subprocesses, exit codes, one-line errors)."""
import json
import subprocess
import sys

from mcss_core.config import list_scenarios, load_scenario


def run(*argv, timeout=300):
    return subprocess.run([sys.executable, "-m", "mcss_control.cli", *argv], capture_output=True, text=True,
                          timeout=timeout)


def test_scenario_list_and_show():
    p = run("scenario", "list")
    assert p.returncode == 0 and p.stdout.split() == list_scenarios()
    p = run("scenario", "show", "lab")
    assert p.returncode == 0 and json.loads(p.stdout)["name"] == "lab"


def test_generate_a_scenario_and_plan_it(tmp_path):
    out = tmp_path / "mine.json"
    p = run("scenario", "generate", "--seed", "7", "--count", "6", "--start", "0", "2", "1", "--goal", "0", "-2",
            "3", "--output", str(out))
    assert p.returncode == 0, p.stderr
    sc = load_scenario(str(out))
    assert len(sc.static_obstacles) == 6 and sc.rig.name == "paper_sim"
    res = tmp_path / "r.json"
    p = run("plan", str(out), "--algorithm", "pso", "--iterations", "15", "--no-robots", "-o", str(res))
    assert p.returncode in (0, 1), p.stderr
    assert json.loads(res.read_text())["scenario"] == sc.name
    bad = run("scenario", "generate", "--seed", "x")
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
