"""
What the commands share.

The CLI session on the ROS graph, progress bars, summaries and tables, params files.
"""
