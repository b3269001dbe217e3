# Defaults of the visualizer node: the system drawn on markers, wall time.
visualizer:
  ros__parameters:
    system: iwip
    rate: 30.0
    frame_id: iwip
    torque_limit: 5.0
    state_timeout: 0.1
    unactuated_joint: pendulum_joint
    actuated_joint: wheel_joint
