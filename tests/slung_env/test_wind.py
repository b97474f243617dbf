"""Wind: Dryden scales, variance and correlation at any dt, PSD, determinism, NED mapping, input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import welch

import slung_env.sim.wind as wind_module
from slung_env.sim.wind import (
    AIRSPEED_FLOOR,
    ALTITUDE_MAX,
    ALTITUDE_MIN,
    KNOT,
    TURBULENCE_W20,
    DrydenTurbulence,
    WindField,
    WindParams,
    dryden_psd,
    dryden_scales,
)

LIGHT = WindParams(turbulence="light")
W20_LIGHT = TURBULENCE_W20["light"]  # [m/s]


def sigmas(altitude: float, w20: float = W20_LIGHT) -> np.ndarray:
    s = dryden_scales(altitude, w20)
    return np.array([s.sigma_u, s.sigma_v, s.sigma_w])


# ----------------------------------------------------------------------------- the model


@pytest.mark.parametrize(
    ("altitude", "length_uv", "ratio"),
    [(30.0, 152.0, 1.72), (45.0, 192.0, 1.62), (60.0, 220.0, 1.54)],
)
def test_scales_match_the_values_computed_in_parameters_md(altitude, length_uv, ratio):
    s = dryden_scales(altitude, W20_LIGHT)
    assert s.length_u == s.length_v
    assert s.length_u == pytest.approx(length_uv, abs=0.6)
    assert s.length_w == pytest.approx(altitude, rel=1e-12)  # L_w = h
    assert s.sigma_u == s.sigma_v
    assert s.sigma_u / s.sigma_w == pytest.approx(ratio, abs=0.005)


def test_light_intensities_match_parameters_md():
    assert W20_LIGHT == pytest.approx(7.72, abs=0.005)  # 15 kt
    assert TURBULENCE_W20["moderate"] == pytest.approx(30 * KNOT)
    assert TURBULENCE_W20["severe"] == pytest.approx(45 * KNOT)
    assert dryden_scales(30.0, W20_LIGHT).sigma_w == pytest.approx(0.77, abs=0.005)
    assert dryden_scales(30.0, W20_LIGHT).sigma_u == pytest.approx(1.33, abs=0.005)
    assert dryden_scales(60.0, W20_LIGHT).sigma_u == pytest.approx(1.19, abs=0.005)
    assert dryden_scales(30.0, 5.0).sigma_u == pytest.approx(0.86, abs=0.005)  # "light wind"
    assert dryden_scales(60.0, 5.0).sigma_u == pytest.approx(0.77, abs=0.005)


def test_altitude_is_clamped_to_the_low_altitude_range():
    assert dryden_scales(0.5, W20_LIGHT) == dryden_scales(ALTITUDE_MIN, W20_LIGHT)
    assert dryden_scales(900.0, W20_LIGHT) == dryden_scales(ALTITUDE_MAX, W20_LIGHT)
    top = dryden_scales(ALTITUDE_MAX, W20_LIGHT)  # 0.177 + 0.000823 * 1000 = 1
    assert top.length_u == pytest.approx(ALTITUDE_MAX, rel=1e-12)
    assert top.sigma_u == pytest.approx(top.sigma_w, rel=1e-12)
    assert dryden_scales(2.0, W20_LIGHT) != dryden_scales(30.0, W20_LIGHT)


@pytest.mark.parametrize("component", ["u", "v", "w"])
def test_psd_integrates_to_the_variance(component):
    omega = np.geomspace(1e-6, 1e5, 400_001)
    phi = dryden_psd(component, omega, 30.0, 5.0, W20_LIGHT)
    s = dryden_scales(30.0, W20_LIGHT)
    sigma = {"u": s.sigma_u, "v": s.sigma_v, "w": s.sigma_w}[component]
    assert np.trapezoid(phi, omega) == pytest.approx(sigma**2, rel=2e-3)


@pytest.mark.parametrize("theta", np.geomspace(1e-7, 1e3, 41))
def test_second_order_discretization_is_exact_and_stationary(theta):
    """The closed form equals expm and Van Loan's block exponential; Phi Phi^T + Qd = I."""
    phi, lower = np.empty((2, 2)), np.empty((2, 2))
    wind_module.second_order_discretization(float(theta), phi, lower)
    closed = math.exp(-theta) * np.array([[1 + theta, theta], [-theta, 1 - theta]])
    np.testing.assert_allclose(phi, closed, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(phi @ phi.T + lower @ lower.T, np.eye(2), rtol=0, atol=1e-13)
    assert lower[0, 1] == 0.0  # lower triangular factor
    phi_vl, qd_vl = wind_module._van_loan(float(theta))
    np.testing.assert_allclose(phi, phi_vl, rtol=1e-12, atol=1e-15)
    # relative to each entry down to theta = 1e-7, where Qd_11 ~ 1e-21 (no cancellation); the
    # off-diagonal entry tends to 0 as theta grows, so round-off of order 1 counts there
    atol = 1e-14 * min(1.0, theta**3)
    np.testing.assert_allclose(lower @ lower.T, qd_vl, rtol=1e-9, atol=atol)


# ----------------------------------------------------------------------------- statistics


@pytest.mark.parametrize("altitude", [30.0, 60.0])
@pytest.mark.parametrize("dt", [0.01, 0.1, 1.0])
def test_sample_variance_matches_dryden_at_any_time_step(altitude, dt):
    """2e4 s of record at V = 50 m/s (~2000-3000 correlation times of u): sigma within 4 %.
    At dt = 1 s, theta = V dt / L is 0.23-0.33 for u and 0.8-1.7 for w, where a forward-Euler
    discretization would be off by 10-40 %."""
    airspeed, duration = 50.0, 2e4
    n = round(duration / dt)
    gust = DrydenTurbulence(LIGHT, np.random.default_rng(round(1000 * altitude + 1 / dt)))
    x = gust.sample(n, dt, altitude, airspeed)  # direction 0: (u, v, w) = (x, y, z)
    rms = np.sqrt(np.mean(x**2, axis=0))
    np.testing.assert_allclose(rms / sigmas(altitude), 1.0, atol=0.04)
    assert abs(np.mean(x[:, 2])) < 0.05 * sigmas(altitude)[2]


@pytest.mark.parametrize("dt", [0.1, 2.0])
def test_lag_one_autocorrelation_of_u_is_exp_minus_v_dt_over_l(dt):
    altitude, airspeed, n = 30.0, 20.0, 200_000
    x = DrydenTurbulence(LIGHT, 11).sample(n, dt, altitude, airspeed)[:, 0]
    r1 = np.dot(x[:-1], x[1:]) / np.dot(x, x)
    a = math.exp(-airspeed * dt / dryden_scales(altitude, W20_LIGHT).length_u)
    tol = 4.0 * math.sqrt((1 - a * a) / n) + 1e-3  # 4 sd of the estimate, plus bias
    assert r1 == pytest.approx(a, abs=tol)
    assert np.sqrt(np.mean(x**2)) == pytest.approx(sigmas(altitude)[0], rel=0.03)
    if dt > 1.0:  # large theta = 0.26: forward Euler's 1 - theta would be rejected
        assert abs(r1 - (1 - airspeed * dt / 152.46)) > tol


def test_lagged_correlation_of_v_and_w_is_dryden():
    """rho(t) = (1 - t / (2 tau)) exp(-t / tau), tau = L / V, for the second-order components."""
    altitude, airspeed, dt, n = 30.0, 20.0, 0.5, 200_000
    x = DrydenTurbulence(LIGHT, 12).sample(n, dt, altitude, airspeed)
    s = dryden_scales(altitude, W20_LIGHT)
    for column, length in ((1, s.length_v), (2, s.length_w)):
        y = x[:, column]
        for lag in (1, 4, 16):
            rho = np.dot(y[:-lag], y[lag:]) / np.dot(y, y)
            t = lag * dt / (length / airspeed)
            assert rho == pytest.approx((1 - t / 2) * math.exp(-t), abs=0.02), (column, lag)


@pytest.mark.parametrize(("column", "component"), [(1, "v"), (2, "w")])
def test_welch_psd_matches_dryden_in_bands(column, component):
    """Welch PSD vs the Dryden PSD of the sampled process (the continuous one plus its aliases),
    averaged in 12 log bands over 0.01-9 Hz (corner of v: 0.02 Hz, of w: 0.1 Hz; Nyquist 10 Hz):
    within 15 %. Near Nyquist the aliases are half the measured power: the continuous PSD alone
    is then 1.5 times too low, which only the exact sampled process reproduces."""
    altitude, airspeed, dt, n = 30.0, 20.0, 0.05, 1_000_000
    x = DrydenTurbulence(LIGHT, 21).sample(n, dt, altitude, airspeed)[:, column]
    fs = 1.0 / dt
    f, measured = welch(x, fs=fs, nperseg=4096)

    def psd_per_hz(freq):
        return 2 * np.pi * dryden_psd(component, 2 * np.pi * freq, altitude, airspeed, W20_LIGHT)

    expected = psd_per_hz(np.abs(f[:, None] + fs * np.arange(-50, 51))).sum(axis=1)
    band = np.digitize(f, np.geomspace(0.01, 9.0, 13))
    ratios = np.array(
        [measured[band == i].mean() / expected[band == i].mean() for i in range(1, 13)]
    )
    np.testing.assert_allclose(ratios, 1.0, atol=0.15)
    top = band == 12
    assert np.mean(measured[top]) / np.mean(psd_per_hz(f[top])) > 1.3


def test_reset_draws_from_the_stationary_distribution():
    """The first sample after each reset has the Dryden variance (a start from 0 has ~none)."""
    gust = DrydenTurbulence(LIGHT, 3)
    first = []
    for _ in range(3000):
        gust.reset()
        first.append(gust.step(0.01, 30.0, 2.0))
    rms = np.sqrt(np.mean(np.square(first), axis=0))
    np.testing.assert_allclose(rms / sigmas(30.0), 1.0, atol=0.08)


def test_a_change_of_airspeed_keeps_the_variance():
    """Unit-covariance states: switching V (so tau) between steps leaves the state stationary."""
    gust = DrydenTurbulence(LIGHT, 4)
    draws = []
    for _ in range(2000):
        gust.reset()
        gust.sample(5, 0.1, 30.0, 40.0)
        draws.append(gust.step(0.1, 30.0, 1.0))
    rms = np.sqrt(np.mean(np.square(draws), axis=0))
    np.testing.assert_allclose(rms / sigmas(30.0), 1.0, atol=0.09)


# ----------------------------------------------------------------------------- determinism


def test_same_seed_same_samples_bit_for_bit_and_different_seeds_differ():
    a = DrydenTurbulence(LIGHT, 5).sample(500, 0.01, 30.0, 3.0)
    b = DrydenTurbulence(LIGHT, np.random.default_rng(5)).sample(500, 0.01, 30.0, 3.0)
    c = DrydenTurbulence(LIGHT, 6).sample(500, 0.01, 30.0, 3.0)
    np.testing.assert_array_equal(a, b)
    assert not np.any(a == c)
    field = WindField(WindParams(speed=2.0, turbulence="light"), 5)
    np.testing.assert_array_equal(field.sample(500, 0.01, 30.0, 3.0), a + field.steady)
    field.reset(5)
    np.testing.assert_array_equal(field.velocity(0.01, 30.0, 3.0), a[0] + field.steady)


def test_sample_equals_repeated_steps_and_is_independent_of_chunking(monkeypatch):
    steps = DrydenTurbulence(LIGHT, 8)
    stepped = np.array([steps.step(0.02, 25.0, 4.0) for _ in range(300)])
    whole = DrydenTurbulence(LIGHT, 8).sample(300, 0.02, 25.0, 4.0)
    np.testing.assert_array_equal(stepped, whole)
    monkeypatch.setattr(wind_module, "_CHUNK", 7)
    chunked = DrydenTurbulence(LIGHT, 8)
    parts = np.concatenate(
        [chunked.sample(100, 0.02, 25.0, 4.0), chunked.sample(200, 0.02, 25.0, 4.0)]
    )
    np.testing.assert_array_equal(parts, whole)


def test_intensity_scales_the_same_random_gusts():
    light = DrydenTurbulence(LIGHT, 9).sample(200, 0.1, 30.0, 5.0)
    moderate = DrydenTurbulence(WindParams(turbulence="moderate"), 9).sample(200, 0.1, 30.0, 5.0)
    np.testing.assert_allclose(moderate, 2.0 * light, rtol=1e-12)
    override = DrydenTurbulence(WindParams(turbulence="none", w20=W20_LIGHT), 9)
    np.testing.assert_array_equal(override.sample(200, 0.1, 30.0, 5.0), light)


def test_airspeed_below_the_floor_is_the_floor():
    ref = DrydenTurbulence(LIGHT, 10).sample(100, 0.1, 30.0, AIRSPEED_FLOOR)
    for airspeed in (0.0, 0.5):
        np.testing.assert_array_equal(
            DrydenTurbulence(LIGHT, 10).sample(100, 0.1, 30.0, airspeed), ref
        )
    assert not np.array_equal(DrydenTurbulence(LIGHT, 10).sample(100, 0.1, 30.0, 2.0), ref)


# ----------------------------------------------------------------------------- steady wind, NED


def test_none_gives_exactly_the_steady_wind():
    for params in (
        WindParams(speed=3.0, direction=0.3),
        WindParams(speed=3.0, direction=0.3, turbulence="severe", w20=0.0),
    ):
        field = WindField(params, 1)
        expected = np.array([3.0 * math.cos(0.3), 3.0 * math.sin(0.3), 0.0])
        np.testing.assert_array_equal(field.steady, expected)
        for altitude in (1.0, 30.0, 500.0):
            np.testing.assert_array_equal(field.velocity(0.01, altitude, 3.0), expected)
        samples = field.sample(50, 0.1, 30.0, 3.0)
        assert np.all(samples == expected)


@pytest.mark.parametrize(
    ("direction", "expected"),
    [
        (0.0, (2.0, 0.0, 0.0)),  # towards north: +x
        (math.pi / 2, (0.0, 2.0, 0.0)),  # towards east: +y
        (math.pi, (-2.0, 0.0, 0.0)),
        (-math.pi / 2, (0.0, -2.0, 0.0)),  # towards west
        (5 * math.pi / 4, (-math.sqrt(2), -math.sqrt(2), 0.0)),  # towards south-west
    ],
)
def test_speed_and_direction_map_to_ned(direction, expected):
    steady = WindParams(speed=2.0, direction=direction).steady_velocity
    np.testing.assert_allclose(steady, expected, atol=1e-15)
    assert WindField(WindParams(speed=2.0, direction=direction), 0).steady[2] == 0.0


def test_turbulence_axes_turn_with_the_wind_direction():
    """Same seed: the NED gust for direction psi is the direction-0 gust (u, v, w) turned by psi;
    towards east, u (along the wind) is +y and v (to its right, south) is -x."""
    base = DrydenTurbulence(LIGHT, 13).sample(400, 0.1, 30.0, 5.0)
    for psi in (0.7, math.pi / 2):
        turned = DrydenTurbulence(WindParams(direction=psi, turbulence="light"), 13).sample(
            400, 0.1, 30.0, 5.0
        )
        c, s = math.cos(psi), math.sin(psi)
        np.testing.assert_allclose(turned[:, 0], c * base[:, 0] - s * base[:, 1], atol=1e-12)
        np.testing.assert_allclose(turned[:, 1], s * base[:, 0] + c * base[:, 1], atol=1e-12)
        np.testing.assert_array_equal(turned[:, 2], base[:, 2])
    np.testing.assert_allclose(turned[:, 1], base[:, 0], atol=1e-12)
    np.testing.assert_allclose(turned[:, 0], -base[:, 1], atol=1e-12)


# ----------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"speed": -1.0}, "speed"),
        ({"speed": math.nan}, "speed"),
        ({"speed": "fast"}, "speed"),
        ({"direction": math.inf}, "direction"),
        ({"direction": math.nan}, "direction"),
        ({"turbulence": "medium"}, "turbulence"),
        ({"turbulence": None}, "turbulence"),
        ({"w20": -2.0}, "w20"),
        ({"w20": math.nan}, "w20"),
    ],
)
def test_bad_params_raise_naming_the_field(kwargs, name):
    with pytest.raises(ValueError, match=name):
        WindParams(**kwargs)


