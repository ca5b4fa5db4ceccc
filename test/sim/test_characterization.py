"""The acceptance procedures against analytic limits derived from the parameters.

Every expected value is computed here from the raw parameter fields (paper symbols in
the comments), never taken from the procedures' own output:

- no-load rate ``(Disp*GP*XSM - TFRd0)/Ceq`` both ways;
- stall torque ``Disp*PSR`` (the motor torque developed while holding), and the load
  the actuator can no longer hold: ``Disp*PSR`` without friction, and with friction
  ``(Disp*PSR + TFRd0)/EtAJ``: the ramped load yields the actuator slowly before the
  pressure saturates, so the friction at failure is the dynamic level, aiding the motion
  (``FR = TFRd0 + (1 - EtAJ)*TLD``); self-locking (EtAJ <= 0) never fails;
- with Ki = 0: the approach stops at the friction offset ``TFRd0/L`` with
  ``L = Disp*GP*(GM/KFB)*Kp`` [N*m/rad], so a reversing step must exceed
  ``(TFRs0 + TFRd0)/L`` to move it (the threshold), and the slow triangle's loop is
  ``2*(TFRd0/L + v/K)`` wide (friction offset plus ramp lag v/K each way);
- the phase lag grows with amplitude once the command's peak speed exceeds the slew
  rate, and not below;
- the frictionless 5 deg step against the second-order closed loop's rise time.
"""

import math

from eha_ros import preset
from eha_ros.sim.characterization import (BYTES_PER_SAMPLE, MAX_SEGMENT_BYTES, run_sequence,
                                          Sequence, SequenceError)
from eha_ros.sim.characterization_target import ModelTarget
import pytest

DEG = math.pi / 180.0


def _ceq(p):
    return p.motor_damping_nm_s_per_rad + (p.pressure_gain_pa_per_m / p.flow_gain_m2_per_s
                                           * p.displacement_m3_per_rad ** 2)


def _stiffness(p):
    """L = Disp*GP*GSV*Kp [N*m/rad]: motor torque at rest per rad of error (no integrator)."""
    return (p.displacement_m3_per_rad * p.pressure_gain_pa_per_m * p.torque_motor_gain_nm_per_a
            / p.feedback_stiffness_nm_per_m * p.kp_a_per_rad)


def _run(params, **sequence):
    return run_sequence(ModelTarget('first_order', params), Sequence(**sequence))


def test_no_load_rate_both_ways_equals_the_slew_rate_within_1_percent():
    p = preset('reversible')
    slew = (p.displacement_m3_per_rad * p.pressure_gain_pa_per_m * p.spool_max_m
            - p.dynamic_friction_nm) / _ceq(p) / DEG
    assert slew == pytest.approx(283.4, abs=0.1)
    figures = _run(p, procedures=('rate',)).figures
    assert figures['rate_positive_deg_s'].value == pytest.approx(slew, rel=0.01)
    assert figures['rate_negative_deg_s'].value == pytest.approx(slew, rel=0.01)
    assert figures['no_load_rate_deg_s'].value == min(figures['rate_positive_deg_s'].value,
                                                      figures['rate_negative_deg_s'].value)


def test_stall_without_friction_equals_disp_times_psr_within_1_percent():
    p = preset('reversible', static_friction_nm=0.0, dynamic_friction_nm=0.0,
               opposing_efficiency=1.0, aiding_efficiency=1.0)
    stall = p.displacement_m3_per_rad * p.supply_pressure_pa
    figures = _run(p, procedures=('stall',)).figures
    assert figures['stall_torque_nm'].value == pytest.approx(stall, rel=0.01)
    assert figures['stall_load_positive_nm'].value == pytest.approx(stall, rel=0.01)
    assert figures['stall_load_negative_nm'].value == pytest.approx(stall, rel=0.01)


def test_stall_with_friction_adds_the_aiding_dynamic_friction():
    p = preset('reversible')
    stall = p.displacement_m3_per_rad * p.supply_pressure_pa
    failing_load = (stall + p.dynamic_friction_nm) / p.aiding_efficiency
    figures = _run(p, procedures=('stall',)).figures
    assert figures['stall_torque_nm'].value == pytest.approx(stall, rel=0.01)
    for direction in ('positive', 'negative'):
        figure = figures[f'stall_load_{direction}_nm']
        assert figure.bound == ''
        assert figure.value == pytest.approx(failing_load, rel=0.01)


