# Load mismatch: the controller assumes 1.5 kg, the link carries 2.25 kg. Step 0 → 90°.
plant:
  load_kg: 2.25
scenario:
  trajectory: step
  target_deg: 90.0
  duration_s: 3.0
