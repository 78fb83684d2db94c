#!/usr/bin/env python3
"""Print exact pins of every .dist-info distribution in the running venv (the lock for requirements.txt).

The ROS wheels also carry egg-info folders that a raw `pip freeze` lists under fake names
(rclpy==7.1.5, std_msgs==...): those are skipped. Usage: .venv/bin/python tools/lock_requirements.py
"""
import importlib.metadata as md, sys
out = {}
for d in md.distributions():
    p = str(getattr(d, "_path", ""))
    if not p.endswith(".dist-info"):
        continue
    name = d.metadata["Name"]
    if name.lower() in ("pip",):
        continue
    out[name.lower()] = f"{name}=={d.version}"
print("\n".join(sorted(out.values(), key=str.lower)))
