# The SEA of the paper (Table 1), nominal load 1.5 kg. These equal the built-in defaults.
plant:
  motor_inertia_kg_m2: 0.294          # J_m
  link_inertia_kg_m2: 0.345           # J_a with the nominal load
  spring_stiffness_nm_per_rad: 125.478  # K_f
  gravity_torque_nm: 8.856            # G0: gravity torque at q = 90° with the nominal load
  nominal_load_kg: 1.5                # m0
  load_kg: 1.5                        # the true load (emulator and sim only)
  torque_constant_nm_per_permille: 0.094  # K_t, motor side
  viscous_friction_nm_s_per_rad: 4.082    # f_m
  coulomb_friction_nm: 0.0
  current_loop_bandwidth_rad_s: 6000.0    # the drive's current loop (first order)
  substeps: 10                        # RK4 steps per 1 ms control period (10 kHz)
  initial_position_deg: 0.0           # q measured from hanging down
encoders:
  motor_increments_per_rev: 131072    # drive position actual 0x6064 (17 bit)
  link_increments_per_rev: 524288     # CiA 406 link encoder 0x6004 (19 bit)
