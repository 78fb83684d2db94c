"""The ROS side of `mcss goal`, `mcss echo` and `mcss record` (see mcss_control.cli.graph): the one module
of the CLI package that imports rclpy (test/test_purity.py lists it in ROS_SIDE); the commands import it
only when they run."""
from __future__ import annotations

import importlib
import json
import math
import sys
import time
from pathlib import Path

import rclpy
from rclpy.action import ActionClient
from rclpy.node import Node

from mcss_ros import conversions as cv
from mcss_core.errors import ErrorCode
from mcss_core.graph import TOPICS, topic_entry


def _msg_class(type_name: str):
    pkg, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def to_plain(msg):
    """A message as plain Python values (dicts, lists, floats) for printing."""
    if hasattr(msg, "get_fields_and_field_types"):
        return {f: to_plain(getattr(msg, f)) for f in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple)) or type(msg).__name__ == "array" or hasattr(msg, "tolist"):
        return [to_plain(v) for v in (msg.tolist() if hasattr(msg, "tolist") else msg)]
    if isinstance(msg, bytes):
        return list(msg)
    if isinstance(msg, float) and not math.isfinite(msg):
        return str(msg)
    return msg


def _topic_type(topic: str) -> str:
    try:
        return topic_entry(topic)[0]
    except KeyError:
        raise ValueError(f"topic {topic!r}: not a topic of the graph (mcss_core.graph.TOPICS: "
                         f"{', '.join(sorted(TOPICS))})") from None


def _node(name: str, namespace: str) -> Node:
    rclpy.init()
    return rclpy.create_node(name, namespace="/" + namespace.strip("/"))


def _qos(topic: str):
    return cv.qos(topic)


def _spin_while(node: Node, keep_going) -> None:
    """Spin ``node`` in steps of 0.1 s while ``keep_going()``; Ctrl-C ends the spin quietly."""
    try:
        while keep_going():
            rclpy.spin_once(node, timeout_sec=0.1)
    except KeyboardInterrupt:
        pass


def _close(node: Node) -> None:
    node.destroy_node()
    rclpy.try_shutdown()


def echo(args) -> int:
    type_name = _topic_type(args.topic)
    cls = _msg_class(type_name)
    node = _node("mcss_echo", args.namespace)
    count = {"n": 0}

    def on_msg(m):
        count["n"] += 1
        if type_name == "mcss_msgs/CableTensions":
            vals = " ".join(f"{t:8.3f}{'' if ok else '!'}" for t, ok in zip(m.tensions_n, m.valid))
            print(f"{cv.stamp_s(m.header.stamp):.3f}  T[N] {vals}   limits [{m.min_n:g}, {m.max_n:g}]", flush=True)
        elif type_name == "std_msgs/String":
            print(m.data, flush=True)
        else:
            print(json.dumps(to_plain(m)), flush=True)

    node.create_subscription(cls, args.topic, on_msg, _qos(args.topic))
    if type_name == "mcss_msgs/CableTensions":
        print("# stamp [s]  tensions of cables 1..n [N] ('!' = not valid: stale, saturated or faulty)", flush=True)
    deadline = time.monotonic() + args.timeout if args.timeout > 0 else math.inf
    try:
        _spin_while(node, lambda: rclpy.ok() and (args.count <= 0 or count["n"] < args.count)
                    and time.monotonic() < deadline)
    finally:
        _close(node)
    if args.count > 0 and count["n"] < args.count:
        print(f"mcss echo: got {count['n']} of {args.count} messages on {args.topic}", file=sys.stderr)
        return 1
    return 0


def trigger(args) -> int:
    """``mcss reset`` / ``mcss stop``: call the supervisor's std_srvs/Trigger service; print its answer.
    Exit 0 when it succeeded, 1 when it refused (the message says why), 2 when there is no supervisor."""
    from std_srvs.srv import Trigger

    node = _node(f"mcss_{args.service}", args.namespace)
    try:
        client = node.create_client(Trigger, args.service)
        if not client.wait_for_service(timeout_sec=10.0):
            print(f"mcss {args.service}: error: no {args.service} service in /{args.namespace.strip('/')} "
                  f"(is `mcss bringup` running?)", file=sys.stderr)
            return 2
        fut = client.call_async(Trigger.Request())
        rclpy.spin_until_future_complete(node, fut, timeout_sec=10.0)
        res = fut.result()
        if res is None:
            print(f"mcss {args.service}: error: no answer in 10 s", file=sys.stderr)
            return 2
        print(f"{args.service}: {'ok' if res.success else 'refused'}: {res.message}", flush=True)
        return 0 if res.success else 1
    finally:
        _close(node)


