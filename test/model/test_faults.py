"""Each fault of the catalogue against its analytic signature, in both models.

Every expectation is computed from the parameters (the paper's symbols: Disp, GP, GQ,
GSV = GM/KFB, Kp, Ceq, PSR, TFRs0, ...) or from the linearised loop of
``eha_ros.sim.characterization_linear``, never copied from the model's own output.
"""

import math

import control
from eha_ros import EhaParameters, make_model, ParameterError, preset
from eha_ros.model.faults import FAULT_INFO, Faults, parse_fault_value
from eha_ros.model.runnable import check_runnable
from eha_ros.sim import characterization_linear as linear
import numpy as np
import pytest

MODELS = ('first_order', 'second_order')
DT = 1e-3
P = EhaParameters()
GSV = P.torque_motor_gain_nm_per_a / P.feedback_stiffness_nm_per_m
# Static stiffness of the proportional loop: torque per rad of error at rest [N*m/rad].
STIFFNESS = P.displacement_m3_per_rad * P.pressure_gain_pa_per_m * GSV * P.kp_a_per_rad


def run(model, steps, command, load=0.0, field='angle'):
    """Step ``model`` ``steps`` times; return the array of ``field`` after each step."""
    out = np.empty(steps)
    for k in range(steps):
        out[k] = getattr(model.step(command, load), field)
    return out


def faulted(model_name, params=P, **faults):
    model = make_model(model_name, params, DT)
    model.faults = Faults(**faults)
    return model


@pytest.mark.parametrize('model_name', MODELS)
@pytest.mark.parametrize('factor', [1.0, 3.0])
def test_friction_factor_scales_the_dead_band(model_name, factor):
    # Ki = 0: at rest the active torque Disp*GP*GSV*Kp*Err must exceed TFRs0*factor.
    params = P.replace(ki_a_per_rad_s=0.0)
    band = factor * P.static_friction_nm / STIFFNESS
    inside = faulted(model_name, params, friction_factor=factor)
    assert np.all(run(inside, 400, 0.9 * band) == 0.0)
    outside = faulted(model_name, params, friction_factor=factor)
    assert run(outside, 400, 1.1 * band)[-1] > 0.0


@pytest.mark.parametrize('model_name', MODELS)
def test_jam_freezes_the_angle_exactly_and_the_loop_saturates(model_name):
    model = make_model(model_name, P, DT)
    run(model, 150, 0.1)
    onset = model.state.angle
    model.faults = Faults(jam=True)
    angles = run(model, 400, 0.3)
    assert np.all(angles == onset) and model.state.velocity == 0.0
    s = model.state
    assert s.pressure == P.supply_pressure_pa and s.pressure_saturated == 1
    assert s.current == P.current_max_a and s.current_saturated == 1
    assert s.motor_torque == pytest.approx(P.stall_torque, rel=1e-12)


@pytest.mark.parametrize('model_name', MODELS)
@pytest.mark.parametrize('direction', [1, -1])
def test_runaway_slews_at_the_no_load_rate_into_the_stop(model_name, direction):
    model = faulted(model_name, runaway=direction)
    velocity = run(model, 60, 0.0, field='velocity')
    assert velocity[-1] == pytest.approx(direction * P.max_slew_rate, rel=1e-9)
    assert model.state.spool_position == direction * P.spool_max_m
    run(model, 150, 0.0)
    assert model.state.angle == direction * P.travel_limit_rad
    assert model.state.end_stop == direction


@pytest.mark.parametrize('model_name', MODELS)
def test_stuck_spool_gives_a_constant_speed_whatever_the_command(model_name):
    model = make_model(model_name, P, DT)
    run(model, 10, 0.05)
    model.faults = Faults(spool_stuck=True)
    xs = model.state.spool_position
    expected = (P.displacement_m3_per_rad * P.pressure_gain_pa_per_m * xs
                - P.dynamic_friction_nm) / P.equivalent_damping
    first = run(model, 20, 0.05, field='velocity')
    second = run(model, 20, -0.3, field='velocity')
    assert model.state.spool_position == xs
    assert np.allclose(np.r_[first[5:], second], expected, rtol=1e-9, atol=0.0)


