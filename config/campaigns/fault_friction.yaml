# Where does each acceptance item of the aircraft's actuators fail as the dry friction
# grows (seal wear, contamination)? Every actuator at each friction factor (TFRs0 and
# TFRd0 multiplied by it), against specs/aircraft.yaml; the report's "by
# fault.friction_factor" and fault_map.png show which items fail from which factor.
#   eha_campaign run fault_friction
description: friction growth sweep on the aircraft's actuators, acceptance items
run: acceptance
spec: specs/aircraft.yaml
params_file: aircraft.yaml
seed: 1
chunk_size: 14
grid:
  fault.friction_factor: [1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0]
  actuator: [left_aileron, right_aileron, left_elevator, right_elevator, rudder,
             left_spoiler, right_spoiler]