def status(args) -> int:
    """``mcss status``: one snapshot of the graph, gathered for ``--wait`` seconds: the nodes present in the
    namespace, the supervisor's state and faults (latched system_status), its diagnostic checks, the latest
    tensions, the object's position, the last global path's end (the current or last goal) and the local
    planner's last decision. Exit 0 with a supervisor, 2 without one (nothing else to report on)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from mcss_msgs.msg import CableTensions, LocalPlannerDecision, ObjectState, SystemStatus
    from nav_msgs.msg import Path as PathMsg

    ns = "/" + args.namespace.strip("/")
    node = _node("mcss_status", args.namespace)
    got = {}

    def keep(key):
        return lambda m: got.__setitem__(key, m)

    node.create_subscription(SystemStatus, "system_status", keep("status"), _qos("system_status"))
    node.create_subscription(CableTensions, "tensions", keep("tensions"), _qos("tensions"))
    node.create_subscription(ObjectState, "object_state", keep("object"), _qos("object_state"))
    node.create_subscription(PathMsg, "global_path", keep("path"), _qos("global_path"))
    node.create_subscription(LocalPlannerDecision, "local_planner/decision", keep("decision"),
                             _qos("local_planner/decision"))
    checks = {}

    def on_diag(m):
        for st in m.status:
            if st.name.startswith("mcss/"):
                lvl = st.level if isinstance(st.level, int) else int.from_bytes(st.level, "little")
                checks[st.name] = {"level": ("OK", "WARN", "ERROR", "STALE")[min(lvl, 3)], "message": st.message}

    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, _qos("/diagnostics"))
    deadline = time.monotonic() + args.wait
    try:
        _spin_while(node, lambda: rclpy.ok() and time.monotonic() < deadline)
        nodes = sorted(f"{n_ns.rstrip('/')}/{n}" for n, n_ns in node.get_node_names_and_namespaces()
                       if (n_ns == ns or n_ns.startswith(ns + "/")) and n != "mcss_status")
    finally:
        _close(node)
    doc = {"namespace": ns, "nodes": nodes}
    st = got.get("status")
    doc["state"] = st.state_name if st else None
    doc["faults"] = list(st.active_faults) if st else []
    doc["message"] = st.message if st else ""
    doc["checks"] = dict(sorted(checks.items()))
    t = got.get("tensions")
    doc["tensions_n"] = [float(v) for v in t.tensions_n] if t else []
    doc["tensions_valid"] = [bool(v) for v in t.valid] if t else []
    o = got.get("object")
    doc["object_m"] = list(cv.xyz(o.position)) if o else None
    p = got.get("path")
    doc["last_goal_m"] = list(cv.xyz(p.poses[-1].pose.position)) if p and p.poses else None
    d = got.get("decision")
    doc["last_decision"] = None if d is None else {
        "event": ("step", "started", "finished", "path_refused")[d.event] if d.event < 4 else int(d.event),
        "reason": d.reason, "t_s": d.t_s, "feasible": bool(d.feasible), "n_tracked": int(d.n_tracked),
        "collision_predicted": bool(d.collision_predicted)}
    if args.json:
        print(json.dumps(to_plain(doc)), flush=True)
    else:
        print(f"graph {ns}: {len(nodes)} nodes: {', '.join(nodes) or 'none'}")
        print(f"supervisor: {doc['state'] or 'no system_status (no supervisor?)'}"
              + (f"; faults: {', '.join(doc['faults'])}" if doc["faults"] else "") +
              (f"; {doc['message']}" if doc["message"] else ""))
        for name, c in doc["checks"].items():
            print(f"  {c['level']:5s} {name}: {c['message']}")
        if doc["tensions_n"]:
            print("tensions [N]: " + "  ".join(f"{v:.2f}{'' if ok else '!'}" for v, ok in
                                                 zip(doc["tensions_n"], doc["tensions_valid"])))
        if doc["object_m"]:
            print("object [m]: " + ", ".join(f"{v:.3f}" for v in doc["object_m"]))
        if doc["last_goal_m"]:
            print("last planned goal [m]: " + ", ".join(f"{v:.3f}" for v in doc["last_goal_m"]))
        if d is not None:
            ld = doc["last_decision"]
            print(f"local planner: last {ld['event']}{' (' + ld['reason'] + ')' if ld['reason'] else ''} at "
                  f"t = {ld['t_s']:.1f} s, tracking {ld['n_tracked']} moving obstacle(s)")
        if doc["faults"]:
            print("to clear the faults once their cause is gone: mcss reset")
    if st is None:
        print(f"mcss status: error: no system_status in {ns} within {args.wait} s (is `mcss bringup` running?)",
              file=sys.stderr)
        return 2
    return 0


def goal(args) -> int:
    from mcss_msgs.action import MoveObject

    for name in ("x", "y", "z"):
        if not math.isfinite(getattr(args, name)):
            print(f"mcss goal: error: {name}: must be a finite number", file=sys.stderr)
            return 2
    node = _node("mcss_goal", args.namespace)
    client = ActionClient(node, MoveObject, "move_object")
    try:
        if not client.wait_for_server(timeout_sec=15.0):
            print(f"mcss goal: error: no move_object action server in /{args.namespace.strip('/')} "
                  f"(is `mcss bringup` running?)", file=sys.stderr)
            return 2
        g = MoveObject.Goal()
        g.goal = cv.point((args.x, args.y, args.z))
        g.planner_id = args.planner

        def on_feedback(fb_msg):
            fb = fb_msg.feedback
            tens = " ".join(f"{t:.1f}" for t in fb.tensions_n)
            print(f"[{fb.phase:9s}] object ({fb.position.x:+.3f}, {fb.position.y:+.3f}, {fb.position.z:+.3f}) m  "
                  f"min clearance {fb.min_clearance_m:.3f} m  tensions [{tens}] N", flush=True)

        fut = client.send_goal_async(g, feedback_callback=on_feedback)
        rclpy.spin_until_future_complete(node, fut, timeout_sec=15.0)
        handle = fut.result()
        if handle is None or not handle.accepted:
            print("mcss goal: error: the goal was not accepted", file=sys.stderr)
            return 2
        t_acc = time.monotonic()
        res_fut = handle.get_result_async()
        canceled = False
        while not res_fut.done():
            rclpy.spin_once(node, timeout_sec=0.1)
            if args.cancel_after is not None and not canceled and time.monotonic() - t_acc > args.cancel_after:
                print("mcss goal: canceling", flush=True)
                handle.cancel_goal_async()
                canceled = True
            if time.monotonic() - t_acc > args.timeout:
                print(f"mcss goal: error: no result after {args.timeout} s", file=sys.stderr)
                return 2
        r = res_fut.result().result
        try:
            code_name = ErrorCode(r.error_code).name
        except ValueError:
            code_name = str(r.error_code)
        doc = {"error_code": r.error_code, "error_name": code_name, "error_msg": r.error_msg,
               "executed_length_m": r.executed_length_m, "duration_s": r.duration_s,
               "min_clearance_m": r.min_clearance_m, "min_tension_n": r.min_tension_n,
               "max_tension_n": r.max_tension_n}
        if args.json:
            print(json.dumps({k: (v if not isinstance(v, float) or math.isfinite(v) else str(v)) for k, v in doc.items()}),
                  flush=True)
        else:
            print(f"result: {code_name}  {r.error_msg}\n  executed length {r.executed_length_m:.3f} m, duration "
                  f"{r.duration_s:.1f} s, min clearance {r.min_clearance_m:.3f} m, tensions "
                  f"{r.min_tension_n:.1f}..{r.max_tension_n:.1f} N", flush=True)
        return 0 if r.error_code == int(ErrorCode.NONE) else 1
    except KeyboardInterrupt:
        return 130
    finally:
        _close(node)


# ---------------------------------------------------------------------------------------------------
# record: every topic of the graph to MCAP (ros2msg schemas, CDR messages: what ros2 bag and Foxglove read)
def _msg_file(type_name: str) -> Path:
    import os

    pkg, name = type_name.split("/")
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        p = Path(prefix) / "share" / pkg / "msg" / f"{name}.msg"
        if prefix and p.is_file():
            return p
    raise FileNotFoundError(f"{type_name}: no {pkg}/msg/{name}.msg under AMENT_PREFIX_PATH")


_PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32",
               "int64", "uint64", "string", "wstring"}


def _field_types(text: str, pkg: str):
    for line in text.splitlines():
        tokens = line.split("#", 1)[0].split()
        if len(tokens) < 2 or "=" in tokens[1]:
            continue  # blank, comment or a constant (NAME=value)
        base = tokens[0].split("[")[0].split("<=")[0]
        if base in _PRIMITIVES:
            continue
        if "/" not in base:
            base = ("builtin_interfaces/" + base) if base in ("Time", "Duration") else f"{pkg}/{base}"
        yield base


def ros2msg_definition(type_name: str) -> str:
    """The ros2msg schema text of a type: its .msg, then every dependency after a '====' separator."""
    main = _msg_file(type_name).read_text()
    seen, order, todo = {type_name}, [], list(_field_types(main, type_name.split("/")[0]))
    while todo:
        t = todo.pop(0)
        if t in seen:
            continue
        seen.add(t)
        text = _msg_file(t).read_text()
        order.append((t, text))
        todo += list(_field_types(text, t.split("/")[0]))
    parts = [main.rstrip()]
    for t, text in order:
        parts.append("=" * 80 + f"\nMSG: {t}\n" + text.rstrip())
    return "\n".join(parts) + "\n"


def record(args) -> int:
    from mcap.writer import Writer

    node = _node("mcss_record", args.namespace)
    ns = "/" + args.namespace.strip("/")
    n_robots = 0
    # the robot count: from the topics that exist after discovery
    deadline = time.monotonic() + 3.0
    while time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
        names = [n for n, _ in node.get_topic_names_and_types()]
        n_robots = max([int(n.split("robot_")[1].split("/")[0]) for n in names if f"{ns}/robot_" in n] + [0])
        if n_robots:
            break
    topics = []
    for key, (type_name, _q, _d) in TOPICS.items():
        if "<k>" in key:
            topics += [(key.replace("<k>", str(k)), type_name) for k in range(1, max(n_robots, 3) + 1)]
        else:
            topics.append((key, type_name))
    path = Path(args.file)
    path.parent.mkdir(parents=True, exist_ok=True)
    fh = open(path, "wb")
    writer = Writer(fh)
    writer.start(profile="ros2", library="mcss record")
    schemas, counts = {}, {}
    for topic, type_name in topics:
        if type_name not in schemas:
            schemas[type_name] = writer.register_schema(name=type_name.replace("/", "/msg/"), encoding="ros2msg",
                                                        data=ros2msg_definition(type_name).encode())
        full = topic if topic.startswith("/") else f"{ns}/{topic}"
        channel = writer.register_channel(topic=full, message_encoding="cdr", schema_id=schemas[type_name])
        counts[full] = 0

        def on_raw(data, channel=channel, full=full):
            now = time.time_ns()
            writer.add_message(channel_id=channel, log_time=now, data=bytes(data), publish_time=now)
            counts[full] += 1

        node.create_subscription(_msg_class(type_name), full, on_raw, cv.qos(topic), raw=True)
    print(f"mcss record: recording {len(topics)} topics to {path}; Ctrl-C stops", flush=True, file=sys.stderr)
    print("mcss record: ready", flush=True)
    end = time.monotonic() + args.duration if args.duration > 0 else math.inf
    import signal

    stop = {"flag": False}
    signal.signal(signal.SIGTERM, lambda *_: stop.__setitem__("flag", True))
    try:
        _spin_while(node, lambda: not stop["flag"] and time.monotonic() < end)
    finally:
        writer.finish()
        fh.close()
        _close(node)
    total = sum(counts.values())
    print(f"mcss record: wrote {total} messages on {sum(1 for v in counts.values() if v)} topics to {path}",
          file=sys.stderr, flush=True)
    return 0


__all__ = ["echo", "goal", "record", "to_plain", "ros2msg_definition"]
