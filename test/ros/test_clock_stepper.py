"""ClockStepper: model time locked to the clock, whatever the ticks do (no ROS needed)."""

from fractions import Fraction
import random

from eha_ros.ros.clock_stepper import ClockStepper
import pytest

NS = 10 ** 9


def assert_locked(stepper, origin_ns, now_ns, rate_hz):
    """Model time steps/rate lies in (elapsed - 1/rate, elapsed], exact rationals."""
    elapsed = Fraction(now_ns - origin_ns, NS)
    model_time = Fraction(stepper.counters.steps) / Fraction(rate_hz)
    assert model_time <= elapsed < model_time + 1 / Fraction(rate_hz)


@pytest.mark.parametrize('rate_hz', [1000.0, 2000.0, 3000.0, 777.7])
def test_model_time_stays_within_one_step_over_days_of_jittery_dropped_ticks(rate_hz):
    rng = random.Random(1)
    origin = 1_700_000_000 * NS + 123_456_789
    stepper = ClockStepper(rate_hz, max_steps_per_tick=10 ** 9)
    stepper.start(origin)
    period = NS / rate_hz
    now = origin
    counts = []
    for tick in range(20000):
        # jitter up to 3 periods, with a long gap now and then (hours, at the end days)
        gap = period * rng.uniform(0.0, 3.0)
        if tick % 5000 == 4999:
            gap = 3.6e12 * rng.uniform(1.0, 24.0)
        now += int(gap)
        counts.append(stepper.due(now))
        assert_locked(stepper, origin, now, rate_hz)
    c = stepper.counters
    assert sum(counts) == c.steps
    assert c.catch_up_steps == sum(n - 1 for n in counts if n > 1)
    assert c.late_ticks == sum(1 for n in counts if n > 1)
    assert c.idle_ticks == sum(1 for n in counts if n == 0)
    assert c.ticks == len(counts)
    assert c.skipped_steps == 0 and c.clock_jumps_back == 0


def test_ticks_on_the_grid_give_one_step_each_and_zero_latency():
    stepper = ClockStepper(1000.0)
    stepper.start(5 * NS)
    for k in range(1, 1001):
        assert stepper.due(5 * NS + k * 1_000_000) == 1
    c = stepper.counters
    assert (c.steps, c.late_ticks, c.catch_up_steps, c.worst_latency_ns) == (1000, 0, 0, 0)


def test_a_dropped_tick_is_caught_up_and_its_latency_measured():
    stepper = ClockStepper(1000.0)
    stepper.start(0)
    assert stepper.due(1_000_000) == 1
    # ticks 2 and 3 dropped; the tick at 4.25 ms runs steps 2, 3 and 4
    assert stepper.due(4_250_000) == 3
    c = stepper.counters
    assert (c.late_ticks, c.catch_up_steps) == (1, 2)
    assert c.worst_latency_ns == c.recent_worst_latency_ns == 2_250_000  # step 2 due at 2 ms
    stepper.reset_recent()
    assert stepper.counters.recent_worst_latency_ns == 0
    assert stepper.counters.worst_latency_ns == 2_250_000


def test_a_paused_clock_pauses_the_model():
    stepper = ClockStepper(1000.0)
    stepper.start(NS)
    assert stepper.due(NS + 3_000_000) == 3
    for _ in range(5):
        assert stepper.due(NS + 3_000_000) == 0
    assert stepper.counters.steps == 3 and stepper.counters.idle_ticks == 5


def test_a_clock_jumping_back_is_counted_and_the_model_continues_from_the_new_time():
    stepper = ClockStepper(1000.0)
    stepper.start(10 * NS)
    assert stepper.due(10 * NS + 50_000_000) == 50
    assert stepper.due(2 * NS) == 0
    assert stepper.counters.clock_jumps_back == 1
    assert stepper.counters.steps == 50
    assert stepper.due(2 * NS + 7_000_000) == 7
    assert stepper.counters.steps == 57
    assert stepper.step_time_ns(57) == 2 * NS + 7_000_000


def test_a_leap_beyond_the_catch_up_limit_is_skipped_counted_and_relocked():
    stepper = ClockStepper(1000.0, max_steps_per_tick=100)
    stepper.start(0)
    assert stepper.due(10 * NS) == 100
    assert stepper.counters.skipped_steps == 10_000 - 100
    assert stepper.due(10 * NS + 1_000_000) == 1


@pytest.mark.parametrize('rate_hz', [1000.0, 3000.0, 777.7])
def test_step_time_is_the_first_clock_reading_at_which_the_step_is_due(rate_hz):
    stepper = ClockStepper(rate_hz)
    stepper.start(123_456_789)
    for n in (1, 2, 3, 1000, 10 ** 7 + 3):
        t = stepper.step_time_ns(n)
        assert stepper.steps_at(t) == n
        assert stepper.steps_at(t - 1) == n - 1


@pytest.mark.parametrize('rate', [0.0, -1.0, float('nan'), float('inf'), '1000'])
def test_an_impossible_rate_is_refused(rate):
    with pytest.raises(ValueError, match='rate_hz'):
        ClockStepper(rate)


def test_due_before_start_is_an_error():
    with pytest.raises(RuntimeError):
        ClockStepper(1000.0).due(0)


def test_the_steps_done_are_the_callers_count():
    """``due(now, done)`` hands out what the caller's model lacks: one count of steps."""
    stepper = ClockStepper(1000.0)
    stepper.start(0)
    assert stepper.due(3_000_000, done=0) == 3
    # The model made only 2 of them (a step it did not count): the third is due again.
    assert stepper.due(4_000_000, done=2) == 2
    assert stepper.counters.steps == 4
    # A model that counts every step, refused ones included, gets exactly the clock's.
    assert stepper.due(5_500_000, done=4) == 1
    assert stepper.due(5_900_000, done=5) == 0
    assert stepper.counters.steps == stepper.steps_at(5_900_000) == 5