@pytest.mark.parametrize('model_name', MODELS)
def test_valve_bias_offsets_by_bias_over_kp_without_integrator_and_recovers_with(model_name):
    bias = 0.002
    proportional = faulted(model_name, P.replace(ki_a_per_rad_s=0.0), valve_bias_a=bias,
                           friction_factor=0.0)
    assert run(proportional, 3000, 0.0)[-1] == pytest.approx(bias / P.kp_a_per_rad,
                                                             abs=1e-9)
    integral = faulted(model_name, P.replace(ki_a_per_rad_s=0.2), valve_bias_a=bias,
                       friction_factor=0.0)
    angles = run(integral, 12000, 0.0)
    assert abs(angles).max() > 0.5 * bias / P.kp_a_per_rad  # it was pushed away
    assert abs(angles[-1]) < 1e-6


def rise_time_63(values, final):
    """Return the time [s] of the first sample at 63 % of ``final`` (sample k at k*DT)."""
    return np.argmax(values >= (1.0 - math.exp(-1.0)) * final) * DT


@pytest.mark.parametrize('model_name', MODELS)
def test_torque_motor_factor_scales_the_loop_gain(model_name):
    params = P.replace(ki_a_per_rad_s=0.0)
    factor = 0.4
    weak = params.replace(torque_motor_gain_nm_per_a=factor * P.torque_motor_gain_nm_per_a)
    assert linear.loop_gain_per_s(weak) == pytest.approx(
        factor * linear.loop_gain_per_s(params))
    step = 0.01  # small: no saturation
    model = faulted(model_name, params, torque_motor_factor=factor, friction_factor=0.0)
    measured = rise_time_63(np.r_[0.0, run(model, 600, step)], step)  # theta after k steps
    # The sampled closed loop is the first-order model's linear regime exactly.
    t = np.arange(601) * DT
    response = control.forced_response(linear.closed_loop_sampled(weak, DT), t,
                                       np.ones_like(t)).outputs
    expected = rise_time_63(np.asarray(response).ravel(), 1.0)
    assert measured == pytest.approx(expected, abs=(0.5 if model_name == 'first_order'
                                                    else 2.5) * DT)
    healthy = faulted(model_name, params, friction_factor=0.0)
    assert measured > 2.0 * rise_time_63(np.r_[0.0, run(healthy, 600, step)], step)


@pytest.mark.parametrize('model_name', MODELS)
def test_supply_loss_scales_the_stall_torque(model_name):
    factor = 0.5
    model = faulted(model_name, supply_factor=factor)
    run(model, 30, 0.3, 25.0)  # more than the stall torque: back-driven
    s = model.state
    assert s.motor_torque == pytest.approx(factor * P.stall_torque, rel=1e-12)
    assert s.pressure_saturated == 1 and s.velocity < 0.0 and s.angle < 0.0


@pytest.mark.parametrize('model_name', MODELS)
def test_no_supply_floats_a_reversible_actuator_and_an_irreversible_one_holds(model_name):
    reversible = faulted(model_name, preset('reversible'), supply_factor=0.0)
    assert run(reversible, 200, 0.0, 20.0)[-1] < -0.01
    irreversible = faulted(model_name, preset('irreversible'), supply_factor=0.0)
    assert np.all(run(irreversible, 200, 0.0, 20.0) == 0.0)


@pytest.mark.parametrize('model_name', MODELS)
def test_leakage_droop_under_a_constant_load_matches_the_derivation(model_name):
    # P12 = GP'*(XS - Disp*omega/GQ), GP' = GP/(1 + GP*Cl/GQ): at rest under TLD,
    # theta = Com - TLD/(Disp*GP'*GSV*Kp).
    # Ki = 0, no friction at all (TFRs0 = TFRd0 = 0 and a perfect transmission).
    params = P.replace(ki_a_per_rad_s=0.0, opposing_efficiency=1.0, aiding_efficiency=1.0)
    leakage = P.flow_gain_m2_per_s / P.pressure_gain_pa_per_m  # halves GP
    load = 30.0
    droops = []
    for cl in (0.0, leakage):
        model = faulted(model_name, params, leakage_m3_per_s_pa=cl, friction_factor=0.0)
        droops.append(run(model, 3000, 0.0, load)[-1])
    gp_leaking = P.pressure_gain_pa_per_m / (1.0 + P.pressure_gain_pa_per_m * leakage
                                             / P.flow_gain_m2_per_s)
    expected = -load / (P.displacement_m3_per_rad * gp_leaking * GSV * P.kp_a_per_rad)
    assert droops[0] == pytest.approx(-load / STIFFNESS, rel=1e-9)
    assert droops[1] == pytest.approx(expected, rel=1e-9)


