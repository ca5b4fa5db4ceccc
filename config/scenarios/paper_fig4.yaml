# The paper's reference test (its Fig. 4): a 20 deg step at t = 0 and, from t = 0.5 s,
# the load TLD = 10*sin(2*pi*2*(t - 0.5)) N*m.
description: 20 deg step at 0 s; 10 N*m 2 Hz sinusoidal load from 0.5 s (paper Fig. 4)
model: first_order
preset: reversible
duration_s: 1.5
dt_s: 0.001
command: step:20deg@0
load: sine:10,2@0.5
