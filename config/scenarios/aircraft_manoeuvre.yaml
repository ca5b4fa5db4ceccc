# A manoeuvre of the seven surfaces of config/aircraft.yaml, run by one eha node:
#   eha_sim --scenario aircraft_manoeuvre --plot out/aircraft.png
#   eha_demo --scenario aircraft_manoeuvre      (eha_node --params-file config/aircraft.yaml)
# A roll doublet on the ailerons in opposite senses, a nose-up pitch step on both
# elevators, a rudder sine, then both spoilers deploying as speedbrakes. The loads are
# airloads: a few N*m opposing each deflection (> 0 resists positive rotation), building
# up 0.2 s after it. Model, rate and every parameter come from the params file.
description: roll doublet, pitch step, rudder sine and spoiler deployment on seven surfaces
params_file: aircraft.yaml
duration_s: 3.0
dt_s: 0.001
actuators:
  left_aileron:
    command: step:8deg@0.3+step:-16deg@1.0+step:8deg@1.7
    load: step:2@0.5+step:-4@1.2+step:2@1.9
  right_aileron:
    command: step:-8deg@0.3+step:16deg@1.0+step:-8deg@1.7
    load: step:-2@0.5+step:4@1.2+step:-2@1.9
  left_elevator:
    command: step:-5deg@0.5
    load: step:-3@0.7
  right_elevator:
    command: step:-5deg@0.5
    load: step:-3@0.7
  rudder:
    command: sine:6deg,0.5@0.2
    load: sine:2,0.5@0.2
  left_spoiler:
    command: step:30deg@1.5
    load: step:4@1.7
  right_spoiler:
    command: step:30deg@1.5
    load: step:4@1.7
