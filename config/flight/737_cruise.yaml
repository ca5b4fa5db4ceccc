# The aircraft loop: the jsbsim wheel's 737 at cruise on the seven actuators of
# config/aircraft.yaml (eha_flight, eha_fdm, eha_autopilot read it; docs/flight.md).
# SI units but where a key names its unit.
description: 737 at 30 000 ft, 750 ft/s (Mach 0.75), trimmed level, seven EHAs
aircraft: '737'
initial_conditions: cruise_init     # the aircraft's own initialisation file
trim: 1                             # JSBSim's full trim
rate: 1000.0                        # the loop's step [Hz]: the actuators' rate (lock-step)
fdm_rate: 120.0                     # the FDM's rate in real-time mode [Hz]
actuators_file: aircraft.yaml       # the eha node's params file: the actuators flying it
# The FCS channels that would overwrite the surfaces; they trim the aircraft, then stop.
gated_channels: [Pitch, Roll, Yaw, Flight Spoilers]
# Each surface property = its trimmed value + sum of weight * (ratio * actuator angle).
# The 737's aerodynamics reads only fcs/left-aileron-pos-rad for roll: the mean of the two
# ailerons' differential deflection. Its spoilers act only as speed brakes (drag and lift,
# fcs/speedbrake-pos-norm, 0..1): the mean spoiler deflection over 45 deg.
surfaces:
  fcs/left-aileron-pos-rad: {left_aileron: 0.5, right_aileron: -0.5}
  fcs/elevator-pos-rad: {left_elevator: 0.5, right_elevator: 0.5}
  fcs/rudder-pos-rad: {rudder: 1.0}
  fcs/speedbrake-pos-norm: {left_spoiler: 0.6366197723675814, right_spoiler: 0.6366197723675814}
# Hinge moments H = qbar*S*c*(ch0 + ch_alpha*alpha + ch_delta*delta), delta = ratio*angle;
# TLD = -ratio*H. S*c is the surface's scaled to the emulated actuators (stall torque
# Disp*PSR = 41.4 N*m): a full deflection near 12.5 kPa (the cruise's qbar, 12.0 kPa)
# approaches stall, as on the aircraft. incidence: the local angle (the fin sees -beta).
hinge:
  left_aileron: {ratio: 1.0, area_m2: 0.1, chord_m: 0.12, ch0: 0.0, ch_alpha_per_rad: -0.3,
                 ch_delta_per_rad: -0.55, incidence: aero/alpha-rad}
  right_aileron: {ratio: 1.0, area_m2: 0.1, chord_m: 0.12, ch0: 0.0, ch_alpha_per_rad: -0.3,
                  ch_delta_per_rad: -0.55, incidence: aero/alpha-rad}
  left_elevator: {ratio: 1.0, area_m2: 0.1, chord_m: 0.11, ch0: 0.0, ch_alpha_per_rad: -0.25,
                  ch_delta_per_rad: -0.5, incidence: aero/alpha-rad}
  right_elevator: {ratio: 1.0, area_m2: 0.1, chord_m: 0.11, ch0: 0.0, ch_alpha_per_rad: -0.25,
                   ch_delta_per_rad: -0.5, incidence: aero/alpha-rad}
  rudder: {ratio: 1.0, area_m2: 0.1, chord_m: 0.11, ch0: 0.0, ch_alpha_per_rad: -0.25,
           ch_delta_per_rad: -0.5, incidence: -aero/beta-rad}
  left_spoiler: {ratio: 1.0, area_m2: 0.1, chord_m: 0.095, ch0: 0.0, ch_alpha_per_rad: 0.0,
                 ch_delta_per_rad: -0.4, incidence: aero/alpha-rad}
  right_spoiler: {ratio: 1.0, area_m2: 0.1, chord_m: 0.095, ch0: 0.0, ch_alpha_per_rad: 0.0,
                  ch_delta_per_rad: -0.4, incidence: aero/alpha-rad}
# The example law (eha_ros.flight.law; docs/flight.md): gains in rad per rad, rad/(rad*s),
# rad per rad/s; k_ay in rad per m/s^2.
law:
  rate_hz: 100.0
  roll_axis: fcs/left-aileron-pos-rad
  pitch_axis: fcs/elevator-pos-rad
  yaw_axis: fcs/rudder-pos-rad
  roll_kp: 2.5
  roll_ki: 0.15
  roll_kd: 1.0
  pitch_kp: 6.0
  pitch_ki: 1.5
  pitch_kd: 1.2
  yaw_k_ay: 0.02
  yaw_k_r: 1.5
  yaw_washout_s: 2.0
  aileron_limit_rad: 0.35
  elevator_limit_rad: 0.3
  rudder_limit_rad: 0.3
  integral_limit_rad_s: 0.5
