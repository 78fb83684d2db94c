"""ros2 launch mcss_control bringup.launch.py [group:=G] [fake:=true|false] [scenario:=S] [rig:=R]
[udp_base_port:=P] [motion_card_key_file:=K] [namespace:=N] [params_file:=F]

The MCSS graph (architecture §3) on a real ROS 2 Jazzy install: the same processes, namespaces and
parameters as `mcss bringup` (mcss_control.cli.bringup.graph_processes), from the same params file
(share/mcss_control/config/mcss.yaml). The defaults start the whole graph with the fake rig, as
`mcss bringup --fake` does.

- ``group``: ``all`` (default), or a comma list of ``drivers`` (one motion-card and one tension-sensor
  driver per robot, the object and obstacle trackers), ``planning`` (global and local planner),
  ``control`` (coordinator, supervisor, mission), or ``none`` (nothing but the fake rig, if fake:=true).
  docker/compose.yaml starts one group per service (drivers on the rig computer, the rest elsewhere).
- ``fake``: ``true`` (default) also starts the fake rig (the hardware emulator: a plain process that
  speaks the drivers' UDP protocol on loopback, so it must run on the drivers' machine).
- ``scenario``, ``rig``, ``udp_base_port``, ``motion_card_key_file``: empty = the params file's value (like
  `mcss bringup`'s --scenario/--rig/--udp-base-port/-p). As in `mcss bringup`, the overrides are merged
  into a copy of the params file (mcss_core.graph.effective_params) that every process reads; the robot
  count comes from the rig.
- The motion-card HMAC key (mcss_drivers.driver_core.motion_card_key): the fake rig and the motion-card
  drivers read it from ``motion_card_key_file`` or the environment variable MCSS_MOTION_CARD_KEY. When
  this launch starts both of them (fake:=true with the drivers group) and neither source is given, it
  makes a fresh random key for the run, as `mcss bringup --fake` does. A launch that starts only one of
  the two (the compose services) gets no such key: both must be given the same key file.

The graph itself is planned by :func:`plan` (plain Python, no launch import), which test/test_deployment.py
compares with `mcss bringup`'s process list; :func:`generate_launch_description` only turns that plan into
launch_ros actions.
"""
import os
import tempfile

GROUPS = ("drivers", "planning", "control")
MOTION_CARD_KEY_ENV = "MCSS_MOTION_CARD_KEY"  # mcss_drivers.driver_core.MOTION_CARD_KEY_ENV

#: (group, package, executable, one per robot) in the order `mcss bringup` starts them (after the fake rig)
NODES = (
    ("drivers", "mcss_drivers", "motion_card_driver", True),
    ("drivers", "mcss_drivers", "tension_sensor_driver", True),
    ("drivers", "mcss_drivers", "object_tracker", False),
    ("drivers", "mcss_drivers", "obstacle_tracker", False),
    ("planning", "mcss_planning", "global_planner", False),
    ("planning", "mcss_planning", "local_planner", False),
    ("control", "mcss_control", "coordinator", False),
    ("control", "mcss_control", "supervisor", False),
    ("control", "mcss_control", "mission", False),
)

#: the hardware emulator (not a ROS node: it ignores the --ros-args tail a launch_ros Node appends)
FAKE_RIG = ("mcss_drivers", "fake_rig")

#: launch argument -> (default, description)
ARGUMENTS = {
    "group": ("all", "all, or a comma list of drivers, planning, control; none = only the fake rig"),
    "fake": ("true", "also start the fake rig (hardware emulator on loopback UDP)"),
    "scenario": ("", "shipped scenario name or path; empty = the params file's (scenario1)"),
    "rig": ("", "shipped rig name or path; empty = the params file's ('' = the scenario's rig)"),
    "udp_base_port": ("", "UDP port plan base; empty = the params file's (47800)"),
    "motion_card_key_file": ("", "file of the motion cards' HMAC key (hex); empty = the params file's, else "
                                 "$MCSS_MOTION_CARD_KEY, else (fake rig with the drivers) a fresh key"),
    "namespace": ("mcss", "namespace of the graph; per-robot nodes run under <namespace>/robot_<k>"),
    "params_file": (None, "params file; default: share/mcss_control/config/mcss.yaml"),
}


def parse_groups(text):
    """``all`` | ``none`` | comma list of GROUPS -> tuple of group names (ValueError naming the argument)."""
    words = [w.strip() for w in str(text).split(",") if w.strip()]
    if words == ["all"]:
        return GROUPS
    if words == ["none"]:
        return ()
    bad = [w for w in words if w not in GROUPS]
    if not words or bad:
        raise ValueError(f"launch argument group: expected all, none or a comma list of {', '.join(GROUPS)}; "
                         f"got {text!r}")
    return tuple(g for g in GROUPS if g in words)


def parse_bool(name, text):
    value = str(text).strip().lower()
    if value in ("true", "1", "yes", "on"):
        return True
    if value in ("false", "0", "no", "off"):
        return False
    raise ValueError(f"launch argument {name}: expected true or false, got {text!r}")


