# L1-adaptive RRC (eq. 7–17), D(s) = 1/(s(Ts+1)³) with T = 0.01 s, K_a = 10 (C(s) mean delay 0.1 s).
controller:
  kind: l1rrc
  period_s: 0.001
  dob_bandwidth_rad_s: 500.0
  l1:
    filter_T_s: 0.01
    adaptive_gain: 10.0               # stable iff K_a < 8/(9T)
