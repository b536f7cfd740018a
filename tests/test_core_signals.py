"""Unit tests of ``crossval.core.signals``: every signal and law against hand-computed samples.

Both sides of every comparison call the same law object, so a wrong law is a
fault the cross-validation cannot see: here each one is checked against
numbers worked out by hand (written out in the comments).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from crossval.core.errors import ModelError
from crossval.core.signals import (DiscretePI, Held, MinimumJerk, OpenLoop, PDTracking,
                                   RaisedCosinePulse, SinePulse, SineSquaredPulse, Step, Zero,
                                   held_samples, midpoint, steps_per_period)


# -- sampling ----------------------------------------------------------------------------
def test_midpoint_is_the_middle_of_the_period():
    assert midpoint(0, 0.1) == pytest.approx(0.05, abs=1e-17)
    assert midpoint(3, 0.1) == pytest.approx(0.35, abs=1e-16)
    assert midpoint(7, 0.002) == pytest.approx(0.015, abs=1e-17)


def test_open_loop_samples_each_channel_at_the_midpoint_in_name_order():
    law = OpenLoop({"b": lambda t: 10.0 * t, "a": lambda t: t ** 2, "c": lambda t: -1.0},
                   period=0.2)
    assert law.names == ("b", "a", "c")
    assert law.feedback is False
    for k, tm in enumerate([0.1, 0.3, 0.5, 0.7]):
        u = law(k, k * 0.2, {})
        assert u.shape == (3,)
        np.testing.assert_allclose(u, [10.0 * tm, tm ** 2, -1.0], rtol=1e-14)
    # the time argument is not used: the sample is at (k + 1/2) Ts whatever t is passed
    np.testing.assert_allclose(law(2, 123.0, {}), [5.0, 0.25, -1.0], rtol=1e-14)


def test_value_signals_are_sampled_once_and_anything_else_every_time():
    from crossval.core import signals

    signals._sample_once.cache_clear()
    pulse = RaisedCosinePulse(2.0, 0.5)
    first = OpenLoop({"u": pulse}, 0.1).samples(8)
    again = OpenLoop({"u": RaisedCosinePulse(2.0, 0.5)}, 0.1).samples(8)    # an equal value
    assert signals._sample_once.cache_info().hits == 1
    np.testing.assert_array_equal(first, again)
    np.testing.assert_array_equal(first, [[OpenLoop({"u": pulse}, 0.1)(k, 0.0, {})[0]] for k in range(8)])
    again[0, 0] = 99.0                                # a copy: the stored samples do not change
    assert OpenLoop({"u": pulse}, 0.1).samples(8)[0, 0] == first[0, 0]
    amp = [1.0]
    closure = OpenLoop({"u": lambda t: amp[0]}, 0.1)   # state the cache could not see
    assert closure.samples(3)[0, 0] == 1.0
    amp[0] = 5.0
    assert closure.samples(3)[0, 0] == 5.0


def test_held_samples_equal_the_law_called_per_period():
    law = OpenLoop({"u": RaisedCosinePulse(2.0, 1.0), "v": Step(3.0, 0.4)}, period=0.1)
    samples = held_samples(law, 10)
    assert samples.shape == (10, 2)
    np.testing.assert_array_equal(samples, np.array([law(k, k * 0.1, {}) for k in range(10)]))
    # by hand: u at t = 0.05 is 1 - cos(0.1 pi);
    # v steps up from period 4 (t_mid = 0.45 >= 0.4 > 0.35)
    assert samples[0, 0] == pytest.approx(1.0 - math.cos(0.1 * math.pi), rel=1e-14)
    assert samples[4, 0] == pytest.approx(1.0 - math.cos(0.9 * math.pi), rel=1e-14)
    np.testing.assert_array_equal(samples[:, 1], [0, 0, 0, 0, 3, 3, 3, 3, 3, 3])


def test_held_samples_refuse_a_feedback_law():
    pi = DiscretePI(0.0, 1.0, 1.0, 0.1, "y", "u")
    with pytest.raises(ValueError, match="feedback law"):
        held_samples(pi, 5)


def test_held_samples_of_one_channel_are_a_column():
    samples = held_samples(OpenLoop({"u": lambda t: t}, period=0.5), 3)
    np.testing.assert_allclose(samples, [[0.25], [0.75], [1.25]])


@pytest.mark.parametrize("period, timestep, n", [(0.01, 0.002, 5), (0.1, 0.001, 100),
                                                 (0.004, 0.004, 1), (0.3, 0.1, 3)])
def test_steps_per_period_is_an_integer(period, timestep, n):
    got = steps_per_period(period, timestep)
    assert got == n and type(got) is int


@pytest.mark.parametrize("period, timestep", [(0.01, 0.003), (0.001, 0.002), (0.0101, 0.001)])
def test_steps_per_period_refuses_non_multiples_naming_the_file(period, timestep, tmp_path):
    path = tmp_path / "robot.xml"
    with pytest.raises(ModelError, match="not a multiple of the MuJoCo timestep") as err:
        steps_per_period(period, timestep, path)
    assert err.value.path == path
    assert str(err.value).startswith(f"{path}: ")


# -- signals of time ---------------------------------------------------------------------
def test_raised_cosine_pulse():
    p = RaisedCosinePulse(peak=1.0, duration=5.0)
    assert p(0.0) == 0.0
    assert p(2.5) == pytest.approx(1.0, rel=1e-15)                  # the peak, mid-pulse
    assert p(1.25) == pytest.approx(0.5, rel=1e-14)                 # 1/2 (1 - cos(pi/2))
    assert p(5.0 / 6.0) == pytest.approx(0.25, rel=1e-14)           # 1/2 (1 - cos(pi/3))
    assert p(5.0) == pytest.approx(0.0, abs=1e-15)                  # the end, inside
    assert p(-1e-12) == 0.0 and p(5.0 + 1e-9) == 0.0 and p(7.0) == 0.0
    assert RaisedCosinePulse(-2.0, 1.0)(0.5) == pytest.approx(-2.0)


def test_sine_squared_pulse():
    p = SineSquaredPulse(amplitude=4.0, width=2.0, start=0.5)
    assert p(0.5) == 0.0                                             # start: sin(0)^2
    assert p(1.5) == pytest.approx(4.0, rel=1e-15)                  # middle
    assert p(1.0) == pytest.approx(2.0, rel=1e-14)                  # 4 sin(pi/4)^2
    assert p(2.5) == 0.0                                             # the end is excluded
    assert p(0.4) == 0.0 and p(3.0) == 0.0
    assert SineSquaredPulse(1.0, 1.0)(0.5) == pytest.approx(1.0)     # start defaults to 0
    # net impulse amplitude * width / 2, by the midpoint rule on a fine grid
    t = 0.5 + (np.arange(4000) + 0.5) * (2.0 / 4000)
    assert sum(p(x) for x in t) * (2.0 / 4000) == pytest.approx(4.0, rel=1e-9)


def test_sine_pulse():
    p = SinePulse(amplitude=3.0, duration=2.0)
    assert p(0.0) == 0.0
    assert p(0.5) == pytest.approx(3.0, rel=1e-15)
    assert p(1.5) == pytest.approx(-3.0, rel=1e-15)
    assert p(1.0 / 6.0) == pytest.approx(1.5, rel=1e-14)            # 3 sin(pi/6)
    assert p(2.0) == 0.0                                             # the end is excluded exactly
    assert p(-0.1) == 0.0 and p(2.1) == 0.0


def test_step_and_zero():
    s = Step(amplitude=-1.5, start=0.3)
    assert s(0.3) == -1.5                                            # the start is included
    assert s(0.3 - 1e-12) == 0.0
    assert s(100.0) == -1.5
    assert Step(2.0)(0.0) == 2.0 and Step(2.0)(-1e-12) == 0.0
    assert Zero()(0.0) == 0.0 and Zero()(12.5) == 0.0


def test_minimum_jerk_reference_and_rate():
    m = MinimumJerk(angle=2.0, duration=4.0)
    assert m(0.0) == (0.0, 0.0)
    ref, rate = m(2.0)       # s = 1/2: 10/8 - 15/16 + 6/32 = 1/2; (30/4 - 60/8 + 30/16) / T
    assert ref == pytest.approx(1.0, rel=1e-15)
    assert rate == pytest.approx(2.0 * 1.875 / 4.0, rel=1e-15)
    ref, rate = m(1.0)       # s = 1/4: 10/64 - 15/256 + 6/1024 = 106/1024; 30/16 - 60/64 + 30/256
    assert ref == pytest.approx(2.0 * 106.0 / 1024.0, rel=1e-14)
    assert rate == pytest.approx(2.0 * (30 / 16 - 60 / 64 + 30 / 256) / 4.0, rel=1e-14)
    assert m(4.0) == (2.0, 0.0)                                       # end: at rest
    assert m(9.0) == (2.0, 0.0) and m(-1.0) == (0.0, 0.0)             # held outside
    # the rate is the derivative of the reference (central difference)
    h = 1e-6
    assert m(1.3)[1] == pytest.approx((m(1.3 + h)[0] - m(1.3 - h)[0]) / (2 * h), rel=1e-8)


# -- feedback laws -----------------------------------------------------------------------
def _pi(**kw):
    return DiscretePI(**{"target": 1.0, "kp": 2.0, "ki": 3.0, "period": 0.1,
                         "observable": "y", "output": "tau", **kw})


def test_discrete_pi_by_hand_integral_includes_the_current_sample():
    law = _pi()
    assert law.names == ("tau",) and law.feedback is True
    # y = 0, 0.5, 0.8 -> e = 1, 0.5, 0.2; integral (backward Euler, incl. sample k):
    # 0.1, 0.15, 0.17; u = -(2 e + 3 integral) = -2.3, -1.45, -0.91
    got = [float(law(k, 0.1 * k, {"y": y, "other": 9.0})[0]) for k, y in enumerate([0.0, 0.5, 0.8])]
    np.testing.assert_allclose(got, [-2.3, -1.45, -0.91], rtol=1e-14)


def test_discrete_pi_first_sample_already_has_its_integral():
    # u_0 = sign (kp e_0 + ki e_0 Ts); a law leaving out the current sample would give sign kp e_0
    law = _pi(kp=0.0, ki=10.0)
    assert float(law(0, 0.0, {"y": 0.0})[0]) == pytest.approx(-10.0 * 1.0 * 0.1, rel=1e-15)


def test_discrete_pi_reset_clears_the_integral():
    law = _pi()
    first = law(0, 0.0, {"y": 0.0})
    law(1, 0.1, {"y": -4.0})
    law.reset()
    np.testing.assert_array_equal(law(0, 0.0, {"y": 0.0}), first)
    np.testing.assert_allclose(first, [-2.3], rtol=1e-14)


def test_discrete_pi_sign():
    pos, neg = _pi(sign=1.0), _pi()
    a, b = pos(0, 0.0, {"y": 0.0}), neg(0, 0.0, {"y": 0.0})
    np.testing.assert_allclose(a, [2.3], rtol=1e-14)
    np.testing.assert_array_equal(a, -b)
    assert DiscretePI(0.0, 1.0, 1.0, 0.1, "y", "u").sign == -1.0   # the documented default


def test_pd_tracking_by_hand():
    calls = []

    def reference(t):
        calls.append(t)
        return 2.0 * t, 2.0
    law = PDTracking(kp=4.0, kd=0.5, reference=reference, period=0.1, angle="th", rate="w",
                     output="tau")
    assert law.names == ("tau",) and law.feedback is True
    # t = 0.3: r = 0.6, r' = 2; y = 0.1, y' = 1.5 -> 4 * 0.5 + 0.5 * 0.5 = 2.25
    np.testing.assert_allclose(law(3, 0.3, {"th": 0.1, "w": 1.5}), [2.25], rtol=1e-14)
    assert calls == [0.3]                    # the reference is read at t_k itself
    law.reset()
    np.testing.assert_allclose(law(3, 0.3, {"th": 0.1, "w": 1.5}), [2.25], rtol=1e-14)


@pytest.mark.parametrize("inertia, bandwidth", [(0.02, 5.0), (1.3, 0.7), (4e-4, 40.0)])
def test_critically_damped_places_both_poles_of_a_bare_inertia(inertia, bandwidth):
    law = PDTracking.critically_damped(inertia, bandwidth, MinimumJerk(1.0, 1.0), 0.01,
                                       "th", "w", "tau")
    assert law.kp == pytest.approx(inertia * bandwidth ** 2, rel=1e-15)
    assert law.kd == pytest.approx(2.0 * inertia * bandwidth, rel=1e-15)
    # J s^2 + kd s + kp = 0: a double root at -bandwidth (zero discriminant)
    assert law.kd ** 2 - 4.0 * inertia * law.kp == pytest.approx(0.0, abs=1e-12 * law.kd ** 2)
    np.testing.assert_allclose(np.roots([inertia, law.kd, law.kp]).real, [-bandwidth] * 2,
                               rtol=1e-6)
    assert (law.angle, law.rate, law.output, law.period) == ("th", "w", "tau", 0.01)


# -- given held values -------------------------------------------------------------------
def test_held_returns_values_k_over_period_k():
    values = np.array([[1.0, -1.0], [2.0, -2.0], [3.5, 0.0]])
    law = Held(("a", "b"), values, period=0.02)
    assert law.names == ("a", "b") and law.feedback is False
    for k in range(3):
        np.testing.assert_array_equal(law(k, 0.0, {}), values[k])
    np.testing.assert_array_equal(held_samples(law, 3), values)
    out = law(0, 0.0, {})
    out[0] = 99.0                            # the caller cannot change the stored values
    assert law(0, 0.0, {})[0] == 1.0
    with pytest.raises(IndexError):
        law(3, 0.06, {})                     # defined for k < n only


def test_held_one_channel_from_a_flat_list():
    law = Held(("u",), [0.5, 1.5, 2.5], period=0.1)
    assert law.values.shape == (3, 1)
    np.testing.assert_array_equal(law(1, 0.1, {}), [1.5])
