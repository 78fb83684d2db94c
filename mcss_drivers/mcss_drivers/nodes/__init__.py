"""rclpy nodes of mcss_drivers (thin: parameters, message conversion, sockets; the logic is in
:mod:`mcss_drivers.driver_core`). Executables: motion_card_driver, tension_sensor_driver, object_tracker,
obstacle_tracker (the fake rig, :mod:`mcss_drivers.fake.process`, is not a ROS node)."""
