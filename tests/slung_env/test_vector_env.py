"""SlungLoadVectorEnv: env i equals SlungLoadEnv with seed s + i in a SyncVectorEnv."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from hypothesis import given, settings
from hypothesis import strategies as st

from slung_env.env import DomainRandomization, SlungLoadEnv
from slung_env.maneuvers.obstacles import body_clearance
from slung_env.sensing.load_estimator import LoadEstimatorParams
from slung_env.sensing.pipeline import SensingParams
from slung_env.sim.world import WorldParams
from slung_env.vector_env import SlungLoadVectorEnv

# Round-off: the batch runs the same compiled physics and sensing kernels as the single env,
# but a few reductions (norms, 3 x 3 products) are summed in another order, and differences of
# a few ulp grow through the closed loop; 1e-9 relative (the contract) is far above them.
RTOL = 1e-9


def _compare(batch, reference, path="") -> None:
    """Assert two (nested) results equal: arrays to RTOL, objects and masks exactly."""
    if isinstance(reference, tuple):
        for k, (x, y) in enumerate(zip(batch, reference, strict=True)):
            _compare(x, y, f"{path}[{k}]")
        return
    if isinstance(reference, dict):
        assert set(batch) == set(reference), f"{path}: keys differ {set(batch) ^ set(reference)}"
        for key in reference:
            _compare(batch[key], reference[key], f"{path}/{key}")
        return
    a, b = np.asarray(batch), np.asarray(reference)
    assert a.shape == b.shape, f"{path}: shape {a.shape} != {b.shape}"
    if b.dtype == object:
        for x, y in zip(a, b, strict=True):
            if isinstance(y, dict):
                _compare(x, y, path)
            elif isinstance(y, np.ndarray):
                np.testing.assert_allclose(x, y, rtol=RTOL, atol=RTOL, err_msg=path)
            else:
                assert x == y, f"{path}: {x!r} != {y!r}"
        return
    assert a.dtype == b.dtype, f"{path}: dtype {a.dtype} != {b.dtype}"
    if b.dtype == np.bool_ or np.issubdtype(b.dtype, np.integer):
        np.testing.assert_array_equal(a, b, err_msg=path)
    else:
        np.testing.assert_allclose(a, b, rtol=RTOL, atol=RTOL, err_msg=path)


def _policy(obs, rng, cable=14.15):
    """Commands around the vehicle reference, noisy enough to swing the load."""
    n = obs["time"].shape[0]
    position = obs["reference_position"][:, 0] - np.array([0.0, 0.0, cable])
    noise = rng.normal(0.0, 1.0, (n, 9)) * np.array([2, 2, 1, 1, 1, 0.5, 1, 1, 0.3])
    return np.concatenate([position, np.zeros((n, 6))], axis=1) + noise


def _run_side_by_side(
    n,
    steps,
    seed,
    autoreset=AutoresetMode.NEXT_STEP,
    env_id=None,
    policy=None,
    on_step=None,
    **kw,
):
    """Step a batch and a SyncVectorEnv of single envs with the same actions (`policy(obs,
    rng)`, `_policy` by default), comparing every result; `on_step(step, batch_result,
    sync_result, batch)` after each step."""
    policy = _policy if policy is None else policy
    if env_id is None:
        batch = SlungLoadVectorEnv(n, autoreset_mode=autoreset, **kw)
        sync = SyncVectorEnv(
            [lambda: SlungLoadEnv(**kw) for _ in range(n)], autoreset_mode=autoreset
        )
    else:
        batch = gym.make_vec(env_id, n, vectorization_mode="vector_entry_point",
                             autoreset_mode=autoreset, **kw)  # fmt: skip
        sync = gym.make_vec(env_id, n, vectorization_mode="sync",
                            vector_kwargs={"autoreset_mode": autoreset}, **kw)  # fmt: skip
    results = [batch.reset(seed=seed), sync.reset(seed=seed)]
    _compare(results[0], results[1], "reset")
    rng = np.random.default_rng(seed)
    dones = 0
    for step in range(steps):
        actions = policy(results[1][0], rng)
        results = [batch.step(actions), sync.step(actions)]
        _compare(results[0], results[1], f"step {step}")
        if on_step is not None:
            on_step(step, results[0], results[1], batch)
        dones += int(np.sum(results[1][2] | results[1][3]))
    return batch, sync, dones


CASES = {
    "true state": dict(maneuver="hover", observation_mode="true", duration=2.0),
    "synthetic, wind and turbulence": dict(
        maneuver="circle", observation_mode="synthetic", duration=2.5, wind_speed=4.0,
        wind_direction=1.0, turbulence="moderate",
    ),
    "synthetic, randomized, maneuver mix": dict(
        maneuver=("hover", "waypoint", "circle"), observation_mode="synthetic", duration=1.5,
        turbulence="light",
        randomization=DomainRandomization(
            load_mass=(2.0, 6.0), cable_length=(10.0, 18.0), wind_speed=(0.0, 6.0)
        ),
    ),
    # the reference line integrator: the batch once ran the implicit one whatever the world said
    "true state, explicit line": dict(
        maneuver="waypoint", observation_mode="true", duration=1.5,
        world=WorldParams(line_integrator="explicit"),
    ),
    "synthetic, error-free navigation, kicks": dict(
        maneuver="hover", observation_mode="synthetic", navigation_errors=False,
        kicks=None, duration=12.0,
    ),
    # the wind estimate acquiring a steady wind (wind_estimate, and the hook velocities the
    # drag needs, through the rollback and replay), and the true mode's air velocity
    "synthetic, steady 5 m/s wind and light turbulence": dict(
        maneuver="waypoint", observation_mode="synthetic", duration=6.0, wind_speed=5.0,
        wind_direction=-2.0, turbulence="light",
    ),
    "true state, wind and turbulence": dict(
        maneuver="circle", observation_mode="true", duration=2.0, wind_speed=6.0,
        turbulence="light",
    ),
    "synthetic, the 4-state filter": dict(
        maneuver="hover", observation_mode="synthetic", duration=2.0, wind_speed=5.0,
        sensing=SensingParams(estimator=LoadEstimatorParams(estimate_wind=False)),
    ),
}  # fmt: skip


@pytest.mark.parametrize("case", list(CASES))
def test_batch_equals_sync_vector_env_of_single_envs_through_autoresets(case):
    kw = CASES[case]
    steps = 130 if kw["duration"] > 5 else 60
    _, _, dones = _run_side_by_side(3, steps, seed=11, **kw)
    assert dones >= 3  # every env went through at least one autoreset


def test_same_step_autoreset_and_the_time_limit_of_the_registered_ids():
    _, _, dones = _run_side_by_side(
        2, 45, seed=3, autoreset=AutoresetMode.SAME_STEP, env_id="SlungLoadWaypoint-v0",
        observation_mode="synthetic", max_episode_steps=20, turbulence="light",
    )  # fmt: skip
    assert dones == 4  # truncated at 20 steps by the TimeLimit, twice each


def test_make_vec_finds_the_native_batch_for_every_registered_id():
    for env_id in ("SlungLoad-v0", "SlungLoadHover-v0", "SlungLoadCircle-v0"):
        envs = gym.make_vec(env_id, 4, vectorization_mode="vector_entry_point",
                            observation_mode="synthetic")  # fmt: skip
        assert isinstance(envs, SlungLoadVectorEnv) and envs.num_envs == 4
        obs, _ = envs.reset(seed=0)
        assert envs.observation_space.contains(obs)
        assert envs.single_observation_space == SlungLoadEnv().observation_space
        obs, *_ = envs.step(_policy(obs, np.random.default_rng(0)))
        assert envs.observation_space.contains(obs)
        # the spec has no fixed count: the batch truncates at the maneuver's end itself
        # (test_env.py::test_the_native_batch_of_a_registered_id_truncates_at_the_maneuvers_end)
        assert envs.max_episode_steps is None
        assert set(envs._state.episode_length) == {envs.envs[0].task.episode_length}


def test_a_broken_env_terminates_alone_with_its_failure():
    kw = dict(maneuver="hover", observation_mode="synthetic", duration=3.0)
    batch = SlungLoadVectorEnv(3, **kw)
    sync = SyncVectorEnv([lambda: SlungLoadEnv(**kw) for _ in range(3)])
    results = [batch.reset(seed=1), sync.reset(seed=1)]
    batch._state.xl[1, 0] = np.nan  # the bucket of env 1 only
    sync.envs[1].unwrapped._world._xl[0] = np.nan
    rng = np.random.default_rng(1)
    for step in range(4):
        actions = _policy(results[1][0], rng)
        results = [batch.step(actions), sync.step(actions)]
        _compare(results[0], results[1], f"step {step}")
        if step == 0:
            terminated, info = results[0][2], results[0][4]
            assert terminated.tolist() == [False, True, False]
            assert info["failure"][1] == "t = 0.010 s: the load became non-finite"
            assert np.all(np.isfinite(results[0][0]["load_position"]))  # the last good obs
            assert results[0][1][1] < 0 and np.isfinite(results[0][1][1])


def test_bad_input_is_refused_with_the_field_named():
    with pytest.raises(ValueError, match="observation_mode: the batched env supports"):
        SlungLoadVectorEnv(2)  # the single env's default is the camera
    with pytest.raises(ValueError, match="charge_latency"):
        SlungLoadVectorEnv(2, observation_mode="true", charge_latency=True)
    with pytest.raises(ValueError, match="num_envs"):
        SlungLoadVectorEnv(0, observation_mode="true")
    with pytest.raises(ValueError, match="maneuver: unknown 'loop'"):
        SlungLoadVectorEnv(2, observation_mode="true", maneuver="loop")  # the single env's
    envs = SlungLoadVectorEnv(3, observation_mode="true")
    with pytest.raises(RuntimeError, match="reset"):
        envs.step(np.zeros((3, 9)))
    obs, _ = envs.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions: expected shape \(3, 9\)"):
        envs.step(np.zeros((2, 9)))
    actions = _policy(obs, np.random.default_rng(0))
    actions[2, 4] = np.nan
    with pytest.raises(ValueError, match=r"env 2: action: commanded velocity\[1\] is not finite"):
        envs.step(actions)
    with pytest.raises(ValueError, match="seed: a list must have num_envs=3"):
        envs.reset(seed=[1, 2])


def test_seeded_batches_are_reproducible_and_seeds_are_s_plus_i():
    kw = dict(maneuver="circle", observation_mode="synthetic", turbulence="light")
    a, b = SlungLoadVectorEnv(2, **kw), SlungLoadVectorEnv(2, **kw)
    oa, _ = a.reset(seed=7)
    ob, _ = b.reset(seed=[7, 8])
    for _ in range(15):
        actions = _policy(oa, np.random.default_rng(0))
        oa, ra, *_ = a.step(actions)
        ob, rb, *_ = b.step(actions)
    for key in oa:
        np.testing.assert_array_equal(oa[key], ob[key])
    np.testing.assert_array_equal(ra, rb)
    assert a.get_attr("task") == a.tasks and len(a.tasks) == 2
    with pytest.raises(ValueError, match="private"):
        a.get_attr("_world")


@settings(max_examples=8, deadline=None, derandomize=True)
@given(
    seed=st.integers(0, 2**31 - 1),
    wind_speed=st.floats(0.0, 8.0),
    wind_direction=st.floats(-np.pi, np.pi),
    turbulence=st.sampled_from(["none", "light", "severe"]),
    mode=st.sampled_from(["true", "synthetic"]),
    maneuver=st.sampled_from(["hover", "waypoint", "circle", "waypoint_smooth"]),
)
def test_batch_equals_single_envs_over_arbitrary_conditions(
    seed, wind_speed, wind_direction, turbulence, mode, maneuver
):
    _run_side_by_side(
        2, 15, seed=seed, maneuver=maneuver, observation_mode=mode, wind_speed=wind_speed,
        wind_direction=wind_direction, turbulence=turbulence, duration=1.0,
    )  # fmt: skip


def test_thread_count_is_checked_and_does_not_change_the_numbers():
    kw = dict(maneuver="circle", observation_mode="synthetic", turbulence="light")
    one, every = SlungLoadVectorEnv(3, num_threads=1, **kw), SlungLoadVectorEnv(3, **kw)
    a, b = one.reset(seed=2)[0], every.reset(seed=2)[0]
    for _ in range(10):
        actions = _policy(a, np.random.default_rng(0))
        a, ra, *_ = one.step(actions)
        b, rb, *_ = every.step(actions)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])  # envs are independent: bit for bit
    np.testing.assert_array_equal(ra, rb)
    with pytest.raises(ValueError, match="num_threads: must be None or an integer in"):
        SlungLoadVectorEnv(2, num_threads=0, **kw)


def test_the_batch_resets_a_diverged_wind_as_the_single_env_does():
    """A wind estimate beyond wind_bound (injected in env 1, 40 m/s) is reset at the next
    step by both, counted in info["wind_resets"] for that env only; the envs then go on
    equal (and every wind_estimate with them)."""
    kw = dict(maneuver="hover", observation_mode="synthetic", duration=3.0, wind_speed=5.0)
    batch = SlungLoadVectorEnv(3, **kw)
    sync = SyncVectorEnv([lambda: SlungLoadEnv(**kw) for _ in range(3)])
    results = [batch.reset(seed=5), sync.reset(seed=5)]
    rng = np.random.default_rng(5)
    for step in range(25):
        if step == 10:
            estimator = sync.envs[1].unwrapped._sensing.estimator
            x = estimator.state
            x[4:] = [40.0, 0.0]
            estimator.filter.reset(x, estimator.covariance)
            batch._state.ukf_x[1] = x
        actions = _policy(results[1][0], rng)
        results = [batch.step(actions), sync.step(actions)]
        _compare(results[0], results[1], f"step {step}")
        expected = [0, 1, 0] if step >= 10 else [0, 0, 0]
        assert results[0][4]["wind_resets"].tolist() == expected
    assert np.all(np.abs(results[0][0]["wind_estimate"]) < 10.0)


# ------------------------------------------------------------------------------- obstacles

# Envs 0 and 1 fly about the straight reference (`_policy` with the reference velocity), which
# runs through the ridge and the slalom's poles: they collide (seed 0: at step 135 the load
# with the ridge, at 118 the vehicle with pole 1); env 2 flies it 8 m higher over the ridge or
# 8 m west of the poles and stays clear.
OBSTACLE_CASES = {
    "waypoint_ridge": dict(
        kw=dict(maneuver="waypoint_ridge", observation_mode="true", duration=16.0),
        clear_offset=(0.0, 0.0, -8.0), autoreset=AutoresetMode.NEXT_STEP, steps=140,
    ),
    "slalom": dict(
        kw=dict(maneuver="slalom", observation_mode="synthetic", duration=15.0),
        clear_offset=(0.0, -8.0, 0.0), autoreset=AutoresetMode.SAME_STEP, steps=125,
    ),
}  # fmt: skip


def _stepped_infos(info):
    """{env: the info holding its step's keys}: the step's info, or SAME_STEP's final_info
    for an env that finished (its step's keys then moved there)."""
    out = {i: info for i in np.flatnonzero(info.get("_clearance", []))}
    if "final_info" in info:
        out.update({i: info["final_info"] for i in np.flatnonzero(info["_final_info"])})
    return out


def _clearance_of_its_truth(batch, info, i):
    """`body_clearance` on the truth the batch reports for env i (its task's obstacles)."""
    truth = info["truth"]
    return body_clearance(
        batch.envs[i].task.obstacles,
        truth["vehicle_position"][i],
        truth["hook_position"][i],
        truth["load_position"][i],
    )


@pytest.mark.parametrize("name", list(OBSTACLE_CASES))
def test_obstacle_maneuvers_equal_single_envs_with_and_without_collisions(name):
    """The batch terminates on the collisions of the single envs, with the same failure
    strings, terminations and clearances (the whole results compared by `_run_side_by_side`);
    the clearance of the batch's own truth is `body_clearance`'s bit for bit."""
    case = OBSTACLE_CASES[name]
    offset = np.concatenate([case["clear_offset"], np.zeros(6)])

    def policy(obs, rng):
        actions = _policy(obs, rng)
        actions[:, 3:6] += obs["reference_velocity"][:, 0]  # along the reference
        actions[2] += offset
        return actions

    failures: dict[int, list[str]] = {0: [], 1: [], 2: []}
    clearances = []

    def on_step(step, batch_result, sync_result, batch):
        terminated, info = batch_result[2], batch_result[4]
        single = _stepped_infos(sync_result[4])
        for i, source in _stepped_infos(info).items():
            # equal to the single env's bit for bit, not only to RTOL: here (no wind) the
            # truths are the same floats, and the clearance of a truth is computed identically
            assert source["clearance"][i] == single[i]["clearance"][i], f"step {step}, env {i}"
            expected = _clearance_of_its_truth(batch, source, i)
            got = (source["clearance"][i], source["clearance_body"][i],
                   source["clearance_obstacle"][i])  # fmt: skip
            assert got[1:] == expected[1:], f"step {step}, env {i}: {got} != {expected}"
            # bit for bit: the same kernels on the same floats in the same order
            assert np.float64(got[0]).tobytes() == np.float64(expected[0]).tobytes(), (
                f"step {step}, env {i}: {got[0]!r} != {expected[0]!r}"
            )
            if terminated[i]:
                failures[i].append(source["failure"][i])
        clearances.append(sync_result[4]["clearance"].copy())

    _run_side_by_side(
        3, case["steps"], seed=0, autoreset=case["autoreset"], policy=policy, on_step=on_step,
        **case["kw"],
    )  # fmt: skip
    assert failures[2] == []  # the clear env flew on
    for i in (0, 1):
        assert len(failures[i]) == 1 and failures[i][0].startswith("collision: "), failures
    obstacle = "ridge" if name == "waypoint_ridge" else "pole 1"
    assert {f.split(" with obstacle ")[1] for f in failures[0] + failures[1]} == {repr(obstacle)}
    clearances = np.array(clearances)
    assert np.all(np.isfinite(clearances)) and clearances[:, 2].min() > 0.0


def test_a_maneuver_mix_with_and_without_obstacles():
    """("hover", "slalom"): each env measures its own maneuver's obstacles (the hover none:
    inf, "", ""); in a mix of two obstacle maneuvers each finds its own rows of the table."""

    seen = set()

    def on_step(step, batch_result, sync_result, batch):
        stepped = batch_result[4].get("_clearance", [])  # none: every env reset this step
        info = batch_result[4]
        maneuvers = batch.get_attr("maneuver")
        for i in np.flatnonzero(stepped):
            task, maneuver = batch.tasks[i], maneuvers[i]
            seen.add(maneuver.name)
            if len(task.obstacles):
                assert 0.0 < info["clearance"][i] < np.inf
                assert info["clearance_obstacle"][i] in task.obstacles.names
            else:
                assert info["clearance"][i] == np.inf
                assert info["clearance_body"][i] == info["clearance_obstacle"][i] == ""

    for maneuvers, n in ((("hover", "slalom"), 4), (("slalom", "waypoint_ridge"), 3)):
        seen.clear()
        _, _, dones = _run_side_by_side(
            n, 25, seed=4, maneuver=maneuvers, observation_mode="synthetic", duration=1.0,
            on_step=on_step,
        )  # fmt: skip
        assert dones >= n  # a new maneuver drawn at every reset
        assert seen == set(maneuvers)
