"""The load UKF's wind estimate against the world simulator (docs/sensing.md, "The wind
estimate"): the drag model against the world's line, convergence to a steady wind, NEES and
NIS per window in steady wind and light turbulence, calm air, and the load estimate with and
without the wind states. The synthetic pipeline of SlungLoadEnv, navigation errors on unless
said, hovering under a hold command.

Truths: the swing states are the lid's about the hook (the camera sees the lid), seen in the
navigation's NED frame, i.e. rotated by its attitude error eps (the filter cannot know eps:
it shifts the lid estimate by L eps x n, the paper's Fig. 13, test_load_estimator.py); the
wind is the world's air velocity at the load, horizontal (steady + gust, one vector for the
whole system), and "steady" is the steady wind alone."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from scipy.stats import chi2

from slung_env.controllers import make_controller
from slung_env.env import SlungLoadEnv, run_controller
from slung_env.sensing.load_estimator import LoadEstimatorParams, swing_direction, swing_jacobian
from slung_env.sensing.pipeline import SensingParams
from slung_env.sim.load import attachment_point
from slung_env.sim.lumped_drag import LOAD_DRAG
from slung_env.sim.wind import WindParams, dryden_scales
from slung_env.sim.world import World, WorldParams

WIND = LoadEstimatorParams()
FOUR = LoadEstimatorParams(estimate_wind=False)
K_DRAG = WIND.drag_per_mass  # [1/m]
R_NOISE = np.sqrt(2.0)  # [px] synthetic noise = the filter's R (1 px quantization, 1 px jitter)


def _lid_swing(world: World, eps: np.ndarray) -> np.ndarray:
    """The lid's swing state (4,) about the hook, in the navigation frame tilted by eps (3,)."""
    t = world.truth()
    pos, vel = np.empty(3), np.empty(3)
    attachment_point(world._xl, world._pload, np.empty((3, 3)), pos, vel)
    R = Rotation.from_rotvec(np.array(eps)).as_matrix()
    d, dd = R @ (pos - t.hook_position), R @ (vel - t.hook_velocity)
    n = d / np.linalg.norm(d)
    angles = np.array([np.arctan2(n[0], n[2]), np.arcsin(np.clip(n[1], -1.0, 1.0))])
    dn = (dd - n * (n @ dd)) / np.linalg.norm(d)  # the rate of the unit vector
    rates = np.linalg.lstsq(swing_jacobian(angles), dn, rcond=None)[0]
    return np.concatenate([angles, rates])


def fly(seed, speed, direction=0.0, turbulence="none", navigation=True, duration=60.0,
        estimator=WIND, pixel_noise=1.0, prior=False):  # fmt: skip
    """A hovering env's run: per step the time t (K,), the estimate x (K, n), P (K, n, n), the
    truth swing (K, 4) and wind (K, 2), the lid position error (K, 3) [m]; the NIS of every
    update (M, 2: time, NIS); the steady wind (2,) and the navigation's bias (3,). The filter
    starts from calm (its own initial state) unless `prior`: then from the env's, the wind the
    flight controller's observer implies (slung_env.sensing.wind_prior)."""
    sensing = SensingParams(estimator=estimator, pixel_noise=pixel_noise)
    env = SlungLoadEnv("hover", observation_mode="synthetic", wind_speed=speed, kicks=(),
                       wind_direction=direction, turbulence=turbulence, sensing=sensing,
                       navigation_errors=navigation, duration=duration)  # fmt: skip
    obs, _ = env.reset(seed=seed)
    estimator, nis = env._sensing.estimator, []
    if not prior:  # the filter's own start, to measure what it finds by itself
        estimator.reset()
    update = estimator.update

    def recorded(*args):
        applied = update(*args)
        if applied:
            nis.append((env._world.time, estimator.nis))
        return applied

    estimator.update = recorded
    hold = np.concatenate([obs["vehicle_position"], np.zeros(6)])
    rows: dict[str, list] = {k: [] for k in ("t", "x", "P", "swing", "wind", "lid", "obs")}
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(hold)
        done = terminated or truncated
        rows["t"].append(obs["time"][0])
        rows["x"].append(estimator.state)
        rows["P"].append(estimator.covariance)
        rows["swing"].append(_lid_swing(env._world, env._sensing.navigation.errors.attitude))
        rows["wind"].append(env._world._wind_now[:2].copy())
        rows["lid"].append(obs["load_position"] - info["truth"]["attachment_position"])
        rows["obs"].append(obs["wind_estimate"])
        assert info["wind_resets"] == 0
    out = {k: np.array(v) for k, v in rows.items()}
    out["nis"] = np.array(nis)
    out["steady"] = speed * np.array([np.cos(direction), np.sin(direction)])
    out["bias"] = env._sensing.navigation.bias.copy()
    return out


