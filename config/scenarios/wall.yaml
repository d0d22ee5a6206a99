# Wall contact: a one-sided wall at 45° with K_e = 1000 N·m/rad during a 0 → 90° step.
plant:
  wall:
    position_deg: 45.0
    stiffness_nm_per_rad: 1000.0
    damping_nm_s_per_rad: 0.0
scenario:
  trajectory: step
  target_deg: 90.0
  duration_s: 3.0
