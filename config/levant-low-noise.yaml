# Levant preset low-noise (presets.py): Standard gains with L = 1000: less noise in the
# estimate, but only for a correct initial estimate (smaller L loses the closed-loop
# transient).
levant_differentiator:
  ros__parameters:
    lipschitz: 1000.0
    lambda0: 1.1
    lambda1: 1.5
    lambda2: 2.0
