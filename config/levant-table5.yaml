# Levant preset table5 (presets.py): Table 5 lambdas with L = 1: the constants absorb L;
# they imply no single L.
levant_differentiator:
  ros__parameters:
    lipschitz: 1.0
    lambda0: 110.0
    lambda1: 80.0
    lambda2: 50.0
