"""
The contract between the nodes, the config files and the tools; no ROS import.

``topics``: topic names, types, QoS and joints.
"""
