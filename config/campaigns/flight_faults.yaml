# How does a fault of the left aileron in flight degrade the bank tracking, by its
# magnitude and its onset? The bank doublet (+20, -20 deg, level; 12 s at cruise) flown
# offline on the seven actuators with the left aileron jamming, or losing its supply
# pressure (PSR multiplied by the factor), at an onset, on a grid of both. Limits: the
# settled bank error (the largest over the last second of each hold of the reference)
# at most 2 deg, and the bank error's RMS at most 13 deg (the healthy flight's is about
# 12: the doublet's steps count in it). A jam with a supply loss flies as the jam
# alone (the jammed actuator moves no more); fault_map.png draws each fault with the
# other healthy.
#   eha_campaign run flight_faults
#   eha_campaign report campaign_results/flight_faults
description: left aileron jam or supply loss x onset in a bank doublet, bank tracking
run: flight
scenario: bank_doublet
limits:
  bank_settled_error_deg: {max: 2.0}
  bank_rms_error_deg: {max: 13.0}
seed: 1
chunk_size: 8
grid:
  left_aileron.fault.jam: [false, true]
  left_aileron.fault.supply_factor: [1.0, 0.5, 0.3, 0.2, 0.1, 0.05, 0.02, 0.0]
  fault.onset_s: [0.5, 1.5, 3.0, 4.5, 6.0, 7.5, 9.0, 10.5]