def convergence_time(t: np.ndarray, error: np.ndarray, tolerance: float) -> float:
    """The first time from which on error < tolerance (inf if it ends above)."""
    (above,) = np.nonzero(error >= tolerance)
    if above.size == 0:
        return float(t[0])
    return float(t[above[-1] + 1]) if above[-1] + 1 < t.size else np.inf


def apparent_wind(steady: np.ndarray, bias: np.ndarray) -> np.ndarray:
    """The wind (2,) whose drag explains the true drag plus the accelerometer bias's force,
    k |w| w = k |s| s + b (hovering hook, level; the module docstring's rule)."""
    f = K_DRAG * np.linalg.norm(steady) * steady + bias[:2]
    return f / np.sqrt(K_DRAG * np.linalg.norm(f))


def nees(e: np.ndarray, P: np.ndarray) -> np.ndarray:
    return np.einsum("ki,kij,kj->k", e, np.linalg.inv(P), e)


def window_checks(t, values, dof, window, start, alpha=0.05):
    """NEES per window of `window` [s] from `start`: (start, mean over runs and times, low,
    high) of values (runs, K) at times t (K,), with the two-sided chi-square bounds of a
    single time, chi2(dof runs) / runs (test_load_estimator.py's `_inconsistent_windows`:
    averaging correlated values only narrows the spread), Bonferroni over the windows."""
    index = np.floor((t - start) / window + 1e-9).astype(int)
    keep = (t >= start) & (index < index.max())  # whole windows only
    starts = np.unique(index[keep])
    a = alpha / starts.size
    runs = values.shape[0]
    low, high = chi2.ppf([a / 2, 1 - a / 2], dof * runs) / runs
    return [
        (start + w * window, float(values[:, keep & (index == w)].mean()), low, high)
        for w in starts
    ]


def nis_window_checks(runs, window, start, alpha=0.05):
    """NIS (2 dof) per window, pooled over the runs' updates: (start, mean, low, high), the
    bounds of the n updates' sum, chi2(2 n) / n (white innovations), Bonferroni."""
    t = np.concatenate([r["nis"][:, 0] for r in runs])
    values = np.concatenate([r["nis"][:, 1] for r in runs])
    index = np.floor((t - start) / window + 1e-9).astype(int)
    last = np.floor((runs[0]["t"][-1] - start) / window + 1e-9)
    keep = (t >= start) & (index < last)  # whole windows only
    starts = np.unique(index[keep])
    a = alpha / starts.size
    out = []
    for w in starts:
        k = keep & (index == w)
        n = int(k.sum())
        low, high = chi2.ppf([a / 2, 1 - a / 2], 2 * n) / n
        out.append((start + w * window, float(values[k].mean()), low, high))
    return out


# -- the drag model against the world's line -----------------------------------------------------


