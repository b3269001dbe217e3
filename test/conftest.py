"""
Session-wide test settings: a private ROS_DOMAIN_ID and localhost-only discovery.

Set before any test imports rclpy, so every node and child process of this test
session talks only to the others of this session.
"""
import os

os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
