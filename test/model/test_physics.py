"""Both actuator models against analytic limits and invariants of the EHA physics.

Every expected value below is derived from the equations (docs/model.md), never
from the models' own output.
"""

import math

from eha_ros import EhaParameters, make_model, MODEL_NAMES, preset, SecondOrderModel
from physics_cases import run_constant, run_paper_case
import pytest

P = EhaParameters()
OPEN_LOOP = {'kp_a_per_rad': 0.0, 'ki_a_per_rad_s': 0.0, 'kd_a_s_per_rad': 0.0}
# A torque motor strong enough to hold the spool on its hard stop: GSV*CorM = 2*XSM.
SPOOL_PINNED = {'torque_motor_gain_nm_per_a': 6.0}


def test_no_load_slew_rate_is_the_analytic_maximum():
    """Spool on its stop, no load: omega_max = (Disp*GP*XSM - TFRd0)/Ceq, within 1 %."""
    expected = ((P.displacement_m3_per_rad * P.pressure_gain_pa_per_m * P.spool_max_m
                 - P.dynamic_friction_nm) / P.equivalent_damping)
    assert P.max_slew_rate == pytest.approx(expected)
    for name in MODEL_NAMES:
        for params in (P, P.replace(**SPOOL_PINNED)):
            model = make_model(name, params, 1e-3)
            model.reset(angle=-math.radians(28.0))
            states = run_constant(model, math.radians(28.0), 0.0, 0.25)
            peak = max(s.velocity for s in states)
            assert peak == pytest.approx(expected, rel=0.01), (name, params)
            assert peak <= expected * (1.0 + 1e-12)
            # While slewing the pressure stays below PSR, as the analytic limit assumes.
            assert all(abs(s.pressure) < P.supply_pressure_pa for s in states)


@pytest.mark.parametrize('name', MODEL_NAMES)
def test_stall_torque_is_displacement_times_supply_pressure(name):
    """Without friction the motor holds a load just below Disp*PSR and yields just above."""
    stall = P.displacement_m3_per_rad * P.supply_pressure_pa
    frictionless = P.replace(static_friction_nm=0.0, dynamic_friction_nm=0.0,
                             opposing_efficiency=1.0, aiding_efficiency=1.0, **SPOOL_PINNED)
    for factor, moves_forward in ((1.0 - 1e-4, True), (1.0 + 1e-4, False)):
        model = make_model(name, frictionless, 1e-4)
        model.reset(spool_position=P.spool_max_m)
        states = run_constant(model, math.radians(25.0), stall * factor, 0.02)
        assert (states[-1].angle > 0.0) == moves_forward
        assert states[-1].angle != 0.0
        assert max(abs(s.motor_torque) for s in states) == pytest.approx(stall, rel=1e-12)


def breakaway_run(name, params, load, spool_position, command=math.radians(25.0)):
    model = make_model(name, params, 1e-3)
    model.reset(spool_position=spool_position)
    return run_constant(model, command, load, 0.3)


@pytest.mark.parametrize('name', MODEL_NAMES)
def test_breakaway_under_opposing_load_is_exactly_the_static_level(name):
    """Spool open at XSM: T0act = Disp*PSR - TLD against FR = TFRs0 + (1/EtOJ - 1)*TLD.

    The motor breaks away iff TLD < EtOJ*(Disp*PSR - TFRs0).
    """
    params = P.replace(**SPOOL_PINNED)
    threshold = P.opposing_efficiency * (P.stall_torque - P.static_friction_nm)
    held = breakaway_run(name, params, threshold * (1.0 + 1e-9), P.spool_max_m)
    assert all(s.stuck and s.angle == 0.0 and s.velocity == 0.0 for s in held)
    assert all(not s.aiding for s in held)  # the load opposes the impending motion
    moved = breakaway_run(name, params, threshold * (1.0 - 1e-9), P.spool_max_m)
    assert not moved[0].stuck
    assert moved[-1].angle > 0.0


@pytest.mark.parametrize('name', MODEL_NAMES)
@pytest.mark.parametrize('load_sign', (1.0, -1.0))
def test_breakaway_under_aiding_load_with_valve_centred(name, load_sign):
    """Valve centred: T0act = -TLD, aiding; back-driven iff EtAJ*|TLD| > TFRs0."""
    params = P.replace(**OPEN_LOOP)
    threshold = P.static_friction_nm / P.aiding_efficiency
    held = breakaway_run(name, params, load_sign * threshold * (1.0 - 1e-9), 0.0, 0.0)
    assert all(s.stuck and s.angle == 0.0 for s in held)
    assert all(s.aiding for s in held)
    moved = breakaway_run(name, params, load_sign * threshold * (1.0 + 1e-9), 0.0, 0.0)
    assert not moved[0].stuck
    assert math.copysign(1.0, moved[-1].angle) == -load_sign  # moves with the load


@pytest.mark.parametrize('name', MODEL_NAMES)
def test_breakaway_under_aiding_load_with_motor_torque(name):
    """Motor torque T = Disp*GP*XSM plus aiding load: moves iff T + EtAJ*|TLD| > TFRs0."""
    motor_torque = 0.5
    spool_max = motor_torque / (P.displacement_m3_per_rad * P.pressure_gain_pa_per_m)
    params = P.replace(spool_max_m=spool_max, **SPOOL_PINNED)
    threshold = (P.static_friction_nm - motor_torque) / P.aiding_efficiency
    held = breakaway_run(name, params, -threshold * (1.0 - 1e-9), spool_max)
    assert all(s.stuck and s.angle == 0.0 and s.aiding for s in held)
    moved = breakaway_run(name, params, -threshold * (1.0 + 1e-9), spool_max)
    assert moved[-1].angle > 0.0