def test_the_lumped_drag_predicts_the_lean_of_the_worlds_flexible_line():
    """The filter's model: a steady wind leans the load to tan(theta) = (c / m_e) w^2 / g
    with m_e = m + m_line / 2. The world's lid (5-segment line, rigid bucket, held vehicle)
    settles within 1 % of it at 3, 5 and 8 m/s (measured 0.7-0.8 % less); with the bucket's
    mass alone the model would lean 5.5 % too far."""
    g = WorldParams().gravity
    for speed in (3.0, 5.0, 8.0):
        world = World(WorldParams(vehicle_mode="held", wind=WindParams(speed=speed)), seed=0)
        truth = world.reset(np.array([0.0, 0.0, -20.0]))
        hold = np.concatenate([truth.vehicle_position, np.zeros(6)])
        lean = []
        for k in range(900):
            truth = world.step(hold, 0.1)
            if k >= 300:  # the start's swing about the lean averages out over 60 s
                d = truth.attachment_position - truth.hook_position
                lean.append(np.arctan2(d[0], d[2]))
        lean = float(np.mean(lean))
        model = np.arctan(K_DRAG * speed**2 / g)
        assert lean == pytest.approx(model, rel=0.01), speed
        assert lean < model
        bucket_alone = np.arctan(LOAD_DRAG / WIND.load_mass * speed**2 / g)
        assert bucket_alone / lean == pytest.approx(1.055, abs=0.01)


# -- steady wind ----------------------------------------------------------------------------------


def test_the_observers_prior_starts_the_estimate_at_the_wind():
    """With the env's own start (the flight controller's observer, sensing.wind_prior) the
    estimate is within 0.5 m/s of a steady 5 m/s wind from the first step on (error-free
    navigation; it needs 4.6-5.7 s from calm, below)."""
    for seed in range(3):
        r = fly(seed, 5.0, 0.0, navigation=False, duration=20.0, prior=True)
        error = np.linalg.norm(r["x"][:, 4:] - r["steady"], axis=1)
        assert np.max(error) < 0.5, seed


STEADY_SEEDS = range(6)
DIRECTIONS = (0.0, 2.0)  # [rad] towards north; towards 115 deg (a wind from the north-west)


@pytest.mark.parametrize("direction", DIRECTIONS)
def test_a_steady_5_mps_wind_is_found_within_seconds(direction):
    """docs/sensing.md: a steady 5 m/s wind, the filter starting from calm. Error-free
    navigation: within 0.5 m/s (10 %) from 4.6-5.7 s on (6 seeds, both directions), then
    0.13 m/s low (2.6 %: the mean reversion of tau = 500 s, the mean of a posterior on a
    quadratic force, the model's 0.8 %). With the navigation errors the accelerometer bias
    is a force the estimate cannot tell from drag: it converges to the wind that explains
    both (`apparent_wind`), within 0.5 m/s from 4.6-8.5 s on, and stays within 0.75 m/s of
    the steady wind (at most 0.31-0.66 m/s off after 30 s; m_e b / (2 c |w|) = 0.13 m/s per
    2 mg along the wind, twice across)."""
    for seed in STEADY_SEEDS[:3]:
        r = fly(seed, 5.0, direction, navigation=False, duration=30.0)
        error = np.linalg.norm(r["x"][:, 4:] - r["steady"], axis=1)
        assert 3.0 < convergence_time(r["t"], error, 0.5) < 7.0
        late = r["t"] >= 15.0
        assert 0.08 < np.mean(error[late]) < 0.2
        assert np.mean(np.linalg.norm(r["x"][late, 4:], axis=1)) < 5.0  # low, not high
        np.testing.assert_array_equal(r["obs"][:, :2], r["x"][:, 4:])  # what the env returns
        np.testing.assert_array_equal(r["obs"][:, 2], 0.0)
    for seed in STEADY_SEEDS:
        r = fly(seed, 5.0, direction, duration=60.0)
        w = r["x"][:, 4:]
        error = np.linalg.norm(w - apparent_wind(r["steady"], r["bias"]), axis=1)
        assert convergence_time(r["t"], error, 0.5) < 12.0, seed
        late = r["t"] >= 30.0
        assert np.max(np.linalg.norm(w[late] - r["steady"], axis=1)) < 0.75, seed


