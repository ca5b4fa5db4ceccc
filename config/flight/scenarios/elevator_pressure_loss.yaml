# The pitch steps with both elevators losing 90 % of their supply pressure at 0.5 s:
# their rate and stall torque fall, the pitch tracking degrades.
description: pitch steps, both elevators lose 90 % supply pressure at 0.5 s
config: 737_cruise
duration_s: 10.0
bank: const:0
pitch: step:3deg@1+step:-3deg@5.5
faults:
  left_elevator: [supply_factor=0.1@0.5]
  right_elevator: [supply_factor=0.1@0.5]
