# The paper's Fig. 4 test on the irreversible (self-locking) actuator.
description: paper Fig. 4 test, irreversible preset (EtOJ 0.383, EtAJ -0.598)
model: first_order
preset: irreversible
duration_s: 1.5
dt_s: 0.001
command: step:20deg@0
load: sine:10,2@0.5
