# The identification manoeuvre (docs/prognostics.md, "The manoeuvre"): 18 s that let
# eha_identify separate friction, leakage, supply loss, valve bias, torque-motor gain,
# sensor bias and backlash. Each part and why:
#  0-1.5 s   rest at 0: the valve bias drifts the angle until the integrator takes it
#  1.5-4 s   +-2 deg steps both ways: the linear loop's speed, i.e. the torque-motor gain
#  4-6.5 s   +-10 deg steps both ways: the slew, flow-limited, and its stops
#  6.5-10.5 s a slow ramp through zero and back, no load: the friction dead band and
#            stick-slip at the reversal, the backlash's dead zone
#  10.5-14.5 s 35 N*m opposing, then -35 N*m, with 3 deg steps: the droop under load
#            (leakage), the pressure near the stall torque (supply), the load's sign
#            change across the backlash
#  14.5-15.5 s into the +30 deg end stop: the measured angle there is the stop plus
#            the sensor bias
#  16-18 s   1 deg bursts at 2 Hz and 6 Hz (whole periods): the loop's phase lag
description: identification manoeuvre (steps both ways, slow ramp, load steps, end stop, bursts)
model: first_order
preset: reversible
duration_s: 18.0
dt_s: 0.001
command: >-
  step:2deg@1.5+step:-4deg@2.5+step:2deg@3.5+step:10deg@4+step:-20deg@5+step:10deg@6+ramp:-2deg@6.5+ramp:4deg@7.5+ramp:-2deg@9.5+step:-2deg@10+step:3deg@11+step:-3deg@12+step:-3deg@13+step:3deg@14+step:35deg@14.5+step:-35deg@15.5+sine:1deg,2@16+sine:-1deg,2@17+sine:1deg,6@17+sine:-1deg,6@18
load: const:35@10.5+const:-70@12.5+const:35@14.5
