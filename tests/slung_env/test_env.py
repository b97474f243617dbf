"""SlungLoadEnv: the Gymnasium API to the letter, and controllers through it."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st

import slung_env  # noqa: F401  (registers the ids)
from slung_env.controllers import make_controller
from slung_env.env import SlungLoadEnv, run_controller
from slung_env.units import FT

IDS = [
    "SlungLoadHover-v0",
    "SlungLoadWaypoint-v0",
    "SlungLoadCircle-v0",
    "SlungLoadWaypointSmooth-v0",
]


@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize("mode", ["camera", "synthetic", "true"])
@pytest.mark.parametrize("env_id", [*IDS, "SlungLoad-v0"])
def test_check_env_passes_on_every_registered_id(env_id, mode):
    env = gym.make(env_id, observation_mode=mode, camera_scale=2)
    check_env(env.unwrapped, skip_render_check=True)
    if env_id != "SlungLoad-v0":
        steps = round(env.unwrapped.maneuver.duration / env.unwrapped.dt)
        assert env.spec.max_episode_steps == steps


def rollout(env, seed, steps=40):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(steps):
        action = np.concatenate(
            [obs["vehicle_position"] + rng.normal(0, 0.5, 3), rng.normal(0, 0.5, 3), np.zeros(3)]
        )
        obs, reward, _terminated, _truncated, _info = env.step(action)
        assert env.observation_space.contains(obs)
        out.append((obs["load_position"].copy(), reward))
    return out


def test_seeded_episodes_are_reproducible_bit_for_bit():
    env = SlungLoadEnv("circle", turbulence="light", wind_speed=3.0)
    a, b, c = rollout(env, 3), rollout(env, 3), rollout(env, 4)
    for (pa, ra), (pb, rb) in zip(a, b, strict=True):
        np.testing.assert_array_equal(pa, pb)
        assert ra == rb
    assert not np.array_equal(a[-1][0], c[-1][0])


def test_reward_is_minus_the_eq67_cost_with_terms_in_info():
    env = SlungLoadEnv("hover")
    obs, _ = env.reset(seed=0)
    hold = np.concatenate([obs["vehicle_position"], np.zeros(6)])
    for _ in range(120):  # through the 5 ft/s kick at 10 s
        obs, reward, *_, info = env.step(hold)
        assert reward == pytest.approx(-sum(info["cost"].values()))
        assert set(info["cost"]) == {"position", "velocity", "control"}
    assert reward < -1.0  # the kicked load is far from its reference


def test_bad_actions_and_arguments():
    env = SlungLoadEnv("hover")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action: commanded acceleration\[2\] is not finite"):
        env.step(np.array([0, 0, -34.0, 0, 0, 0, 0, 0, np.nan]))
    with pytest.raises(ValueError, match="action: expected shape"):
        env.step(np.zeros(3))
    _, _, _, _, info = env.step(np.array([0, 0, -34.0, 50, 0, 0, 30, 0, 0]))
    assert info["saturated"] == 2
    with pytest.raises(ValueError, match="maneuver: unknown 'figure8'; known: hover"):
        SlungLoadEnv("figure8")
    with pytest.raises(ValueError, match="observation_mode"):
        SlungLoadEnv(observation_mode="lidar")
    with pytest.raises(ValueError, match="guidance_period"):
        SlungLoadEnv(guidance_period=0.015)
    with pytest.raises(ValueError, match="turbulence"):
        SlungLoadEnv(turbulence="hurricane")


def test_ground_contact_terminates():
    env = SlungLoadEnv("hover")
    obs, _ = env.reset(seed=0)
    dive = np.concatenate([obs["vehicle_position"] + np.array([0.0, 0.0, 40.0]), np.zeros(6)])
    for _ in range(300):
        obs, _reward, terminated, truncated, info = env.step(dive)
        if terminated:
            break
    assert terminated and info["failure"] == "ground contact" and not truncated


# The through-the-env figures are deterministic: a fixed seed, and in the "synthetic" mode
# its seeded noise; they are asserted as measured (to 14 digits), docs/environment.md's rounded
# figures beside. What can move them is round-off in the compiled (numba) code: a fresh
# build for a generic x86-64 CPU (NUMBA_CPU_NAME=generic: no FMA/AVX, a cold cache) against
# the warm native cache moved VI-DDP's true-mode figure by 3e-14 relative and its load
# trajectory by 1e-13 m over the 90 s; the reference follower's not at all. FIGURE_RTOL
# leaves 3000x that for other compilers and libms, still 7 digits below the rounding of
# docs/environment.md.
FIGURE_RTOL = 1e-10  # relative


def test_controllers_through_the_env_reproduce_section_7():
    # Hover with the 5 and 10 ft/s kicks, true state (Sec. 7.3's error-free navigation).
    # docs/environment.md: 25-35 s after the 10 ft/s kick, reference follower 12.6 ft (Fig. 9:
    # a large oscillation), VI-DDP 0.02 ft (Fig. 18).
    env = SlungLoadEnv("hover", observation_mode="true")
    late, returns = {}, {}
    for name in ("reference", "vi-ddp"):
        observations, rewards, infos = run_controller(env, make_controller(name), seed=0)
        assert infos[-1]["failure"] == "" and len(rewards) == 900
        t = np.array([o["time"][0] for o in observations])
        error = (
            np.array([o["load_position"][0] - o["reference_position"][0, 0] for o in observations])
            / FT
        )
        late[name] = float(np.max(np.abs(error[(t >= 75) & (t < 85)])))
        returns[name] = float(np.sum(rewards))
    assert late == pytest.approx(TRUE_LATE, rel=FIGURE_RTOL)
    assert returns == pytest.approx(TRUE_RETURNS, rel=FIGURE_RTOL)
    # docs/environment.md
    assert round(late["reference"], 1) == 12.6 and round(late["vi-ddp"], 2) == 0.02


TRUE_LATE = {
    "reference": 12.603975581950,
    "vi-ddp": 0.01610312476165696,
}  # [ft] max |x error| 75-85 s
TRUE_RETURNS = {"reference": -21595.101888691, "vi-ddp": -2641.691769160174}


def test_learner_wrapper_is_accepted_by_stable_baselines3_and_drives_the_command():
    import pickle

    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    from slung_env.wrappers import ReferenceOffsetAction, learner_env

    env = learner_env(gym.make("SlungLoadHover-v0"))
    sb3_check_env(env, warn=False)
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    inner = ReferenceOffsetAction(SlungLoadEnv("hover"))
    inner.reset(seed=0)
    command = inner.action(np.array([0.5, 0.0, -1.0]))
    ref = inner.unwrapped.task.vehicle_reference(0.0)
    np.testing.assert_allclose(command[:3], ref.position + np.array([2.5, 0.0, -5.0]))
    np.testing.assert_array_equal(command[3:], np.concatenate([ref.velocity, ref.acceleration]))
    with pytest.raises(ValueError, match="action: expected 3 finite"):
        inner.step(np.array([np.nan, 0.0, 0.0]))
    # subprocess vector envs send their env factories through cloudpickle; the raw env (with
    # its world mid-episode) pickles with the standard library too
    import cloudpickle

    clone = cloudpickle.loads(cloudpickle.dumps(env))
    assert clone.observation_space == env.observation_space
    raw = SlungLoadEnv("hover")
    raw.reset(seed=1)
    copy = pickle.loads(pickle.dumps(raw))
    hold = np.concatenate([raw._truth.vehicle_position, np.zeros(6)])
    np.testing.assert_array_equal(
        raw.step(hold)[0]["load_position"], copy.step(hold)[0]["load_position"]
    )


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_make_vec_matches_single_envs(mode):
    from slung_env.wrappers import ReferenceOffsetAction

    envs = gym.make_vec(
        "SlungLoadCircle-v0", num_envs=2, vectorization_mode=mode, wrappers=[ReferenceOffsetAction]
    )
    obs, _ = envs.reset(seed=[5, 6])
    actions = np.array([[0.2, -0.1, 0.0], [0.0, 0.3, 0.1]], dtype=np.float32)
    for _ in range(5):
        obs, rewards, *_ = envs.step(actions)
    envs.close()
    for i, seed in enumerate((5, 6)):
        single = ReferenceOffsetAction(gym.make("SlungLoadCircle-v0"))
        single.reset(seed=seed)
        for _ in range(5):
            o, r, *_ = single.step(actions[i])
        np.testing.assert_array_equal(obs["load_position"][i], o["load_position"])
        assert rewards[i] == r


def test_rgb_array_render_shows_the_scene():
    env = gym.make("SlungLoadHover-v0", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (400, 800, 3) and frame.dtype == np.uint8
    assert env.metadata["render_fps"] == 10
    # the vehicle (blue) and the bucket (orange) are drawn
    assert np.any(np.all(frame == (40, 90, 220), axis=-1))
    assert np.any(np.all(frame == (240, 140, 30), axis=-1))
    assert SlungLoadEnv("hover").render() is None
    with pytest.raises(ValueError, match="render_mode"):
        SlungLoadEnv("hover", render_mode="human")


def test_domain_randomization_draws_new_worlds_and_keeps_the_nominal_task():
    from slung_env.env import DomainRandomization

    dr = DomainRandomization(load_mass=(2.0, 6.0), cable_length=(12.0, 16.0), wind_speed=(0, 4))
    env = SlungLoadEnv("hover", randomization=dr)
    drawn = [env.reset(seed=s)[1]["randomized"] for s in range(5)]
    masses = [d["load_mass"] for d in drawn]
    assert all(2.0 <= m <= 6.0 for m in masses) and len(set(masses)) == 5
    assert env.task.load_mass == pytest.approx(3.810, abs=1e-3)  # what a controller knows
    assert env.reset(seed=2)[1]["randomized"] == drawn[2]
    with pytest.raises(ValueError, match="load_mass: expected a range"):
        DomainRandomization(load_mass=(5.0, 1.0))


def test_charged_latency_delays_the_command():
    # From hover, command 1 m/s^2 north (holding the current position and velocity, as the
    # learner wrapper does), charging 0.05 s of compute time per step. Measured vehicle speed
    # after 0.3 s: 0.041 m/s without latency, 0.028 m/s with; both ~1.37 m/s after 2 s (the
    # previous command keeps running meanwhile, so only changes of command are delayed).
    def speeds(latency):
        env = SlungLoadEnv("hover", charge_latency=True, observation_mode="true")
        obs, _ = env.reset(seed=0)
        obs, *_ = env.step(np.concatenate([obs["vehicle_position"], np.zeros(6)]))  # hold first
        out = []
        for _ in range(20):
            env.charge_compute_time(latency)
            command = np.concatenate(
                [obs["vehicle_position"], obs["vehicle_velocity"], [1.0, 0.0, 0.0]]
            )
            obs, *_ = env.step(command)
            out.append(obs["vehicle_velocity"][0])
        return np.array(out)

    fast, slow = speeds(0.0), speeds(0.05)
    assert np.all(slow[1:6] < 0.85 * fast[1:6])
    assert slow[-1] == pytest.approx(fast[-1], rel=0.05)
    with pytest.raises(ValueError, match="seconds"):
        SlungLoadEnv("hover").charge_compute_time(-1.0)


def test_synthetic_sensing_vi_ddp_holds_the_paper_figures():
    # Navigation errors on, the load UKF fed by the camera's geometric output (1 px noise, 2%
    # drop-outs, a frame per 0.133 s with that latency). Scored on the TRUTH (info). Measured:
    # VI-DDP steady error before the big kick (40-50 s) 0.52 ft (paper, Sec. 7.2: < 2.5 ft),
    # 0.14 ft left 25-35 s after the 10 ft/s kick (0.54 and 0.17 ft before the command lead,
    # 0.43 and 0.25 ft before the planners' drag model and the wind states, issue 14);
    # reference follower 12.6 ft; load estimate
    # error RMS 0.44 ft (the navigation's attitude error, Fig. 13); 677 frames in 90 s.
    env = SlungLoadEnv("hover", observation_mode="synthetic")
    out = {}
    for name in ("reference", "vi-ddp"):
        observations, _, infos = run_controller(env, make_controller(name), seed=0)
        t = np.array([i["truth"]["time"] for i in infos[1:]])
        load = np.array([i["truth"]["load_position"] for i in infos[1:]])
        ref = env.task.load_reference(t).position
        error = np.linalg.norm((load - ref)[:, :2], axis=1) / FT
        estimate = np.array([o["load_position"] for o in observations[1:]])
        lid = np.array([i["truth"]["attachment_position"] for i in infos[1:]])
        out[name] = {
            "steady": np.max(error[(t >= 40) & (t < 50)]),
            "late": np.max(np.abs((load - ref)[(t >= 75) & (t < 85), 0])) / FT,
            "estimate": np.sqrt(np.mean(np.sum((estimate - lid)[:, :2] ** 2, axis=1))) / FT,
            "frames": infos[-1]["frames"],
        }
    for name, figures in SYNTHETIC_FIGURES.items():
        assert out[name] == pytest.approx(figures, rel=FIGURE_RTOL), name
    vi, ref = out["vi-ddp"], out["reference"]
    assert vi["steady"] < 2.5  # the paper's bound
    assert (round(vi["steady"], 2), round(vi["late"], 2), round(ref["late"], 1)) == (
        0.52,
        0.14,
        12.6,
    )  # docs/environment.md
    assert round(vi["estimate"], 2) == 0.44 and vi["frames"] == 677  # as measured


SYNTHETIC_FIGURES = {  # [ft] measured, frames
    # the load estimate with the wind states, started from the observer's wind
    # (0.43317667232189 with estimate_wind=False)
    "reference": {"steady": 7.1522080003693, "late": 12.603975581950, "estimate": 0.43217935433357,
                  "frames": 677},
    "vi-ddp": {"steady": 0.5181172413490347, "late": 0.13831188531577918,
               "estimate": 0.43911083414582525, "frames": 677},
}  # fmt: skip


@pytest.mark.parametrize(
    ("maneuver", "window"), [("waypoint", (25.0, 45.0)), ("circle", (25.0, 80.0))]
)
def test_vi_and_euler_ddp_track_better_than_the_reference_after_the_transient(maneuver, window):
    # Navigation errors on, synthetic camera. Measured horizontal load error RMS after the
    # transient, reference / VI-DDP / Euler-DDP: way-point 15.5 / 0.38 / 0.43 ft, circle
    # 6.70 / 0.40 / 0.46 ft (the paper's Figs. 14-17 against 10-11). (Before the command lead:
    # 0.40 / 0.44 and 0.40 / 0.47 ft; before the wind states and the planners' drag, issue 14:
    # 0.36 / 0.40 and 0.48 / 0.56 ft.)
    env = SlungLoadEnv(maneuver, observation_mode="synthetic")
    rms = {}
    for name in ("reference", "vi-ddp", "euler-ddp"):
        _, _, infos = run_controller(env, make_controller(name), seed=0)
        t = np.array([i["truth"]["time"] for i in infos[1:]])
        load = np.array([i["truth"]["load_position"] for i in infos[1:]])
        error = np.linalg.norm((load - env.task.load_reference(t).position)[:, :2], axis=1) / FT
        w = (t >= window[0]) & (t < window[1])
        rms[name] = float(np.sqrt(np.mean(error[w] ** 2)))
    assert rms == pytest.approx(TRACKING_RMS[maneuver], rel=FIGURE_RTOL)
    readme = {"waypoint": (15.5, 0.38, 0.43), "circle": (6.7, 0.40, 0.46)}[maneuver]
    assert (round(rms["reference"], 1), round(rms["vi-ddp"], 2), round(rms["euler-ddp"], 2)) == (
        readme
    )


TRACKING_RMS = {  # [ft] horizontal load error RMS after the transient, measured
    "waypoint": {"reference": 15.526950626519, "vi-ddp": 0.3849629553359532,
                 "euler-ddp": 0.43016142052439976},
    "circle": {"reference": 6.7231580771484, "vi-ddp": 0.39520163754370186,
               "euler-ddp": 0.4642697786138643},
}  # fmt: skip


@settings(max_examples=12, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    maneuver=st.sampled_from(["hover", "waypoint", "circle", "waypoint_smooth"]),
    mode=st.sampled_from(["synthetic", "true", "camera"]),
    wind=st.floats(0.0, 8.0),
    turbulence=st.sampled_from(["none", "light", "moderate"]),
    navigation_errors=st.booleans(),
    spread=st.floats(0.1, 20.0),
)
def test_every_observation_lies_in_its_space(
    seed, maneuver, mode, wind, turbulence, navigation_errors, spread
):
    env = SlungLoadEnv(
        maneuver,
        observation_mode=mode,
        wind_speed=wind,
        turbulence=turbulence,
        navigation_errors=navigation_errors,
        camera_scale=4,
    )
    obs, _ = env.reset(seed=seed)
    assert env.observation_space.contains(obs)
    rng = np.random.default_rng(seed)
    for _ in range(25):
        action = np.concatenate(
            [
                obs["vehicle_position"] + rng.normal(0, spread, 3),
                rng.normal(0, spread / 4, 3),
                rng.normal(0, spread / 8, 3),
            ]
        )
        obs, reward, terminated, truncated, _ = env.step(action)
        assert env.observation_space.contains(obs)
        assert np.isfinite(reward)
        if terminated or truncated:
            break


@pytest.mark.parametrize("lengths", [(1e-6, 1e-6), (0.1, 14.0), (12.0, 150.0)])
def test_randomized_cable_length_outside_the_physical_range_is_refused(lengths):
    from slung_env.env import DomainRandomization

    # 1e-6 m used to hang World.step (8e11 substeps); refused where the range is given
    with pytest.raises(ValueError, match=r"^cable_length: .*within \[1.0, 100.0\] m"):
        DomainRandomization(cable_length=lengths)
    DomainRandomization(cable_length=(1.0, 100.0))  # the ends are allowed


@pytest.mark.parametrize(
    ("keyword", "value"),
    [
        ("navigation_errors", "off"),  # truthy: the errors used to stay on
        ("navigation_errors", 0),
        ("navigation_errors", None),
        ("charge_latency", "no"),
        ("charge_latency", 1),
        ("turbulence", 3),
        ("maneuver", 5),
        ("maneuver", ("hover", 5)),
        ("maneuver", {"hover": 1}),
        ("observation_mode", ["true"]),
        ("guidance_period", True),
        ("guidance_period", np.nan),
        ("guidance_period", "0.1"),
        ("duration", True),
        ("world", "default"),
        ("sensing", {"camera": None}),
    ],
)
def test_keyword_arguments_of_the_wrong_type_are_refused_naming_them(keyword, value):
    with pytest.raises(ValueError, match=rf"^{keyword}: "):
        SlungLoadEnv(**{keyword: value})


def test_numpy_bools_are_bools():
    env = SlungLoadEnv(navigation_errors=np.bool_(False), charge_latency=np.False_)
    assert env.charge_latency is False
    assert (
        env.sensing_params.navigation
        == SlungLoadEnv(navigation_errors=False).sensing_params.navigation
    )
    assert env.sensing_params.navigation != SlungLoadEnv().sensing_params.navigation


def test_step_after_the_episode_ended_raises_until_reset():
    hold = np.zeros(9)
    # terminated by ground contact: vehicle, line and load moved 40 m down, under the ground
    env = SlungLoadEnv("hover", observation_mode="true")
    obs, _ = env.reset(seed=0)
    hold[:3] = obs["vehicle_position"]
    world = env._world
    world._xv[2] += 40.0
    world._px[:, 2] += 40.0
    world._xl[2] += 40.0
    *_, terminated, truncated, info = env.step(hold)
    assert terminated and not truncated and info["failure"] == "ground contact"
    with pytest.raises(
        RuntimeError, match=r"step: the episode has ended \(terminated\).*reset\(\)"
    ):
        env.step(hold)
    # terminated by a SimulationError: the clock used to run on with the truth frozen
    env.reset(seed=0)
    env._world._xl[3] = np.nan
    *_, terminated, _, info = env.step(hold)
    assert terminated and "non-finite" in info["failure"]
    with pytest.raises(RuntimeError, match=r"reset\(\)"):
        env.step(hold)
    env.reset(seed=0)
    assert not env.step(hold)[2]  # a reset starts afresh
    # truncated at the end of the maneuver
    env = SlungLoadEnv("hover", duration=0.3, observation_mode="true")
    env.reset(seed=0)
    ends = [env.step(hold)[3] for _ in range(3)]
    assert ends == [False, False, True]
    with pytest.raises(RuntimeError, match=r"step: the episode has ended \(truncated\).*reset\(\)"):
        env.step(hold)


def test_reset_refuses_unknown_options_naming_them():
    env = SlungLoadEnv("hover", observation_mode="true")
    env.reset(seed=0, options=None)
    env.reset(seed=0, options={})
    with pytest.raises(ValueError, match=r"^options: unknown key\(s\) \['load_mass'\]; allowed: "):
        env.reset(seed=0, options={"load_mass": 5.0})
    with pytest.raises(ValueError, match=r"^options: must be None or a dict"):
        env.reset(seed=0, options=["load_mass"])


def run_to_the_end(env):
    """Hold the start position until the episode ends; (steps, final time, terminated)."""
    obs, _ = env.reset(seed=0)
    hold = np.concatenate([obs["vehicle_position"], np.zeros(6)])
    steps = 0
    while True:
        obs, _, terminated, truncated, _ = env.step(hold)
        steps += 1
        if terminated or truncated:
            return steps, float(obs["time"][0]), terminated


@pytest.mark.parametrize(
    ("changes", "end", "steps"),
    [
        ({"guidance_period": 0.05}, 90.0, 1800),  # used to stop at 45 s (900 steps)
        ({"duration": 120.0}, 120.0, 1200),  # used to be cut at 900 steps
        ({"duration": 30.05}, 30.1, 301),  # not a whole number of periods: the next one
    ],
)
def test_registered_ids_truncate_at_the_maneuvers_end_whatever_the_period_and_duration(
    changes, end, steps
):
    env = gym.make("SlungLoadHover-v0", observation_mode="true", **changes)
    assert env.spec.max_episode_steps == steps
    assert run_to_the_end(env) == (steps, pytest.approx(end), False)


def test_the_native_batch_of_a_registered_id_truncates_at_the_maneuvers_end():
    # 920 one-tick steps: a fixed 900 of the registration used to cut the episode at 9.0 s
    envs = gym.make_vec(
        "SlungLoadHover-v0",
        2,
        vectorization_mode="vector_entry_point",
        observation_mode="true",
        guidance_period=0.01,
        duration=9.2,
    )
    obs, _ = envs.reset(seed=0)
    hold = np.concatenate([obs["vehicle_position"], np.zeros((2, 6))], axis=1)
    steps = 0
    while True:
        obs, _, terminated, truncated, _ = envs.step(hold)
        steps += 1
        assert not terminated.any()
        if truncated.any() or steps > 1000:
            break
    assert steps == 920 and truncated.all()
    np.testing.assert_allclose(obs["time"][:, 0], 9.2)


def test_a_world_too_fine_to_step_is_refused_when_the_env_is_built():
    from slung_env.sim.world import WorldParams

    with pytest.raises(ValueError, match=r"^substeps: .*implicit_time_step=1e-08"):
        SlungLoadEnv(world=WorldParams(implicit_time_step=1e-8))


MEMORY_STEPS = 3000  # random-command steps (three 90 s hover episodes and their resets)
# Python and numpy memory held, change over the second half of MEMORY_STEPS (tracemalloc,
# exact): measured 0.012 MB in both modes (bounded caches; both halves hold the current
# episode's objects).
# A history kept per step would show: 300 B per tick is 4.5 MB over 1500 steps.
TRACED_GROWTH_MB = 0.5
# The resident set moves in malloc's chunks, not per object: its heap grows and trims by
# 128 kB and more, hence 0.5 MB for the synthetic env. The camera env allocates and frees
# frame-sized arrays (a 1360 x 1024 channel is 1.4 MB) at every one of its 2250 frames, which
# malloc keeps or gives back in arenas: -5.6 to +12.7 MB measured over MEMORY_STEPS. 16 MB
# still catches a native leak of 7 kB per frame (a leaked frame would be 3 GB).
MEMORY_NOISE_MB = {"synthetic": 0.5, "camera": 16.0}
ONE_ENV_NOISE_MB = {"synthetic": 0.5, "camera": 2.3}


@pytest.mark.parametrize(
    ("mode", "one_env_mb"),
    [
        ("synthetic", 0.1),  # docs/environment.md 0.1 MB; measured 0.00-0.03 MB
        # docs/environment.md 6-10 MB; measured 9.8, 9.8, 9.8, 8.6 and 12.8 MB before the wind
        # states, 6.4, 6.4, 6.4 and 7.1 MB with them, whose traced memory is the same (4.649
        # against 4.647 MB: the resident set follows malloc's arenas, which the 6-state
        # filter's allocations leave in another state)
        pytest.param("camera", 8.1, marks=pytest.mark.slow),
    ],
)
def test_memory_figures_one_env_and_flat_over_long_episodes(mode, one_env_mb):
    # docs/environment.md: a synthetic env adds 0.1 MB and a camera env 9 MB (its renderer),
    # flat over long episodes. `env_bench.memory_figures`, with a shorter run than its 20,000 steps.
    # The first episodes make one-off allocations (0.5 MB: after a 300-step warm-up the
    # synthetic env grew 0.52 MB over 3000 steps and 0.55 MB over 12,000), so the warm-up
    # is two episodes. In a fresh process: the resident set is the process's, and the
    # garbage of the tests before (their envs) freed meanwhile once made it shrink by 18 MB.
    import json
    import subprocess
    import sys

    code = (
        "import json; from slung_env.env_bench import memory_figures; print(json.dumps("
        f"memory_figures(long_steps={MEMORY_STEPS}, observation_mode={mode!r}, warm_steps=2000)))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    figures = json.loads(done.stdout.strip().splitlines()[-1])
    assert figures["steps"] == MEMORY_STEPS
    assert abs(figures["traced_growth_mb"]) < TRACED_GROWTH_MB, figures
    assert abs(figures["growth_mb"]) < MEMORY_NOISE_MB[mode], figures
    assert figures["one_env_mb"] == pytest.approx(one_env_mb, abs=ONE_ENV_NOISE_MB[mode]), figures


def test_the_wind_estimate_in_every_mode_and_the_wind_resets_in_info():
    """obs["wind_estimate"] (3,) [m/s] NED, z = 0: in "true" mode the world's air velocity at
    the load (the steady wind at reset, then the last tick's steady + gust); in "synthetic"
    and "camera" the load UKF's wind states (zeros with estimate_wind=False).
    info["wind_resets"] counts the diverged wind estimates reset since reset."""
    from slung_env.sensing.load_estimator import LoadEstimatorParams
    from slung_env.sensing.pipeline import SensingParams

    kw = dict(wind_speed=5.0, wind_direction=0.5, turbulence="light", duration=3.0)
    env = SlungLoadEnv("hover", observation_mode="true", **kw)
    obs, _ = env.reset(seed=1)
    np.testing.assert_allclose(obs["wind_estimate"], [5 * np.cos(0.5), 5 * np.sin(0.5), 0.0])
    hold = np.concatenate([obs["vehicle_position"], np.zeros(6)])
    for _ in range(5):
        obs, _, _, _, info = env.step(hold)
        np.testing.assert_array_equal(obs["wind_estimate"][:2], env._world._wind_now[:2])
        assert obs["wind_estimate"][2] == 0.0 and info["wind_resets"] == 0
    assert not np.allclose(obs["wind_estimate"][:2], [5 * np.cos(0.5), 5 * np.sin(0.5)])  # gust
    for mode in ("synthetic", "camera"):
        env = SlungLoadEnv("hover", observation_mode=mode, camera_scale=4, **kw)
        obs, _ = env.reset(seed=1)
        # the prior: the wind the flight controller's observer implies (sensing.wind_prior)
        np.testing.assert_allclose(
            obs["wind_estimate"], [5 * np.cos(0.5), 5 * np.sin(0.5), 0.0], rtol=0, atol=0.05
        )
        for _ in range(20):
            obs, _, _, _, info = env.step(hold)
        estimator = env._sensing.estimator
        np.testing.assert_array_equal(obs["wind_estimate"][:2], estimator.wind)
        assert obs["wind_estimate"][2] == 0.0 and np.linalg.norm(estimator.wind) > 2.0
        assert info["wind_resets"] == 0
        # a diverged wind (50 m/s) is reset at the next step and counted in info
        x = estimator.state
        x[4:] = [50.0, 0.0]
        estimator.filter.reset(x, estimator.covariance)
        obs, _, _, _, info = env.step(hold)
        assert info["wind_resets"] == 1 and np.linalg.norm(obs["wind_estimate"]) < 10.0
    four = SensingParams(estimator=LoadEstimatorParams(estimate_wind=False))
    env = SlungLoadEnv("hover", observation_mode="synthetic", sensing=four, **kw)
    obs, _ = env.reset(seed=1)
    for _ in range(5):
        obs, _, _, _, info = env.step(hold)
        np.testing.assert_array_equal(obs["wind_estimate"], np.zeros(3))
        assert info["wind_resets"] == 0
