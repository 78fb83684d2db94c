# syntax=docker/dockerfile:1
# MCSS on ROS 2 Jazzy: Ubuntu 24.04 (noble), ROS 2 from apt, Python 3.12. Build from the repository root:
#   docker build -f docker/Dockerfile -t mcss:jazzy .
# (docker/Dockerfile.dockerignore keeps the venv, ros2_ws/ and results out of the context.) The image runs
# the whole graph with the fake rig by default: ros2 launch mcss_control bringup.launch.py; docker/compose.yaml
# splits it the way a lab runs it. See docker/README.md for what was and was not exercised.
FROM ros:jazzy-ros-base-noble

SHELL ["/bin/bash", "-o", "pipefail", "-c"]
ENV DEBIAN_FRONTEND=noninteractive

# Everything the package.xml files name, from apt (test/test_deployment.py checks that every build, exec
# and plain dependency there is installed here or by pip below). numpy, scipy and PyYAML are Ubuntu's
# (1.26.4, 1.11.4, 6.0.1): the apt ROS packages are built against that numpy, so pip must not replace it.
# Not version-pinned: the ROS apt repository serves only the newest build of each package.
# hadolint ignore=DL3008
RUN apt-get update \
 && apt-get install -y --no-install-recommends \
      python3-colcon-common-extensions \
      python3-numpy \
      python3-pip \
      python3-scipy \
      python3-yaml \
      ros-jazzy-action-msgs \
      ros-jazzy-ament-cmake \
      ros-jazzy-ament-index-python \
      ros-jazzy-builtin-interfaces \
      ros-jazzy-diagnostic-msgs \
      ros-jazzy-geometry-msgs \
      ros-jazzy-launch \
      ros-jazzy-launch-ros \
      ros-jazzy-nav-msgs \
      ros-jazzy-rcl-interfaces \
      ros-jazzy-rclpy \
      ros-jazzy-ros2cli-common-extensions \
      ros-jazzy-rosidl-default-generators \
      ros-jazzy-rosidl-default-runtime \
      ros-jazzy-sensor-msgs \
      ros-jazzy-std-msgs \
      ros-jazzy-std-srvs \
      ros-jazzy-visualization-msgs \
 && rm -rf /var/lib/apt/lists/*

# pip-only dependencies at the exact pins of requirements.txt: python-fcl (package.xml python3-fcl: no
# Ubuntu package and no rosdep key), mcap, mcap-ros2-support, lz4, zstandard (`mcss record`) and mujoco-core
# (package.xml python3-mujoco: the fake rig's physics plant; no Ubuntu package).
# Ubuntu 24.04 marks its Python externally managed (PEP 668): these go to /usr/local with
# --break-system-packages, and --no-deps so that pip cannot pull a second numpy over apt's.
COPY requirements.txt /tmp/mcss/requirements.txt
RUN grep -E '^(python-fcl|mcap|mcap-ros2-support|lz4|zstandard|mujoco-core)==' /tmp/mcss/requirements.txt > /tmp/mcss/pip-only.txt \
 && test "$(wc -l < /tmp/mcss/pip-only.txt)" -eq 6 \
 && python3 -m pip install --no-cache-dir --break-system-packages --no-deps -r /tmp/mcss/pip-only.txt \
 && python3 -c "import fcl, mcap, mcap_ros2, mujoco, numpy, scipy, yaml; print('numpy', numpy.__version__, 'scipy', scipy.__version__)" \
 && rm -rf /tmp/mcss

# The workspace: the six packages from their own package files, built with colcon as on a lab machine.
WORKDIR /opt/mcss
COPY mcss_msgs src/mcss_msgs
COPY mcss_core src/mcss_core
COPY mcss_ros src/mcss_ros
COPY mcss_planning src/mcss_planning
COPY mcss_control src/mcss_control
COPY mcss_drivers src/mcss_drivers
COPY config/fastdds_profile.xml /opt/mcss/fastdds_profile.xml
RUN . /opt/ros/jazzy/setup.bash \
 && colcon build --base-paths src --build-base /tmp/mcss-build --install-base /opt/mcss/install \
      --event-handlers console_cohesion+ --cmake-args -DBUILD_TESTING=OFF \
 && rm -rf /tmp/mcss-build /opt/mcss/log

# A non-root user (Ubuntu 24.04 images ship a user `ubuntu` with uid 1000: it makes room for `mcss`).
# Give it your uid (--build-arg MCSS_UID=$(id -u)) to share bind mounts and Fast DDS shared memory with
# the host. The stability-map cache of the global planner lives in ~/.cache/mcss (a volume in compose).
ARG MCSS_UID=1000
RUN if id -u ubuntu >/dev/null 2>&1; then userdel --remove ubuntu; fi \
 && useradd --create-home --uid "${MCSS_UID}" --shell /bin/bash mcss \
 && mkdir -p /home/mcss/.cache/mcss /home/mcss/.ros/log \
 && chown -R mcss:mcss /home/mcss/.cache /home/mcss/.ros
COPY docker/entrypoint.sh /usr/local/bin/mcss-entrypoint

# DDS stays on this machine unless the deployment says otherwise (compose: SUBNET for a lab LAN).
ENV ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
    FASTRTPS_DEFAULT_PROFILES_FILE=/opt/mcss/fastdds_profile.xml \
    ROS_LOG_DIR=/home/mcss/.ros/log \
    MCSS_CACHE_DIR=/home/mcss/.cache/mcss
USER ${MCSS_UID}
WORKDIR /home/mcss
ENTRYPOINT ["/usr/local/bin/mcss-entrypoint"]
CMD ["ros2", "launch", "mcss_control", "bringup.launch.py"]
