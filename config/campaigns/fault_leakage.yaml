# Where does each acceptance item of the aircraft's actuators fail as the internal
# cross-port leakage grows (worn motor seals: flow Ql = Cl*P12 bypassing the motor)?
# Every actuator at each leakage coefficient, against specs/aircraft.yaml.
#   eha_campaign run fault_leakage
description: internal leakage sweep on the aircraft's actuators, acceptance items
run: acceptance
spec: specs/aircraft.yaml
params_file: aircraft.yaml
seed: 1
chunk_size: 14
grid:
  fault.leakage_m3_per_s_pa: [0.0, 1.0e-14, 3.0e-14, 1.0e-13, 3.0e-13, 1.0e-12, 3.0e-12]
  actuator: [left_aileron, right_aileron, left_elevator, right_elevator, rudder,
             left_spoiler, right_spoiler]
