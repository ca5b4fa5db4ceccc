# Where does each acceptance item of the aircraft's actuators fail as the supply
# pressure drops (a failing pump, a leak upstream: PSR multiplied by the factor)? Every
# actuator at each supply factor, against specs/aircraft.yaml.
#   eha_campaign run fault_supply
description: supply pressure loss sweep on the aircraft's actuators, acceptance items
run: acceptance
spec: specs/aircraft.yaml
params_file: aircraft.yaml
seed: 1
chunk_size: 14
grid:
  fault.supply_factor: [1.0, 0.98, 0.96, 0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2]
  actuator: [left_aileron, right_aileron, left_elevator, right_elevator, rudder,
             left_spoiler, right_spoiler]
