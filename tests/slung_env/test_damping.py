"""The swing-damping baseline: the law by hand, batched == per row, the controller through the
env on held-out seeds against the reference follower, the gain checks, the tuner and its CLI."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from slung_env.controllers import ReferenceFollower, make_controller
from slung_env.damping import (
    GAIN_FIELDS,
    GAINS_FILE,
    HELDOUT_SEEDS,
    OFFSET_BOUND,
    VELOCITY_OFFSET_BOUND,
    DampingController,
    DampingGains,
    damping_command,
    load_gains,
    main,
    tune_damping,
)
from slung_env.env import SlungLoadEnv, run_controller
from slung_env.maneuvers import ReferenceSample
from slung_env.units import FT

MANEUVERS = ("hover", "waypoint", "circle")


def _obs(load_p, load_v, ref_p, ref_v):
    """An observation with the entries the law reads; the look-ahead rows are junk on purpose."""
    ahead = np.array([[9.0, 9.0, 9.0]] * 3)
    return {
        "load_position": np.asarray(load_p, dtype=float),
        "load_velocity": np.asarray(load_v, dtype=float),
        "reference_position": np.vstack([ref_p, ahead]),
        "reference_velocity": np.vstack([ref_v, -ahead]),
    }


VEHICLE_REF = ReferenceSample(
    np.array([10.0, -4.0, -14.0]), np.array([0.2, 0.0, 0.1]), np.array([0.05, -0.02, 0.0])
)


def test_the_law_against_a_hand_computation():
    # small errors, no limit active: e_p = (1, 2), e_v = (0.3, -1) (vertical errors ignored)
    obs = _obs([1.0, 2.0, 20.5], [0.5, -1.0, 0.3], [0.0, 0.0, 20.0], [0.2, 0.0, 0.0])
    command = damping_command(obs, VEHICLE_REF, 0.5, 0.4, 0.2)
    # offset 0.5 (1, 2) + 0.4 (0.3, -1) = (0.62, 0.6); velocity offset -0.2 (0.3, -1)
    expected = [10.62, -3.4, -14.0, 0.14, 0.2, 0.1, 0.05, -0.02, 0.0]
    np.testing.assert_allclose(command, expected, rtol=0, atol=1e-12)
    # a 25 m offset is cut to OFFSET_BOUND along its direction (3, 4) / 5
    obs = _obs([30.0, 40.0, 20.0], [0.0, 0.0, 0.0], [0.0, 0.0, 20.0], [0.0, 0.0, 0.0])
    command = damping_command(obs, VEHICLE_REF, 0.5, 0.0, 1.0)
    np.testing.assert_allclose(
        command[:3], [10.0 + 0.6 * OFFSET_BOUND, -4.0 + 0.8 * OFFSET_BOUND, -14.0]
    )
    np.testing.assert_allclose(command[3:], [0.2, 0.0, 0.1, 0.05, -0.02, 0.0], atol=1e-15)
    # a velocity error of (-6, 8) m/s: -0.5 e_v = (3, -4), norm 5, cut to VELOCITY_OFFSET_BOUND
    obs = _obs([0.0, 0.0, 20.0], [-6.0, 8.0, 0.0], [0.0, 0.0, 20.0], [0.0, 0.0, 0.0])
    command = damping_command(obs, VEHICLE_REF, 0.0, 0.0, 0.5)
    bound = VELOCITY_OFFSET_BOUND
    np.testing.assert_allclose(command[3:6], [0.2 + 0.6 * bound, -0.8 * bound, 0.1])
    np.testing.assert_allclose(command[:3], VEHICLE_REF.position)


def test_batched_equals_per_row_and_zero_gains_are_the_reference_follower():
    rng = np.random.default_rng(7)
    shape = (2, 5)
    obs = {
        "load_position": rng.normal(0.0, 4.0, (*shape, 3)),
        "load_velocity": rng.normal(0.0, 2.0, (*shape, 3)),
        "reference_position": rng.normal(0.0, 4.0, (*shape, 4, 3)),
        "reference_velocity": rng.normal(0.0, 1.0, (*shape, 4, 3)),
    }
    ref = ReferenceSample(*(rng.normal(0.0, 3.0, (*shape, 3)) for _ in range(3)))
    gains = [rng.uniform(0.0, 0.9, shape), rng.uniform(0.0, 2.0, shape), rng.uniform(0.0, 1, shape)]
    batched = damping_command(obs, ref, *gains)
    assert batched.shape == (*shape, 9)
    for idx in np.ndindex(shape):
        row = damping_command(
            {k: v[idx] for k, v in obs.items()},
            ReferenceSample(*(x[idx] for x in ref)),
            *(g[idx] for g in gains),
        )
        np.testing.assert_array_equal(batched[idx], row)
    # scalar gains broadcast over the batch
    per_row = (np.full(shape, 0.3), np.full(shape, 0.2), np.full(shape, 0.1))
    np.testing.assert_array_equal(
        damping_command(obs, ref, 0.3, 0.2, 0.1), damping_command(obs, ref, *per_row)
    )
    # zero gains: the reference follower's command, in a real episode's first observation
    env = SlungLoadEnv("circle", observation_mode="synthetic")
    obs0, info = env.reset(seed=3)
    follower, damping = ReferenceFollower(), DampingController(0.0, 0.0, 0.0)
    for c in (follower, damping):
        c.reset(info["task"], obs0, info)
    np.testing.assert_array_equal(damping.act(obs0, info), follower.act(obs0, info))


@pytest.mark.parametrize(
    ("field", "value", "allowed"),
    [
        ("position_gain", -0.1, "[0, 1)"),
        ("position_gain", 1.0, "[0, 1)"),
        ("position_gain", float("nan"), "[0, 1)"),
        ("velocity_gain", -1.0, "[0, inf)"),
        ("velocity_gain", float("inf"), "[0, inf)"),
        ("velocity_command_gain", -0.5, "[0, inf)"),
        ("velocity_command_gain", float("nan"), "[0, inf)"),
        ("velocity_gain", "fast", "[0, inf)"),
    ],
)
def test_bad_gains_are_refused_with_the_field_and_range(field, value, allowed):
    gains = {"position_gain": 0.5, "velocity_gain": 0.5, "velocity_command_gain": 0.0}
    message = re.escape(f"{field}: must be a finite number in {allowed}")
    with pytest.raises(ValueError, match=message):
        DampingController(**{**gains, field: value})
    with pytest.raises(ValueError, match=field):
        make_controller("damping", **{field: value})


def test_the_shipped_gains_are_the_controllers_defaults_and_the_searchs_best():
    record = json.loads(GAINS_FILE.read_text())
    gains = load_gains()
    controller = make_controller("damping")
    assert isinstance(controller, DampingController)
    assert controller.gains == gains == DampingGains(**record["gains"])
    search = record["search"]
    assert not set(search["seeds"]) & set(HELDOUT_SEEDS)  # the search never saw them
    assert search["observation_mode"] == "synthetic" and search["navigation_errors"]
    assert set(search["maneuvers"]) == set(MANEUVERS)
    feasible = [r for r in record["candidates"] if r["mean_cost"] is not None]
    best = min(feasible, key=lambda r: r["mean_cost"])
    assert {k: best[k] for k in GAIN_FIELDS} == record["gains"]
    assert record["training_cost"] == best["mean_cost"]
    assert set(record["heldout"]["seeds"]) == set(HELDOUT_SEEDS)


def _cost_and_rms(controller, maneuver, seed, **env_kwargs):
    """eq. 67 cost (minus the return) and the horizontal load RMS error [ft] on the truth."""
    env = SlungLoadEnv(maneuver, observation_mode="synthetic", **env_kwargs)
    _, rewards, infos = run_controller(env, controller, seed=seed)
    assert all(not i.get("failure") for i in infos), [i["failure"] for i in infos[-1:]]
    truth = [i["truth"] for i in infos]
    t = np.array([x["time"] for x in truth])
    load = np.array([x["load_position"] for x in truth])
    error = (load - env.task.load_reference(t).position)[:, :2]
    rms = float(np.sqrt(np.mean(np.sum(error**2, axis=1)))) / FT
    return -float(np.sum(rewards)), rms, float(t[-1])


# The margin, measured on held-out seed 1000 with the shipped gains (full maneuvers, synthetic
# sensing, navigation errors): damping's eq. 67 cost was 0.129, 0.096 and 0.130 of the
# reference follower's (hover, way-point, circle) and its load RMS error 0.32, 0.30 and 0.35 of
# the follower's. Asserted: at most 0.25 and 0.5, about twice the measured ratios, so a change of
# the world or of the sensing noise does not trip it, and still far below the follower's own 1.
COST_RATIO_MAX = 0.25
RMS_RATIO_MAX = 0.5


@pytest.mark.parametrize("maneuver", MANEUVERS)
def test_the_controller_flies_every_maneuver_and_beats_the_reference_follower(maneuver):
    seed = HELDOUT_SEEDS[0]
    damping = _cost_and_rms(DampingController(), maneuver, seed)
    reference = _cost_and_rms(ReferenceFollower(), maneuver, seed)
    length = SlungLoadEnv(maneuver).task.episode_length
    assert damping[2] == pytest.approx(length) and reference[2] == pytest.approx(length)
    assert damping[0] <= COST_RATIO_MAX * reference[0], (maneuver, damping, reference)
    assert damping[1] <= RMS_RATIO_MAX * reference[1], (maneuver, damping, reference)


def test_the_tuner_writes_a_valid_record_and_picks_the_lower_cost_candidate(tmp_path):
    out = tmp_path / "sub" / "gains.json"
    grid = {"position_gain": [0.0, 0.6], "velocity_gain": [0.0], "velocity_command_gain": [0.0]}
    record = tune_damping(
        out, grid=grid, refine=False, seeds=[0, 1], heldout_seeds=[], duration=14.0,
        progress=False,
    )  # fmt: skip
    assert json.loads(out.read_text()) == record
    assert [p.name for p in out.parent.iterdir()] == ["gains.json"]  # no temporary left
    rows = record["candidates"]
    assert [r["position_gain"] for r in rows] == [0.0, 0.6]
    assert all(r["mean_cost"] is not None and not r["failures"] for r in rows)
    low = min(rows, key=lambda r: r["mean_cost"])
    assert record["gains"] == {k: low[k] for k in GAIN_FIELDS}
    assert record["training_cost"] == low["mean_cost"]
    assert record["search"]["seeds"] == [0, 1] and record["search"]["duration_s"] == 14.0
    # 14 s holds the hover's first kick (10 s) and the way-point's start (5 s): damping pays
    assert record["gains"]["position_gain"] == 0.6
    assert load_gains(out) == DampingGains(0.6, 0.0, 0.0)
    # the batched search's cost is the controller's through the single env (same seeds)
    for maneuver in MANEUVERS:
        single = [
            _cost_and_rms(DampingController(0.6, 0.0, 0.0), maneuver, s, duration=14.0)[0]
            for s in (0, 1)
        ]
        assert rows[1]["cost_by_maneuver"][maneuver] == pytest.approx(np.mean(single), rel=1e-6)


def test_the_cli(tmp_path, capsys):
    out = tmp_path / "g.json"
    common = ["--out", str(out), "--seeds", "0-1", "--heldout-seeds", "--duration", "3",
              "--maneuvers", "hover", "--velocity-gains", "0.2", "--velocity-command-gains", "0",
              "--no-refine", "--no-progress"]  # fmt: skip
    argv = [*common, "--position-gains", "0", "0.3"]
    assert main(argv) == 0
    record = json.loads(out.read_text())
    assert record["search"]["seeds"] == [0, 1] and record["search"]["maneuvers"] == ["hover"]
    assert len(record["candidates"]) == 2 and "heldout" not in record
    assert f"wrote {out}" in capsys.readouterr().out
    assert main([*common, "--position-gains", "0", "-0.1"]) == 2  # a negative gain in the grid
    assert "position_gain: must be a finite number in [0, 1)" in capsys.readouterr().err
    assert main(["--out", str(out), "--seeds", "0", "--heldout-seeds", "0"]) == 2
    assert "heldout_seeds: must not overlap" in capsys.readouterr().err
