# The bank doublet with the left aileron jamming at 0.5 s, at neutral, before the first
# bank: the right aileron alone (and the law's integral) must roll the aircraft.
description: bank doublet, the left aileron jams at 0.5 s
config: 737_cruise
duration_s: 12.0
bank: step:20deg@1+step:-40deg@4.5+step:20deg@8
pitch: const:0
faults:
  left_aileron: [jam=true@0.5]
