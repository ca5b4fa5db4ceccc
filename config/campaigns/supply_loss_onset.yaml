# When does a supply loss during the paper's test case (a 20 deg step, then a 10 N*m
# 2 Hz load from 0.5 s) make the actuator lose its position? A grid of supply factors
# and onsets; the limit is a tracking error of at most 2 deg once the step is over.
# The report's fault_map.png is the supply factor x onset, coloured by the outcome.
#   eha_campaign run supply_loss_onset
description: supply loss x onset during the paper's case, tracking error
run: scenario
scenario: paper_fig4
limits:
  peak_error_rad: {max: 0.0349}     # 2 deg
seed: 1
chunk_size: 50
grid:
  fault.supply_factor: [1.0, 0.5, 0.3, 0.25, 0.22, 0.2, 0.18, 0.16, 0.14, 0.12, 0.1]
  fault.onset_s: [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.2, 1.4]
