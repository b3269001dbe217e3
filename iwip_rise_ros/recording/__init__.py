"""What a run leaves behind: rosbag2 bags (read, write, recover) and figures; no rclpy."""
