# The default spec with the reversal threshold tightened to 0.05 deg: the default actuator
# fails on threshold_deg only (exit status 1). Run: eha_characterize --spec fine_threshold
description: the default spec with a fine reversal threshold, which the default actuator fails
limits:
  # small-amplitude bandwidth and phase lag (the linear regime, above the friction band)
  bandwidth_hz_at_1deg: {min: 3.0}
  f90_hz_at_1deg: {min: 8.0}
  phase_lag_deg_at_1hz_1deg: {max: 25.0}
  phase_lag_deg_at_3hz_1deg: {max: 50.0}
  # large amplitude: the rate limit adds lag
  bandwidth_hz_at_15deg: {min: 3.0}
  phase_lag_deg_at_3hz_15deg: {max: 50.0}
  no_load_rate_deg_s: {min: 250.0}
  stall_torque_nm: {min: 40.0}
  stall_load_positive_nm: {min: 40.0}
  stall_load_negative_nm: {min: 40.0}
  threshold_deg: {max: 0.05}  # the dry friction gives about 0.2 deg on reversal
  resolution_deg: {max: 0.05}
  hysteresis_deg: {max: 0.3}
  step_rise_time_s: {max: 0.1}
  step_overshoot_pct: {max: 5.0}
  step_settling_time_s: {max: 0.2}
  step_steady_state_error_deg: {max: 0.1}
