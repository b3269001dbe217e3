"""
The rclpy nodes: thin wrappers of the core that only move messages, parameters and time.

The topic contract is :mod:`iwip_rise_ros.contract.topics`.
"""
