# Acceptance specification of the primary and secondary flight-control actuators of
# config/aircraft.yaml, which every one of them passes at its nominal parameters: the
# small-signal limits are a surface actuator's (looser than the trim tab's of
# config/acceptance/default.yaml, for the rudder's softer loop), the rate, stall and
# step limits the same. Used by config/campaigns/aircraft_tolerances.yaml and the
# fault sweeps (eha_campaign run aircraft_tolerances).
description: flight-control surface actuators of config/aircraft.yaml, acceptance
limits:
  bandwidth_hz_at_1deg: {min: 2.0}
  f90_hz_at_1deg: {min: 6.0}
  phase_lag_deg_at_1hz_1deg: {max: 35.0}
  phase_lag_deg_at_3hz_1deg: {max: 65.0}
  bandwidth_hz_at_15deg: {min: 3.0}
  phase_lag_deg_at_3hz_15deg: {max: 50.0}
  no_load_rate_deg_s: {min: 250.0}
  stall_torque_nm: {min: 40.0}
  stall_load_positive_nm: {min: 40.0}
  stall_load_negative_nm: {min: 40.0}
  threshold_deg: {max: 0.45}
  resolution_deg: {max: 0.05}
  hysteresis_deg: {max: 0.5}
  step_rise_time_s: {max: 0.13}
  step_overshoot_pct: {max: 5.0}
  step_settling_time_s: {max: 0.2}
  step_steady_state_error_deg: {max: 0.1}
# The sequence of a campaign: the amplitudes and phase-lag frequencies the limits need,
# ten dwell frequencies and fourteen threshold steps (a quarter of the default sequence).
sequence:
  amplitudes_deg: [1.0, 15.0]
  frequencies_hz: [0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0, 12.0, 15.0]
  threshold_steps_deg: [0.005, 0.01, 0.02, 0.03, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4,
                        0.45, 0.5]
