# How accurate is eha_identify, and are its verdicts right? Each case is one run of the
# identification manoeuvre (config/scenarios/identification.yaml, 18 s) with the
# degradation injected, sensor noise of 1e-4 rad seeded from the sample, written as the
# CSV eha_sim --csv writes and identified from that file alone: the cases of
# docs/prognostics.md, "Accuracy" (each degradation at a degraded and a failed
# magnitude, a jam, a stuck spool, the healthy actuator). A sample passes when every
# verdict is right, the injected degradation is estimated within 5 % of its value
# (relative_error) and the fit explains the run down to the noise (residual at most
# 3e-4 rad): the targets test/health/test_identification.py holds the fit to (which
# allows backlash 10 %). Every estimate and its error are in the store.
#   eha_campaign run identification_accuracy
#   eha_campaign report campaign_results/identification_accuracy
description: identification of single degradations on the manoeuvre, estimates and verdicts
run: identify
scenario: identification
sensor_noise_rad: 1.0e-4
limits:
  relative_error: {max: 0.05}
  residual_rms_rad: {max: 3.0e-4}
seed: 3
chunk_size: 2
grid:
  degradation: [friction_factor=1.0, friction_factor=2.0, friction_factor=4.0,
                leakage_m3_per_s_pa=6e-14, leakage_m3_per_s_pa=2e-13,
                supply_factor=0.85, supply_factor=0.6, valve_bias_a=5e-4,
                valve_bias_a=-1.5e-3, torque_motor_factor=0.8, torque_motor_factor=0.5,
                sensor_bias_rad=5e-3, sensor_bias_rad=-0.012, backlash_rad=3e-3,
                backlash_rad=0.01, jam=true@8.0, spool_stuck=true@9.0]
