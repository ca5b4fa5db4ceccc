# Pitch steps at cruise: +3 deg then back to the trimmed pitch, wings level.
description: pitch steps +3 deg and back at cruise, wings level
config: 737_cruise
duration_s: 10.0
bank: const:0
pitch: step:3deg@1+step:-3deg@5.5