def line_amplitude(values, hz, duration_s):
    """Return the amplitude of the spectral line at ``hz`` of a whole number of periods."""
    spectrum = np.fft.rfft(values) / len(values) * 2.0
    frequencies = np.fft.rfftfreq(len(values), DT)
    k = int(round(hz * duration_s))
    assert frequencies[k] == pytest.approx(hz)
    return abs(spectrum[k]), abs(spectrum)


@pytest.mark.parametrize('model_name', MODELS)
@pytest.mark.parametrize('where', ['current', 'sensor'])
def test_oscillatory_failure_gives_a_line_of_the_loop_response_amplitude(model_name, where):
    hz, amplitude = 2.0, (0.001 if where == 'current' else 0.01)
    model = faulted(model_name, oscillation_amplitude=amplitude, oscillation_hz=hz,
                    oscillation_at=where, friction_factor=0.0)
    angles = run(model, 4000, 0.0)[2000:]  # the last 2 s: 4 whole periods
    line, spectrum = line_amplitude(angles, hz, 2.0)
    plant = linear.plant_continuous(P)
    controller = linear._controller_continuous(P)
    # At the current: theta = P/(1 + C*P)*Cb; at the sensor: theta = -C*P/(1 + C*P)*n.
    system = (control.feedback(plant, controller) if where == 'current'
              else control.feedback(controller * plant, 1))
    gain = abs(linear.frequency_response(system, [hz], linear.hold_delay_s(DT))[0])
    assert line == pytest.approx(amplitude * gain, rel=0.03)
    assert line > 20.0 * np.delete(spectrum[1:], [int(hz * 2.0) - 1]).max()


@pytest.mark.parametrize('model_name', MODELS)
def test_solid_oscillation_replaces_the_current(model_name):
    model = faulted(model_name, oscillation_amplitude=0.004, oscillation_hz=5.0,
                    oscillation_mode='solid')
    currents = run(model, 400, 0.2, field='current')  # the command is ignored
    k = np.arange(400)
    assert np.allclose(currents, 0.004 * np.sin(2 * np.pi * 5.0 * DT * k), atol=1e-12)


@pytest.mark.parametrize('model_name', MODELS)
def test_sensor_bias_offsets_the_true_angle_and_not_the_measured_one(model_name):
    bias = 0.01
    model = faulted(model_name, P.replace(ki_a_per_rad_s=0.2), sensor_bias_rad=bias,
                    friction_factor=0.0)
    run(model, 10000, 0.1)
    assert model.state.angle == pytest.approx(0.1 - bias, abs=1e-7)
    assert model.state.measured_angle == pytest.approx(0.1, abs=1e-7)


@pytest.mark.parametrize('model_name', MODELS)
def test_sensor_drift_is_followed_by_the_true_angle(model_name):
    # The motor integrates and the PID has an integrator: the loop is of type 2, so it
    # holds the measured angle theta + rate*t on the command with no steady error.
    rate = 0.01
    model = faulted(model_name, P.replace(ki_a_per_rad_s=0.2), sensor_drift_rad_per_s=rate,
                    friction_factor=0.0)
    angles = run(model, 5000, 0.0)
    assert angles[-1] == pytest.approx(-rate * 5.0, abs=2e-5)
    assert model.state.measured_angle == pytest.approx(0.0, abs=2e-5)


def test_seeded_noise_is_reproducible_white_and_of_its_deviation():
    sigma, runs = 1e-3, {}
    for model_name, seed in (('first_order', 7), ('first_order', 7), ('second_order', 7),
                             ('first_order', 8)):
        model = faulted(model_name, sensor_noise_rad=sigma, seed=seed)
        measured, true = np.empty(3000), np.empty(3000)
        for k in range(3000):
            s = model.step(0.1, 0.0)
            measured[k], true[k] = s.measured_angle, s.angle
        runs.setdefault((model_name, seed), []).append((measured, measured - true))
    (a, noise), (b, _) = runs[('first_order', 7)]
    assert np.array_equal(a, b)  # a replay draws the very same numbers
    assert np.allclose(runs[('second_order', 7)][0][1], noise, rtol=0.0, atol=1e-15)
    assert not np.allclose(runs[('first_order', 8)][0][1], noise)
    assert np.std(noise) == pytest.approx(sigma, rel=0.08)
    assert abs(np.mean(noise)) < 4.0 * sigma / math.sqrt(len(noise))
    assert abs(np.corrcoef(noise[:-1], noise[1:])[0, 1]) < 0.08