def resolve(params_file, scenario="", rig="", udp_base_port="", out_dir=None, motion_card_key_file=""):
    """The params file with the overrides merged in (written to ``out_dir``) and the rig's robot count,
    exactly as `mcss bringup` computes them (mcss_control.cli.graph.run_bringup)."""
    from mcss_core.config import load_rig, load_scenario
    from mcss_core.graph import effective_params, load_params, node_params, write_params

    overrides = {}
    if scenario:
        overrides["scenario"] = scenario
    if rig:
        overrides["rig"] = rig
    if udp_base_port:
        try:
            port = int(udp_base_port)
        except ValueError:
            raise ValueError(f"launch argument udp_base_port: expected an integer, got {udp_base_port!r}") from None
        if not 1024 <= port <= 65135:
            raise ValueError(f"launch argument udp_base_port: expected 1024..65135, got {port}")
        overrides["udp_base_port"] = port
    if motion_card_key_file:
        overrides["motion_card_key_file"] = motion_card_key_file
    params = effective_params(load_params(params_file), overrides)
    defaults = node_params(params, "mcss")
    scenario_name = defaults.get("scenario", "scenario1")
    rig_name = defaults.get("rig", "")
    n_robots = (load_rig(rig_name) if rig_name else load_scenario(scenario_name).rig).n_robots
    out = out_dir or tempfile.mkdtemp(prefix="mcss-launch-")
    effective = write_params(params, os.path.join(out, "params.yaml"))
    return str(effective), n_robots


def plan(params_file, n_robots, *, groups=GROUPS, fake=True, namespace="mcss"):
    """The processes of the graph as plain dicts: package, executable, namespace (None for the fake rig),
    parameters (a params file path or a dict) and arguments, in `mcss bringup`'s order."""
    ns = "/" + namespace.strip("/")
    out = []
    if fake:
        pkg, exe = FAKE_RIG
        out.append({"package": pkg, "executable": exe, "namespace": None, "parameters": [],
                    "arguments": ["--params", str(params_file)]})
    per_robot = [n for n in NODES if n[3] and n[0] in groups]
    for k in range(1, n_robots + 1):
        for _group, pkg, exe, _ in per_robot:
            out.append({"package": pkg, "executable": exe, "namespace": f"{ns}/robot_{k}",
                        "parameters": [str(params_file), {"robot_index": k}], "arguments": []})
    for group, pkg, exe, one_per_robot in NODES:
        if not one_per_robot and group in groups:
            out.append({"package": pkg, "executable": exe, "namespace": ns, "parameters": [str(params_file)],
                        "arguments": []})
    return out


def motion_card_key_env(params_file, *, groups, fake, environ):
    """{MCSS_MOTION_CARD_KEY: a fresh random key} when this launch starts the fake rig and the motion-card
    drivers and no key is given (environment or motion_card_key_file), as `mcss bringup --fake`; else {}."""
    from mcss_core.graph import load_params, node_params

    if not fake or "drivers" not in groups or environ.get(MOTION_CARD_KEY_ENV):
        return {}
    if node_params(load_params(params_file), "motion_card_driver").get("motion_card_key_file"):
        return {}
    import secrets

    return {MOTION_CARD_KEY_ENV: secrets.token_hex(32)}


def _graph(context):
    from launch.actions import SetEnvironmentVariable
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node

    def arg(name):
        return LaunchConfiguration(name).perform(context)

    groups = parse_groups(arg("group"))
    fake = parse_bool("fake", arg("fake"))
    effective, n_robots = resolve(arg("params_file"), arg("scenario"), arg("rig"), arg("udp_base_port"),
                                  motion_card_key_file=arg("motion_card_key_file"))
    # the launch's environment (context.environment), which every process below inherits
    actions = [SetEnvironmentVariable(name, value) for name, value in
               motion_card_key_env(effective, groups=groups, fake=fake, environ=context.environment).items()]
    # one BLAS/OpenMP thread per process, as `mcss bringup` (mcss_control.cli.bringup.SINGLE_THREADED_MATH)
    actions += [SetEnvironmentVariable(name, context.environment.get(name, value))
                for name, value in (("OPENBLAS_NUM_THREADS", "1"), ("OMP_NUM_THREADS", "1"), ("MKL_NUM_THREADS", "1"))]
    for p in plan(effective, n_robots, groups=groups, fake=fake, namespace=arg("namespace")):
        kw = {"namespace": p["namespace"]} if p["namespace"] is not None else {}
        actions.append(Node(package=p["package"], executable=p["executable"], parameters=p["parameters"] or None,
                            arguments=p["arguments"] or None, output="screen", **kw))
    return actions


def generate_launch_description():
    from ament_index_python.packages import get_package_share_directory
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument, OpaqueFunction

    default_params = os.path.join(get_package_share_directory("mcss_control"), "config", "mcss.yaml")
    declared = [DeclareLaunchArgument(name, default_value=default if default is not None else default_params,
                                      description=description)
                for name, (default, description) in ARGUMENTS.items()]
    return LaunchDescription(declared + [OpaqueFunction(function=_graph)])
