"""Session-wide test environment: DDS on loopback only, a random ROS domain and a random motion-card
key per session.

Set before any test module imports rclpy, so that every node in this session, and every child process
it starts (they inherit os.environ), uses the same private domain and never discovers other runs.
"""
import os
import random
import tempfile

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
if "MCSS_TEST_DOMAIN_ID" not in os.environ:
    # Fast DDS domain ids must keep the derived UDP ports below 65535: 0..232; avoid 0 (the default).
    os.environ["MCSS_TEST_DOMAIN_ID"] = str(random.SystemRandom().randint(1, 200))
os.environ["ROS_DOMAIN_ID"] = os.environ["MCSS_TEST_DOMAIN_ID"]
os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="mcss-roslog-"))
# The motion cards' HMAC key (no default exists): a fresh random one per session, inherited by every
# driver and emulator the tests start. A test that needs "no key" removes it from a child's env.
os.environ["MCSS_MOTION_CARD_KEY"] = os.urandom(32).hex()

# The repository folders mcss_core/ etc. share their names with the Python packages inside them.
# Under --import-mode=importlib pytest would otherwise register those folders as stand-in packages
# while collecting <pkg>/test/, shadowing the real (installed) packages: import the real ones first.
import mcss_control  # noqa: E402,F401
import mcss_core  # noqa: E402,F401
import mcss_drivers  # noqa: E402,F401
import mcss_planning  # noqa: E402,F401
import mcss_ros  # noqa: E402,F401