@pytest.mark.parametrize('model_name', MODELS)
def test_frozen_sensor_holds_its_value_and_the_loop_runs_away(model_name):
    model = make_model(model_name, P, DT)
    run(model, 40, 0.1)
    held = model.state.measured_angle
    assert held == model.state.angle
    model.faults = Faults(sensor_frozen=True)
    assert np.all(run(model, 1500, 0.1, field='measured_angle') == held)
    assert model.state.angle == P.travel_limit_rad


@pytest.mark.parametrize('model_name', MODELS)
def test_bypass_reversible_follows_the_load_irreversible_holds(model_name):
    load, damping = 30.0, 20.0
    model = faulted(model_name, preset('reversible'), bypass=True,
                    bypass_damping_nm_s_per_rad=damping)
    velocity = run(model, 20, 0.2, load, field='velocity')
    # Aiding load: TFR = TFRd0 + (1 - EtAJ)*|TLD| against the motion, CB*omega = -TFR - TLD.
    eta = preset('reversible').aiding_efficiency
    expected = -(eta * load - P.dynamic_friction_nm) / damping
    assert velocity[-1] == pytest.approx(expected, rel=1e-9)
    assert model.state.pressure == 0.0 and model.state.motor_torque == 0.0
    irreversible = faulted(model_name, preset('irreversible'), bypass=True)
    assert np.all(run(irreversible, 200, 0.2, load) == 0.0)


@pytest.mark.parametrize('model_name', MODELS)
def test_a_ramp_moves_linearly_from_the_present_value_booleans_at_once(model_name):
    model = make_model(model_name, P, DT)
    run(model, 50, 0.3)
    onset = model.state.angle
    model.faults = Faults(jam=True, supply_factor=0.5, ramp_s=0.1)  # 100 steps
    pressures = run(model, 50, 0.3, field='pressure')
    k = np.arange(1, 51)
    assert np.allclose(pressures, P.supply_pressure_pa * (1.0 - 0.005 * k), rtol=1e-12)
    assert model.state.angle == onset
    model.faults = Faults(jam=True, supply_factor=1.0, ramp_s=0.05)  # from 0.75: 50 steps
    pressures = run(model, 80, 0.3, field='pressure')
    k = np.arange(1, 81)
    assert np.allclose(pressures, P.supply_pressure_pa * np.minimum(0.75 + 0.005 * k, 1.0),
                       rtol=1e-12)
    assert pressures[-1] == P.supply_pressure_pa


@pytest.mark.parametrize('model_name', MODELS)
def test_random_fault_combinations_never_make_the_state_non_finite(model_name):
    rng = np.random.default_rng(10)
    for trial in range(25):
        faults = Faults(
            friction_factor=float(rng.choice([0.0, 1.0, 50.0, 1000.0])),
            jam=bool(rng.random() < 0.2), runaway=int(rng.choice([-1, 0, 0, 1])),
            spool_stuck=bool(rng.random() < 0.2),
            valve_bias_a=float(rng.uniform(-1.0, 1.0)),
            torque_motor_factor=float(rng.choice([1e-6, 0.3, 1.0])),
            supply_factor=float(rng.choice([0.0, 0.5, 1.0])),
            leakage_m3_per_s_pa=float(rng.choice([0.0, 1e-12, 1e-6])),
            oscillation_amplitude=float(rng.uniform(0.0, 10.0)),
            oscillation_hz=float(rng.uniform(0.0, 500.0)),
            oscillation_mode=str(rng.choice(['liquid', 'solid'])),
            oscillation_at=str(rng.choice(['current', 'sensor'])),
            sensor_bias_rad=float(rng.uniform(-3.0, 3.0)),
            sensor_drift_rad_per_s=float(rng.uniform(-10.0, 10.0)),
            sensor_noise_rad=float(rng.uniform(0.0, 1.0)),
            sensor_frozen=bool(rng.random() < 0.2), bypass=bool(rng.random() < 0.2),
            bypass_damping_nm_s_per_rad=float(rng.choice([1e-3, 0.5, 1.0])),
            seed=int(rng.integers(0, 2 ** 32)), ramp_s=float(rng.choice([0.0, 0.05])))
        model = make_model(model_name, preset(str(rng.choice(['reversible', 'irreversible']))),
                           DT)
        model.faults = faults
        for k in range(150):
            state = model.step(float(rng.uniform(-4.0, 4.0)), float(rng.uniform(-1e4, 1e4)))
            values = [v for v in state.as_dict().values() if v is not None]
            assert all(math.isfinite(v) for v in values), (trial, k, faults)


