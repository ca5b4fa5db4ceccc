# Does every actuator of config/aircraft.yaml built within its manufacturing tolerances
# pass its acceptance test? Each sample is one of the seven actuators (a grid: every
# actuator the same number of times) with its friction, internal leakage and gains drawn
# within the stated tolerances, tested against specs/aircraft.yaml (which all seven pass
# at their nominal values).
#   eha_campaign run aircraft_tolerances          (700 samples: 100 per actuator)
#   eha_campaign report campaign_results/aircraft_tolerances
description: aircraft actuators within friction, leakage and gain tolerances, acceptance
run: acceptance
spec: specs/aircraft.yaml
params_file: aircraft.yaml
samples: 100            # per actuator
seed: 2028
chunk_size: 20
grid:
  actuator: [left_aileron, right_aileron, left_elevator, right_elevator, rudder,
             left_spoiler, right_spoiler]
vary:
  # Seal friction: static -15/+25 %, dynamic -15/+15 % of each actuator's nominal (within
  # these bands TFRd0 <= TFRs0 holds for all seven).
  static_friction_nm: {uniform: [0.85, 1.25], relative: true}
  dynamic_friction_nm: {uniform: [0.85, 1.15], relative: true}
  # Internal cross-port leakage of a new motor: up to 2e-14 m^3/(s*Pa).
  fault.leakage_m3_per_s_pa: {uniform: [0.0, 2.0e-14]}
  # Torque-motor and valve flow gains: 1-sigma 5 % and 4 %.
  torque_motor_gain_nm_per_a: {normal: [1.0, 0.05], relative: true}
  flow_gain_m2_per_s: {normal: [1.0, 0.04], relative: true}
