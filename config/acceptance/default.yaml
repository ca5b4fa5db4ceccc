# Acceptance specification that the default actuator (eha_ros defaults, reversible preset)
# passes: the limits of a small trim-tab actuator. Run: eha_characterize --spec default
description: small trim-tab EHA acceptance, which the default actuator passes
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
  threshold_deg: {max: 0.25}
  resolution_deg: {max: 0.05}
  hysteresis_deg: {max: 0.3}
  step_rise_time_s: {max: 0.1}
  step_overshoot_pct: {max: 5.0}
  step_settling_time_s: {max: 0.2}
  step_steady_state_error_deg: {max: 0.1}
