"""
iwip_rise_ros: observer-based RISE control of the inertia wheel inverted pendulum.

The algorithms (model, plant, disturbances, sensor, differentiators, controllers,
metrics, presets, scenarios, simulation) are plain Python/numpy modules with no ROS
import; ``iwip_rise_ros.nodes`` wraps them in rclpy nodes.
"""
