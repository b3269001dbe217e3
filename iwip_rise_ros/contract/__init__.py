"""
The contract between the nodes, the config files and the tools; no ROS import.

``topics``: topic names, types, QoS and joints; ``stamps``: stamp conversions (ns, sec/nanosec,
seconds); ``parameters``: every node parameter (name, default, range, description).
"""
