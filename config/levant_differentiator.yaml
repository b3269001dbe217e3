# Defaults of the levant_differentiator node: Levant preset 'standard', implicit scheme,
# sim time from the plant.
levant_differentiator:
  ros__parameters:
    use_sim_time: true
    method: levant
    lipschitz: 10000.0
    lambda0: 1.1
    lambda1: 1.5
    lambda2: 2.0
    use_initial_estimate: false
    initial_estimate: 0.16
    realtime_priority: 0
    cpu: -1
