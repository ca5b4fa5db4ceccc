# Full-rate slew into the +30 deg end stop, then back into the -30 deg stop.
description: slew into both end stops under a 5 N*m opposing load
model: first_order
preset: reversible
duration_s: 2.0
dt_s: 0.001
command: step:40deg@0+step:-80deg@1
load: const:5
