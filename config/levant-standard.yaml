# Levant preset standard (presets.py): Levant (2003) gains for n = 2 with L = 1e4 rad/s^3:
# bounds the closed-loop jerk of theta1 under the default RISE and converges fast enough
# from theta1_hat(0) = 0.16 (L = 1000 lets the pendulum fall from that initial estimate
# error).
levant_differentiator:
  ros__parameters:
    lipschitz: 10000.0
    lambda0: 1.1
    lambda1: 1.5
    lambda2: 2.0
