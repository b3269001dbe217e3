# Levant preset standard-3 (presets.py): The other standard n = 2 set, lambda2 = 3, L =
# 1e4.
levant_differentiator:
  ros__parameters:
    lipschitz: 10000.0
    lambda0: 1.1
    lambda1: 1.5
    lambda2: 3.0