def test_self_locking_actuator_is_never_back_driven():
    p = preset('irreversible')
    figures = _run(p, procedures=('stall',), stall_load_max_nm=200.0).figures
    assert figures['stall_load_positive_nm'].bound == '>'
    assert figures['stall_load_positive_nm'].value == 200.0
    assert figures['stall_load_negative_nm'].bound == '>'
    # Friction holds it, but pushing on against the load takes the motor to its limit.
    assert figures['stall_torque_nm'].value == pytest.approx(
        p.displacement_m3_per_rad * p.supply_pressure_pa, rel=0.01)


def test_reversal_threshold_is_static_plus_dynamic_friction_over_the_loop_stiffness():
    p = preset('reversible', ki_a_per_rad_s=0.0)
    stiffness = _stiffness(p)
    offset = p.dynamic_friction_nm / stiffness / DEG
    threshold = (p.static_friction_nm + p.dynamic_friction_nm) / stiffness / DEG
    assert threshold == pytest.approx(0.2076, abs=1e-4)
    steps = (0.1, 0.19, 0.2, 0.205, 0.21, 0.22, 0.3)
    results = _run(p, procedures=('threshold',), threshold_steps_deg=steps)
    for row in results.threshold['reversal']:
        # approached from above: at rest short of 0 by the friction offset
        assert row['residual_before_deg'] == pytest.approx(-offset, rel=0.01)
        assert row['moved'] == (row['step_deg'] > threshold), row
    assert results.figures['threshold_deg'].value == 0.21
    # In the same direction the actuator is still creeping: the smallest step moves it.
    assert all(row['moved'] for row in results.threshold['same_direction'])
    assert results.figures['resolution_deg'].bound == '<'


def test_hysteresis_width_is_twice_the_friction_offset_plus_the_ramp_lag():
    p = preset('reversible', ki_a_per_rad_s=0.0)
    amplitude, period = 2.0, 10.0
    k = _stiffness(p) / _ceq(p)  # loop gain K [1/s]
    ramp = 4.0 * amplitude / period  # deg/s
    width = 2.0 * (p.dynamic_friction_nm / _stiffness(p) / DEG + ramp / k)
    figures = _run(p, procedures=('hysteresis',), hysteresis_amplitude_deg=amplitude,
                   hysteresis_period_s=period).figures
    assert figures['hysteresis_deg'].value == pytest.approx(width, rel=0.02)


def test_phase_lag_grows_with_amplitude_only_beyond_the_slew_rate():
    p = preset('reversible', static_friction_nm=0.0, dynamic_friction_nm=0.0)
    slew = (p.displacement_m3_per_rad * p.pressure_gain_pa_per_m * p.spool_max_m) / _ceq(p)
    small, large = 1.0, 25.0
    frequencies = (1.0, 5.0, 10.0)
    results = _run(p, procedures=('frequency',), amplitudes_deg=(small, large),
                   frequencies_hz=frequencies)
    for i, f in enumerate(frequencies):
        peak_speed = 2.0 * math.pi * f * large * DEG
        lag_small = -results.frequency[small]['phase_deg'][i]
        lag_large = -results.frequency[large]['phase_deg'][i]
        if peak_speed < slew:
            assert lag_large == pytest.approx(lag_small, abs=0.1), f
        else:
            assert peak_speed > 2.5 * slew
            assert lag_large > lag_small + 5.0, f


def test_frictionless_step_rise_time_matches_the_second_order_loop():
    p = preset('reversible', static_friction_nm=0.0, dynamic_friction_nm=0.0,
               ki_a_per_rad_s=0.0)
    tau = p.flapper_stiffness_nm_per_m / (p.spool_rate_gain_per_s
                                          * p.feedback_stiffness_nm_per_m)
    k = _stiffness(p) / _ceq(p)
    root = math.sqrt(1.0 - 4.0 * tau * k)
    p1, p2 = (1.0 - root) / (2.0 * tau), (1.0 + root) / (2.0 * tau)

    def time_at(level):
        low, high = 0.0, 5.0
        for _ in range(100):
            t = 0.5 * (low + high)
            value = 1.0 - (p2 * math.exp(-p1 * t) - p1 * math.exp(-p2 * t)) / (p2 - p1)
            low, high = (t, high) if value < level else (low, t)
        return low

    figures = _run(p, procedures=('step',), step_deg=5.0, step_settling_band=0.05).figures
    # 3 %: the 1 ms sampling of the loop against its 79 ms rise time.
    assert figures['step_rise_time_s'].value == pytest.approx(time_at(0.9) - time_at(0.1),
                                                              rel=0.03)
    assert figures['step_settling_time_s'].value == pytest.approx(time_at(0.95), abs=0.003)
    assert figures['step_overshoot_pct'].value == 0.0  # overdamped (two real poles)
    assert figures['step_steady_state_error_deg'].value < 1e-3


