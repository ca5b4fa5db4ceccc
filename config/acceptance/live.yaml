# A short acceptance run for a live node: the step response, the phase lag at 1 deg and
# 3 Hz, the no-load rate and the stall, with shortened holds, so that it runs in seconds
# against eha_node in real time, and in well under a minute under sim time (where every
# change of input costs one acknowledged round trip). The default actuator passes it.
#   eha_node --ros-args -r __ns:=/tab -p record:=false &
#   eha_characterize --spec config/acceptance/live.yaml --target ros --namespace /tab
description: short live acceptance (step, phase lag at 1 deg and 3 Hz, no-load rate, stall)
limits:
  step_rise_time_s: {max: 0.1}
  step_overshoot_pct: {max: 5.0}
  step_settling_time_s: {max: 0.2}
  phase_lag_deg_at_3hz_1deg: {max: 50.0}
  no_load_rate_deg_s: {min: 250.0}
  stall_torque_nm: {min: 40.0}
sequence:
  procedures: [step, frequency, rate, stall]
  step_hold_s: 0.3
  amplitudes_deg: [1]
  frequencies_hz: [3]
  phase_lag_frequencies_hz: [3]
  settle_periods: 1
  settle_min_s: 0.2
  measure_periods: 1
  measure_min_s: 0.3
  rate_hold_s: 0.25
  stall_load_max_nm: 60
  stall_ramp_s: 0.02
  stall_hold_s: 0.1
  stall_recover_s: 0.15
  stall_tolerance: 0.1
