# Sinusoidal command tracking with a constant aiding load: friction stick-slip at reversals.
description: 5 deg 1 Hz sinusoidal command, -3 N*m aiding load
model: first_order
preset: reversible
duration_s: 3.0
dt_s: 0.001
command: sine:5deg,1@0
load: const:-3