def test_whole_default_sequence_runs_offline_and_measures_every_figure():
    results = _run(preset('reversible'))
    names = set(results.figures)
    assert {'bandwidth_hz_at_1deg', 'f90_hz_at_15deg', 'phase_lag_deg_at_3hz_0.2deg',
            'no_load_rate_deg_s', 'stall_torque_nm', 'threshold_deg', 'resolution_deg',
            'hysteresis_deg', 'step_settling_time_s'} <= names
    assert all(figure.value is not None for figure in results.figures.values())
    # Below the friction band the small amplitude responds far less (dead band).
    assert (results.figures['bandwidth_hz_at_0.2deg'].value
            < 0.5 * results.figures['bandwidth_hz_at_1deg'].value)


def test_sequence_rejects_unknown_and_bad_settings():
    with pytest.raises(SequenceError, match="unknown setting 'amplitude'"):
        Sequence.from_dict({'amplitude': 1.0})
    with pytest.raises(SequenceError, match='procedures: unknown'):
        Sequence.from_dict({'procedures': ['rate', 'bode']})
    with pytest.raises(SequenceError, match='frequencies_hz: must be > 0'):
        Sequence.from_dict({'frequencies_hz': [1.0, -2.0]})
    assert Sequence.from_dict({'amplitudes_deg': 2}).amplitudes_deg == (2.0,)


@pytest.mark.parametrize('settings, dt, setting, message', [
    ({'frequencies_hz': (1.0, 500.0)}, 1e-3, 'frequencies_hz',
     '500 Hz is not below the Nyquist frequency 500 Hz of dt 0.001 s'),
    ({'phase_lag_frequencies_hz': (60.0,)}, 0.01, 'phase_lag_frequencies_hz',
     '60 Hz is not below the Nyquist frequency 50 Hz'),
    ({'frequencies_hz': (1e-9,)}, 1e-3, 'frequencies_hz', 'the limit is 1 GiB'),
    ({'hysteresis_period_s': 1e4}, 1e-3, 'hysteresis_period_s', 'the limit is 1 GiB'),
    ({'step_hold_s': 1e4, 'procedures': ('step',)}, 1e-3, 'step_hold_s', 'the limit'),
    ({'measure_periods': 0.1, 'measure_min_s': 1e-3, 'frequencies_hz': (200.0,)}, 1e-3,
     'frequencies_hz', 'the fit at 200 Hz has 5 samples'),
    ({'rate_window_s': 0.5}, 1e-3, 'rate_hold_s', 'must exceed its 0.5 s window'),
    ({'threshold_settle_s': 0.1}, 1e-3, 'threshold_settle_s', 'must exceed its 0.1 s window'),
])
def test_a_sequence_the_step_cannot_measure_or_hold_is_refused(settings, dt, setting,
                                                               message):
    sequence = Sequence.from_dict(settings)
    with pytest.raises(SequenceError, match=message) as raised:
        sequence.check(dt)
    assert raised.value.setting == setting
    # run_sequence refuses it too, before playing anything.
    target = ModelTarget('first_order', preset('reversible'), dt)
    with pytest.raises(SequenceError, match=message):
        run_sequence(target, sequence)


def test_the_segment_limit_is_exact_to_the_sample():
    longest = MAX_SEGMENT_BYTES // BYTES_PER_SAMPLE
    Sequence(procedures=('step',), step_hold_s=longest * 1e-3).check(1e-3)
    with pytest.raises(SequenceError, match=f'{longest + 1} samples'):
        Sequence(procedures=('step',), step_hold_s=(longest + 1) * 1e-3).check(1e-3)
    # A procedure left out does not count.
    Sequence(procedures=('rate',), step_hold_s=1e9).check(1e-3)


def test_a_dwell_just_below_nyquist_measures_the_sampled_loop():
    # Near Nyquist the fit has only the fundamental; the frictionless loop's gain there is
    # far below the -3 dB level, so the bandwidth is a crossing, never a bound above it.
    params = preset('reversible', static_friction_nm=0.0, dynamic_friction_nm=0.0)
    results = run_sequence(ModelTarget('first_order', params, 1e-3),
                           Sequence(procedures=('frequency',), amplitudes_deg=(1.0,),
                                    frequencies_hz=(0.5, 2.0, 10.0, 100.0, 499.0)))
    bandwidth = results.figures['bandwidth_hz_at_1deg']
    assert bandwidth.bound == '' and 2.0 < bandwidth.value < 100.0
    assert results.frequency[1.0]['gain'][-1] < 0.1
