# Step 0 → 90° at the nominal load, 3 s.
scenario:
  trajectory: step
  start_deg: 0.0
  target_deg: 90.0
  duration_s: 3.0