@pytest.mark.parametrize(
    ("args", "name"),
    [
        ((0.0, 30.0, 2.0), "dt"),
        ((-0.01, 30.0, 2.0), "dt"),
        ((math.nan, 30.0, 2.0), "dt"),
        ((math.inf, 30.0, 2.0), "dt"),
        ((0.01, 0.0, 2.0), "altitude"),
        ((0.01, -5.0, 2.0), "altitude"),
        ((0.01, math.nan, 2.0), "altitude"),
        ((0.01, 30.0, -1.0), "airspeed"),
        ((0.01, 30.0, math.nan), "airspeed"),
    ],
)
def test_bad_step_arguments_raise_naming_the_argument(args, name):
    field = WindField(LIGHT, 0)
    with pytest.raises(ValueError, match=name):
        field.velocity(*args)
    with pytest.raises(ValueError, match=name):
        field.sample(10, *args)


def test_other_bad_input_raises_naming_it():
    gust = DrydenTurbulence(LIGHT, 0)
    for n in (0, -3, 2.5, True):
        with pytest.raises(ValueError, match="n"):
            gust.sample(n, 0.1, 30.0, 2.0)
    for rng in ("seed", -1, 1.5, None):
        with pytest.raises(ValueError, match="rng"):
            DrydenTurbulence(LIGHT, rng)
    with pytest.raises(ValueError, match="params"):
        DrydenTurbulence({"speed": 1.0}, 0)
    with pytest.raises(ValueError, match="component"):
        dryden_psd("x", 1.0, 30.0, 2.0, W20_LIGHT)
    with pytest.raises(ValueError, match="omega"):
        dryden_psd("v", [-1.0], 30.0, 2.0, W20_LIGHT)
    with pytest.raises(ValueError, match="w20"):
        dryden_scales(30.0, -1.0)
    before = gust.state
    with pytest.raises(ValueError, match="altitude"):
        gust.step(0.1, math.nan, 2.0)
    np.testing.assert_array_equal(gust.state, before)  # a rejected call does not advance
