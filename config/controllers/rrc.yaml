# Resonance-ratio control with disturbance observer (eq. 2–3). Gains follow from the plant:
# K_p = K_f/J_a, K_r = 4/J_a, K_v = 4ω, ω = √(K_f/J_a).
controller:
  kind: rrc
  period_s: 0.001
  dob_bandwidth_rad_s: 500.0          # g_ob
