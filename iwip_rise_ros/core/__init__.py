"""
The ROS-free numerical core; imports nothing from ROS or from the other layers.

Model (eq. 28), plant, sensor, disturbances, differentiators (eqs. 22-26), controllers
(RISE eqs. 37-48, SMC), metrics (eqs. 73-76), presets, scenarios, the offline closed loop
and gain tuning.
"""