@pytest.mark.parametrize('name', MODEL_NAMES)
def test_irreversible_actuator_never_moves_under_any_load_up_to_stall(name):
    """With EtAJ <= 0 the friction an aiding load adds is at least |TLD| (self-locking)."""
    params = preset('irreversible', **OPEN_LOOP)
    steps = 41
    for i in range(steps):
        load = P.stall_torque * (2.0 * i / (steps - 1) - 1.0)
        states = breakaway_run(name, params, load, 0.0, 0.0)
        assert all(s.stuck and s.angle == 0.0 and s.velocity == 0.0 for s in states), load


@pytest.mark.parametrize('name', MODEL_NAMES)
def test_reversible_actuator_is_back_driven_open_loop(name):
    """The same load that an irreversible actuator holds drives a reversible one back."""
    states = breakaway_run(name, P.replace(**OPEN_LOOP), 10.0, 0.0, 0.0)
    assert states[-1].angle < -math.radians(1.0)


@pytest.mark.parametrize('name', MODEL_NAMES)
def test_irreversible_actuator_holds_exactly_under_the_paper_load(name):
    """Closed loop on the paper's case: once settled, the angle does not move at all."""
    dt = 1e-3
    angles = run_paper_case(name, preset('irreversible'), dt)
    after_load = angles[int(0.5 / dt):]
    assert max(after_load) == min(after_load)
    reversible = run_paper_case(name, preset('reversible'), dt)[int(0.5 / dt):]
    assert max(reversible) - min(reversible) > math.radians(0.5)


@pytest.mark.parametrize('name', MODEL_NAMES)
def test_angle_never_passes_the_end_stops(name):
    """Commands and loads far beyond the stops: |theta| <= THM and no speed into a stop."""
    limit = P.travel_limit_rad
    model = make_model(name, P, 1e-3)
    reached = set()
    for command, load in ((2.0, -30.0), (-2.0, 30.0), (0.9, 60.0), (-0.9, -60.0)):
        for state in run_constant(model, command, load, 0.4):
            assert -limit <= state.angle <= limit
            if state.end_stop:
                reached.add(state.end_stop)
                assert state.angle == state.end_stop * limit
                assert state.velocity * state.end_stop <= 0.0
    assert reached == {-1, 1}


def test_first_and_second_order_agree_at_low_inertia_and_diverge_at_high():
    """Fig. 1 of the paper on its test case: < 0.05 deg at J = 1e-3, > 2 deg at 1."""
    dt = 1e-4

    def max_difference_deg(inertia):
        params = P.replace(inertia_kg_m2=inertia)
        first = run_paper_case('first_order', params, dt)
        second = run_paper_case('second_order', params, dt)
        return math.degrees(max(abs(a - b) for a, b in zip(first, second)))

    assert max_difference_deg(1e-3) < 0.05
    assert max_difference_deg(1.0) > 2.0


def test_second_order_model_is_stable_at_any_requested_step():
    """Sub-stepping keeps h <= J/Ceq; at t = k*dt the run matches a fine reference."""
    limit = P.second_order_dt_limit
    command, load = math.radians(20.0), 3.0

    def angles(model, duration_s=0.6):
        return [s.angle for s in run_constant(model, command, load, duration_s)]

    reference = angles(SecondOrderModel(P, 1e-5))
    for dt in (1e-4, 1e-3, 1e-2, 1e-1):
        model = SecondOrderModel(P, dt)
        assert model.substep_s < limit
        assert model.substeps == math.ceil(dt / (P.inertia_kg_m2 / P.equivalent_damping))
        stride = round(dt / 1e-5)
        coarse = angles(model)
        error = max(abs(a - reference[(i + 1) * stride - 1]) for i, a in enumerate(coarse))
        assert math.degrees(error) < 0.05, dt
    # Without sub-stepping the same step is past the stability limit and the run is wrong.
    raw = SecondOrderModel(P, 1e-3, max_substep_s=1e-3)
    assert raw.substeps == 1
    coarse = angles(raw)
    error = max(abs(a - reference[(i + 1) * 100 - 1]) for i, a in enumerate(coarse))
    assert math.degrees(error) > 1.0


@pytest.mark.parametrize('name', MODEL_NAMES)
def test_step_response_settles_at_the_command(name):
    """No load: the angle ends within the friction dead band of the 20 deg command."""
    states = run_constant(make_model(name, P, 1e-3), math.radians(20.0), 0.0, 1.0)
    # At standstill the motor torque cannot exceed TFRs0, so the spool offset is at most
    # TFRs0/(Disp*GP) and the position error at most that divided by Kp*GSV.
    gsv = P.torque_motor_gain_nm_per_a / P.feedback_stiffness_nm_per_m
    dead_band = (P.static_friction_nm / (P.displacement_m3_per_rad * P.pressure_gain_pa_per_m)
                 / (P.kp_a_per_rad * gsv))
    assert abs(states[-1].angle - math.radians(20.0)) <= dead_band
    assert states[-1].stuck


@pytest.mark.parametrize('name', MODEL_NAMES)
def test_same_inputs_give_bit_identical_outputs(name):
    def trace():
        model = make_model(name, P, 1e-3)
        return [model.step(math.radians(20.0) * math.sin(k / 50.0), 20.0 * math.cos(k / 30.0))
                .as_dict() for k in range(1500)]
    assert trace() == trace()
