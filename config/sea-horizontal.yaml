# The paper's SEA mounted with a horizontal axis: no gravity. RRC's closed loop is then
# exactly q = ω⁴/(s+ω)⁴·q_d (RRC compensates gravity only statically).
plant:
  gravity_torque_nm: 0.0