def test_nees_and_nis_per_window_in_steady_wind_bound_the_errors():
    """docs/sensing.md: 6 seeds x 60 s per direction, navigation errors on, the synthetic
    noise equal to R (sqrt 2 px), 10 s windows from 10 s. The filter is conservative against
    the world (its wind process allows light turbulence's gusts; its swing noise the drag
    the 4-state filter did not model): every window's NEES and NIS is below its upper
    chi-square bound (two-sided, most are below the lower one). Measured: swing NEES (4 dof)
    1.90-2.13, wind NEES against the steady wind (2 dof) 0.17-0.22, NIS (2 dof) 1.55-1.68."""
    for direction in DIRECTIONS:
        runs = [fly(s, 5.0, direction, pixel_noise=R_NOISE) for s in STEADY_SEEDS]
        t = runs[0]["t"]
        swing = np.array([nees(r["swing"] - r["x"][:, :4], r["P"][:, :4, :4]) for r in runs])
        wind = np.array([nees(r["steady"] - r["x"][:, 4:], r["P"][:, 4:, 4:]) for r in runs])
        checks = {
            "swing NEES": window_checks(t, swing, 4, 10.0, 10.0),
            "wind NEES": window_checks(t, wind, 2, 10.0, 10.0),
            "NIS": nis_window_checks(runs, 10.0, 10.0),
        }
        measured = {"swing NEES": (1.5, 2.5), "wind NEES": (0.05, 0.5), "NIS": (1.4, 1.9)}
        for name, rows in checks.items():
            lo, hi = measured[name]
            for start, mean, _, high in rows:
                assert mean < high, (name, direction, start, mean, high)
                assert lo < mean < hi, (name, direction, start, mean)  # the documented figures


# -- light turbulence ---------------------------------------------------------------------------


def test_in_light_turbulence_the_estimate_follows_the_air_the_load_feels():
    """docs/sensing.md: 5 m/s with light Dryden turbulence (gusts of 1.3 m/s sigma per
    horizontal axis, correlated over L_u / V = 33 s), 6 seeds x 90 s. The truth for w is the
    instantaneous air velocity at the load (steady + gust): the wind states' Gauss-Markov
    process has the light gusts' increments, so no inflation is needed, and the wind's NEES
    per 10 s window (from 20 s, after the acquisition) lies inside its two-sided chi-square
    bounds (measured 0.95-1.94, bounds 0.48-4.88). Against the steady wind alone the error
    includes the gust, so P_ww is inflated by the gust's variance sigma_u^2 I (1.30 m/s at
    the hover's 34 m); then the NEES is 0.40-2.06, below its upper bound. The swing NEES
    (1.94-2.21) and the NIS (1.56-1.70) stay below theirs. The RMS error against the air
    velocity is 0.73-0.97 m/s, against the steady wind 0.94-1.83 (the gusts' RMS 1.2-1.9):
    the estimate follows the slow gusts with a lag of about 10 s."""
    runs = [fly(s, 5.0, 1.0, "light", duration=90.0, pixel_noise=R_NOISE) for s in range(6)]
    t = runs[0]["t"]
    sigma_u = _gust_sigma()
    air = np.array([nees(r["wind"] - r["x"][:, 4:], r["P"][:, 4:, 4:]) for r in runs])
    inflated = np.array(
        [
            nees(r["steady"] - r["x"][:, 4:], r["P"][:, 4:, 4:] + sigma_u**2 * np.eye(2))
            for r in runs
        ]
    )
    swing = np.array([nees(r["swing"] - r["x"][:, :4], r["P"][:, :4, :4]) for r in runs])
    for start, mean, low, high in window_checks(t, air, 2, 10.0, 20.0):
        assert low < mean < high, ("wind against the air", start, mean, low, high)
    for values, dof in ((inflated, 2), (swing, 4)):
        for start, mean, _, high in window_checks(t, values, dof, 10.0, 20.0):
            assert mean < high, (start, mean, high)
    for start, mean, _, high in nis_window_checks(runs, 10.0, 20.0):
        assert mean < high, ("NIS", start, mean, high)
    late = t >= 20.0
    rms_air = [np.sqrt(np.mean(np.sum((r["x"][late, 4:] - r["wind"][late]) ** 2, 1))) for r in runs]
    rms_steady = [np.sqrt(np.mean(np.sum((r["x"][late, 4:] - r["steady"]) ** 2, 1))) for r in runs]
    assert 0.5 < np.mean(rms_air) < 1.1 and np.mean(rms_air) < 0.7 * np.mean(rms_steady)


