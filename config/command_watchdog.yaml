# Defaults of the command_watchdog node: between a controller and the wheel, steady time.
command_watchdog:
  ros__parameters:
    command_timeout: 0.02
    torque_limit: 5.0
    output: float64
