# Load mismatch: the controller assumes 1.5 kg, the link carries 0.75 kg. Step 0 → 90°.
plant:
  load_kg: 0.75
scenario:
  trajectory: step
  target_deg: 90.0
  duration_s: 3.0
