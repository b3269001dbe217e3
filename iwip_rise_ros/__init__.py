"""
iwip_rise_ros: observer-based RISE control of the inertia wheel inverted pendulum.

Layers, each importing only from those listed before it (test/test_layers.py):

- ``contract``: topic names, types, QoS, joints, stamps and the parameter tables; no ROS
  import;
- ``core``: model, plant, sensor, disturbances, differentiators, controllers, metrics,
  presets, scenarios, the offline simulation and tuning; plain numpy, no ROS;
- ``recording``: rosbag2 bags (read, write, recover) and figures, through rosbags;
- ``nodes``: the rclpy nodes, thin wrappers of the core;
- ``tools``: the ``iwip`` command line, one module a command.
"""
