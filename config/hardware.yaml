# The hardware profile of launch/hardware.launch.py, loaded after config/<node>.yaml: wall
# time against the stamps of joint_state_broadcaster (no /clock), and the command as a
# JointGroupEffortController takes it. The joint names are arguments of the launch file.
levant_differentiator:
  ros__parameters:
    use_sim_time: false
rise_controller:
  ros__parameters:
    use_sim_time: false
smc_controller:
  ros__parameters:
    use_sim_time: false
adaptive_rise_controller:
  ros__parameters:
    use_sim_time: false
command_watchdog:
  ros__parameters:
    use_sim_time: false
    output: float64_multi_array