def _gust_sigma() -> float:
    """[m/s] light turbulence's horizontal gust sigma at the hover's altitude (sim.wind)."""
    env = SlungLoadEnv("hover", observation_mode="true")
    env.reset(seed=0)
    altitude = -float(env._world.truth().vehicle_position[2])
    return float(dryden_scales(altitude, WindParams(turbulence="light").w20_effective).sigma_u)


# -- calm air, and the load estimate with and without the wind states --------------------------


def test_in_calm_air_the_estimate_stays_bounded_and_the_load_estimate_is_as_good():
    """docs/sensing.md: calm air, 8 seeds x 60 s. Navigation errors off: |w| stays below 1
    m/s (the acquisition's excursion at ~1 s, 0.49-0.87 m/s; after 10 s 0.08-0.14 m/s; with
    a 5 m/s initial sigma the excursion is 2.1-5.2 m/s, why the default is 2). On:
    the accelerometer bias b reads as a force, so |w| heads towards sqrt(|b| / (c / m_e))
    (0.82-1.57 m/s for the seeds' biases) and stays below it (after 10 s 0.38-1.04 m/s on
    average; at most 0.69-1.34 m/s, in the acquisition or later), its sigma bounded at 1.1
    m/s. The load estimate is not
    worse than the 4-state filter's on the same seeds: RMS lid error after 10 s 19.69 cm
    (4 states) and 19.72 cm (6), the navigation errors' 10 cm position and 0.3 deg tilt
    dominating; the filter's own part (the swing error in the navigation frame, times L)
    2.05 and 2.04 cm."""
    total, own = {}, {}
    for params in (FOUR, WIND):
        total[params.estimate_wind], own[params.estimate_wind] = [], []
        for seed in range(8):
            r = fly(seed, 0.0, estimator=params)
            late = r["t"] >= 10.0
            total[params.estimate_wind].append(np.sqrt(np.mean(np.sum(r["lid"][late] ** 2, 1))))
            d = WIND.length * (
                swing_direction(r["x"][late, :2]) - swing_direction(r["swing"][late, :2])
            )
            own[params.estimate_wind].append(np.sqrt(np.mean(np.sum(d**2, 1))))
            if params.estimate_wind:
                speed = np.linalg.norm(r["x"][:, 4:], axis=1)
                bound = np.sqrt(np.linalg.norm(r["bias"][:2]) / K_DRAG)
                assert np.mean(speed[late]) < bound and np.max(speed) < 1.5
                assert np.all(np.sqrt(np.diagonal(r["P"][late, 4:, 4:], axis1=1, axis2=2)) < 1.2)
    assert np.mean(total[True]) < 1.005 * np.mean(total[False])
    assert np.mean(own[True]) < 1.01 * np.mean(own[False])
    # the initial sigma's reason: with 2 m/s the acquisition's excursion stays below 1 m/s,
    # with 5 m/s (= wind_sigma) the first frames throw it 2.1-5.2 m/s off (seeds 0-3)
    wide = LoadEstimatorParams(initial_wind_sigma=5.0)
    peaks = {2.0: [], 5.0: []}
    for seed in range(4):
        for sigma, params in ((2.0, WIND), (5.0, wide)):
            r = fly(seed, 0.0, 1.0, navigation=False, duration=20.0, estimator=params)
            speed = np.linalg.norm(r["x"][:, 4:], axis=1)
            peaks[sigma].append(np.max(speed))
            if sigma == 2.0:
                assert np.mean(speed[r["t"] >= 10.0]) < 0.2
    assert max(peaks[2.0]) < 1.0 and min(peaks[5.0]) > 2.0, peaks