def test_faults_are_validated_with_the_rule():
    for name, value in (('friction_factor', -1.0), ('friction_factor', math.nan),
                        ('jam', 1), ('runaway', 2), ('runaway', True),
                        ('torque_motor_factor', 0.0), ('supply_factor', 1.5),
                        ('oscillation_mode', 'gas'), ('oscillation_at', 'valve'),
                        ('sensor_noise_rad', -0.1), ('seed', 2 ** 32), ('ramp_s', math.inf),
                        ('leakage_m3_per_s_pa', 'x')):
        with pytest.raises(ParameterError) as refused:
            Faults(**{name: value})
        assert refused.value.name == 'fault.' + name
    with pytest.raises(ParameterError, match='fault.wobble'):
        Faults().replace(wobble=1.0)
    assert set(FAULT_INFO) == set(Faults().as_dict())
    assert Faults().active() == ()
    assert Faults(jam=True, oscillation_amplitude=1.0, ramp_s=2.0).active() == ('jam',)
    assert parse_fault_value('jam', 'True') is True
    assert parse_fault_value('runaway', '-1') == -1
    assert parse_fault_value('friction_factor', '3') == 3.0
    with pytest.raises(ParameterError, match='true or false'):
        parse_fault_value('sensor_frozen', 'maybe')
    with pytest.raises(ParameterError, match='in \\[0, 1000\\]'):
        parse_fault_value('friction_factor', '-2')


@pytest.mark.parametrize('model_name', MODELS)
def test_faults_a_model_cannot_run_are_refused_and_change_nothing(model_name):
    model = make_model(model_name, P, DT)
    fast = Faults(oscillation_amplitude=0.001, oscillation_hz=501.0)
    with pytest.raises(ParameterError, match='fault.oscillation_hz'):
        check_runnable(model_name, P, DT, faults=fast)
    with pytest.raises(ParameterError, match='fault.oscillation_hz'):
        model.faults = fast
    assert model.faults == Faults()
    stiff = Faults(bypass=True, bypass_damping_nm_s_per_rad=1e3)
    if model_name == 'second_order':
        with pytest.raises(ParameterError, match='J/h'):
            model.faults = stiff
        model.faults = Faults(bypass=True, bypass_damping_nm_s_per_rad=27.0)  # J/h = 28
        with pytest.raises(ParameterError, match='J/h'):  # Ceq halved: J/h = 14
            model.params = P.replace(pressure_gain_pa_per_m=0.5 * P.pressure_gain_pa_per_m)
        assert model.params == P
    else:
        check_runnable(model_name, P, DT, faults=stiff)
        model.faults = stiff


@pytest.mark.parametrize('model_name', MODELS)
def test_healthy_again_is_the_healthy_step(model_name):
    healthy = make_model(model_name, P, DT)
    model = make_model(model_name, P, DT)
    model.faults = Faults(friction_factor=2.0)
    run(model, 100, 0.1)
    run(healthy, 100, 0.1)
    model.faults = Faults()
    model.reset()
    healthy.reset()
    assert np.array_equal(run(model, 300, -0.2, 5.0), run(healthy, 300, -0.2, 5.0))
    assert model.state.measured_angle == model.state.angle


@pytest.mark.parametrize('model_name', MODELS)
def test_the_fault_path_with_healthy_values_gives_the_healthy_numbers(model_name):
    # After a ramp back to healthy the actuator stays on the faults' path until the next
    # set: that path must then compute exactly what the healthy step computes.
    from eha_ros.model.layout import FAULTED
    rng = np.random.default_rng(3)
    inputs = np.repeat(rng.uniform(-0.6, 0.6, (6, 2)), 150, axis=0) * [1.0, 60.0]
    healthy = make_model(model_name, preset('irreversible'), DT)
    model = make_model(model_name, preset('irreversible'), DT)
    model._flags[FAULTED, 0] = 1
    for command, load in inputs:
        expected, got = healthy.step(command, load).as_dict(), model.step(command, load)
        for name, value in expected.items():  # bit for bit, the sign of zero included
            assert np.float64(getattr(got, name)).view(np.int64) == np.float64(
                value).view(np.int64), name
