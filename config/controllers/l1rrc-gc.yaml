# L1-RRC with gravity compensation: the nominal gravity is fed forward as in RRC and known to
# the state predictor, so the adaptation learns only the load mismatch.
controller:
  kind: l1rrc-gc
  period_s: 0.001
  dob_bandwidth_rad_s: 500.0
  l1:
    filter_T_s: 0.01
    adaptive_gain: 10.0