def test_in_wind_the_wind_states_halve_the_load_estimates_own_error():
    """docs/sensing.md: 5 m/s, 8 seeds x 60 s. The 4-state filter has no force for the lean
    and keeps the lid 3.5 cm towards plumb; with the wind states that bias is gone (0.03 cm)
    and the filter's own error (navigation frame, after 10 s) is 2.08 cm against 4.21 cm,
    that of calm air. Without navigation errors the RMS lid error is 2.4 cm against 4.3 cm.
    With them it is theirs: 19.6 cm against 18.3 cm on these 8 seeds, whose mean navigation
    error happens to lie 9 cm downwind, where the 4-state filter's bias cancels a third of
    it (16 seeds: 19.7 against 19.4 cm)."""
    own, total = {}, {}
    for params in (FOUR, WIND):
        own[params.estimate_wind], total[params.estimate_wind] = [], []
        for seed in range(8):
            r = fly(seed, 5.0, estimator=params)
            late = r["t"] >= 10.0
            d = WIND.length * (
                swing_direction(r["x"][late, :2]) - swing_direction(r["swing"][late, :2])
            )
            own[params.estimate_wind].append(np.sqrt(np.mean(np.sum(d**2, 1))))
            if seed < 3:
                r = fly(seed, 5.0, estimator=params, navigation=False, duration=30.0)
                late = r["t"] >= 10.0
                total[params.estimate_wind].append(np.sqrt(np.mean(np.sum(r["lid"][late] ** 2, 1))))
    assert np.mean(own[True]) < 0.6 * np.mean(own[False])
    assert max(own[True]) < min(own[False])
    assert np.mean(total[True]) < 0.7 * np.mean(total[False])


# -- kicks ----------------------------------------------------------------------------------------


def test_a_kick_is_not_read_as_wind():
    """docs/sensing.md: the hover's kicks (5 and 10 ft/s at 10 and 50 s, calm air) set the
    load's velocity at once, an impulse the model has not. Without the gate the wind takes
    it: |w| reaches 3.8 m/s (the reference follower, seed 0). With `wind_gate` (an update of
    NIS > 27.6 leaves the wind alone) |w| stays within the acquisition's 0.87 m/s (1.01 m/s
    with navigation errors), and the RMS lid error over the 90 s is the 4-state filter's
    within 0.5 % (0.1182 against 0.1176 ft; with navigation errors 0.4327 against 0.4332)."""
    from slung_env.units import FT

    def run(params, navigation):
        sensing = SensingParams(estimator=params)
        env = SlungLoadEnv("hover", observation_mode="synthetic", sensing=sensing,
                           navigation_errors=navigation)  # fmt: skip
        observations, _, infos = run_controller(env, make_controller("reference"), seed=0)
        speed = max(np.linalg.norm(o["wind_estimate"]) for o in observations)
        estimate = np.array([o["load_position"] for o in observations[1:]])
        lid = np.array([i["truth"]["attachment_position"] for i in infos[1:]])
        rms = np.sqrt(np.mean(np.sum((estimate - lid)[:, :2] ** 2, axis=1))) / FT
        assert infos[-1]["wind_resets"] == 0
        return speed, rms

    open_gate = LoadEstimatorParams(wind_gate=np.inf)
    assert run(open_gate, False)[0] > 3.0
    speed, rms = run(WIND, False)
    _, rms_four = run(FOUR, False)
    assert speed < 1.0 and rms < 1.006 * rms_four
    speed, rms = run(WIND, True)
    _, rms_four = run(FOUR, True)
    assert speed < 1.3 and rms < rms_four
