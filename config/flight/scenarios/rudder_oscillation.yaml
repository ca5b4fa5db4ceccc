# The coordinated turn with an oscillatory failure of the rudder from 3 s: 0.01 A at
# 1.5 Hz added to its servo current (liquid), seen in the yaw rate.
description: coordinated turn, rudder oscillatory failure 0.01 A at 1.5 Hz from 3 s
config: 737_cruise
duration_s: 12.0
bank: step:25deg@1
pitch: step:1deg@1
faults:
  rudder: [oscillation_hz=1.5@3.0, oscillation_amplitude=0.01@3.0]
