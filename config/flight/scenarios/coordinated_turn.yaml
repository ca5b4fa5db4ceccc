# A coordinated turn: roll to 25 deg and hold it, the pitch raised 1 deg to hold height;
# the rudder keeps the lateral acceleration at zero.
description: coordinated turn at 25 deg of bank, pitch +1 deg
config: 737_cruise
duration_s: 12.0
bank: step:25deg@1
pitch: step:1deg@1
