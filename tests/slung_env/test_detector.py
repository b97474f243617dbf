"""Disk detector: eqs. 61-62 against the brute force, rendered frames, distractors, input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from slung_env.sensing.camera import CameraModel, CameraParams
from slung_env.sensing.detector import (
    Detection,
    DetectorParams,
    DiskDetector,
    candidate_log_scores,
    diamond_offsets,
    gray_floor,
    log_cdf_table,
)
from slung_env.sensing.detector_bench import detector_benchmark
from slung_env.sensing.distractors import BrightLine, BrightPatch, Glint
from slung_env.sensing.renderer import Renderer
from tests.slung_env.detector_reference import brute_force_log_score

LEVEL = np.eye(3)
ABOVE = np.array([3.0, -2.0, -30.0])  # [m] camera 30 m above the ground
GROUND = ABOVE + np.array([0.0, 0.0, 30.0])  # the point of the ground below it
LINE = 14.02  # [m]
# eq. 61 alone, for comparisons with the brute force: every candidate test switched off
BARE = {
    "ring_max_bright_fraction": 1.0,
    "min_area_fraction": 0.0,
    "max_outer_fraction": math.inf,
    "line_fallback": False,
}


def hanging(camera: CameraModel, px: float, py: float, hook_offset=(0.5, 0.0, 0.5)):
    """Lid on the ray of pixel (px, py) from ABOVE (level), LINE from a hook; and the line."""
    d = camera.pixel_to_body(px, py)
    hook = ABOVE + np.asarray(hook_offset)
    e = ABOVE - hook
    b = float(d @ e)
    t = -b + math.sqrt(b * b - float(e @ e) + LINE**2)
    lid = ABOVE + t * d
    return lid, (lid - hook) / np.linalg.norm(lid - hook), np.linspace(hook, lid, 11)


def truth(camera: CameraModel, lid) -> np.ndarray:
    px, py, visible = camera.project(lid, ABOVE, LEVEL)
    assert visible
    return np.array([float(px), float(py)])


def error(det: Detection | None, where: np.ndarray) -> float:
    assert det is not None, "lid not found"
    return float(np.hypot(det.px - where[0], det.py - where[1]))


# ----------------------------------------------------------------------------- eq. 61-62


def test_diamond_of_eq62():
    assert {tuple(o) for o in diamond_offsets(1)} == {(0, 0), (1, 0), (0, 1), (-1, 0), (0, -1)}
    for r in (1, 2, 3, 7):
        off = diamond_offsets(r)
        assert len(off) == 2 * r * r + 2 * r + 1
        assert np.all(np.abs(off).sum(axis=1) <= r)


def test_table_and_floor():
    table = log_cdf_table(220.0, 5.0)
    assert table[220] == pytest.approx(math.log(0.5))
    assert np.all(np.diff(table) > 0) and table[0] < -900  # no underflow to -inf
    t = gray_floor(table, -20.0)
    assert table[t] >= -20.0 > table[t - 1]
    assert gray_floor(table, -math.inf) == 0
    assert gray_floor(table, 0.0) == 256


images = st.integers(5, 22).flatmap(
    lambda h: st.integers(5, 22).flatmap(
        lambda w: arrays(
            np.uint8,
            (h, w),
            elements=st.one_of(st.integers(150, 255), st.integers(0, 255), st.just(240)),
        )
    )
)


@settings(deadline=None, max_examples=150)
@given(
    image=images,
    r=st.integers(1, 4),
    mu=st.floats(150.0, 240.0),
    sigma=st.floats(1.0, 30.0),
    threshold=st.sampled_from([-math.inf, -1e4, -200.0, -20.0, -2.0, -0.1]),
)
def test_fast_scores_equal_the_brute_force(image, r, mu, sigma, threshold):
    brute = brute_force_log_score(image, r, mu, sigma)
    rows, cols, scores = candidate_log_scores(image, r, mu, sigma, threshold)
    # -inf (diamond off the image) never passes, not even a threshold of -inf
    passing = np.argwhere(np.isfinite(brute) & (brute >= threshold))  # row-major
    np.testing.assert_array_equal(np.stack([rows, cols], axis=1).reshape(-1, 2), passing)
    np.testing.assert_allclose(scores, brute[rows, cols], rtol=0, atol=1e-9)
    if scores.size:
        best = np.unravel_index(
            np.argmax(np.where(np.isfinite(brute), brute, -np.inf)), brute.shape
        )
        k = int(np.argmax(scores))
        assert (rows[k], cols[k]) == best
        assert scores[k] == pytest.approx(brute[best], abs=1e-9)


@settings(deadline=None, max_examples=60)
@given(image=images, r=st.integers(1, 3), threshold=st.sampled_from([-math.inf, -50.0, -5.0]))
def test_detector_peak_equals_the_brute_force(image, r, threshold):
    h, w = image.shape
    camera = CameraModel(CameraParams(width=w, height=h))
    det = DiskDetector(DetectorParams(radius=r, min_log_score=threshold, **BARE), camera)
    brute = brute_force_log_score(image, r, 220.0, 5.0)
    found = det.detect(image)
    brute[~np.isfinite(brute)] = np.nan
    if np.all(np.isnan(brute)) or not np.nanmax(brute) >= threshold:
        assert found is None
    else:
        assert found is not None
        assert found.log_score == pytest.approx(float(np.nanmax(brute)), abs=1e-9)
        assert found.diamond_radius == r


# ----------------------------------------------------------------------------- r and threshold


def test_radius_mapping():
    det = DiskDetector()
    a = det.camera.projected_radius_px(0.12, LINE)  # ~11.6 px along columns
    a_c, a_r = det.semi_axes(a)
    assert a_r == pytest.approx(a_c * 1024 / 1360)  # eq. 63's aspect: rows 0.75 as wide
    assert det.radius_for(a) == math.floor(a_r - 1.0) == 7
    assert det.radius_for(None) == 7  # the nominal range
    half = DiskDetector(camera=CameraParams(scale=2))
    assert half.radius_for(a) == 3
    assert DiskDetector(DetectorParams(radius=2)).radius_for(a) == 2
    square = DiskDetector(camera=CameraParams(aspect="square"))
    assert square.radius_for(a) == math.floor(a - 1.0) == 10
    # beside a 1 px line through the centre, within 1 px of the rim
    assert det.fallback_radius(a) == math.floor((a_r - 2.0) / 2.0) == 3
    assert square.fallback_radius(a) == math.floor((a - 2.0) / 2.0) == 4
    assert DiskDetector(DetectorParams(radius=5)).fallback_radius(a) == 2


def test_threshold_margin_on_rendered_lids():
    """A lid at 240 +- 5 scores far above -20; a uniform surface 1 sigma below mu fails."""
    ren = Renderer(CameraParams(noise_std=5.0), np.random.default_rng(11))
    det = DiskDetector(DetectorParams(line_fallback=False), ren.camera)
    scores = []
    for px, py in ((0.0, 0.0), (-300.0, 200.0), (450.0, -300.0)):
        lid, axis, _ = hanging(ren.camera, px, py)
        found = det.detect(ren.render(ABOVE, LEVEL, lid, axis))
        assert found is not None and found.diamond_radius == 7
        scores.append(found.log_score)
    assert min(scores) > -5.0
    dull = np.full((1024, 1360), 215, np.uint8)
    rows, _, _ = candidate_log_scores(dull, 7, 220.0, 5.0, det.params.min_log_score)
    assert rows.size == 0


# ----------------------------------------------------------------------------- rendered frames

GRID = [(px, py) for px in (-560.0, -280.0, 0.0, 280.0, 560.0) for py in (-400.0, 0.0, 400.0)]


@pytest.mark.parametrize("scale", [1, 2])
@pytest.mark.parametrize("noise", [0.0, 2.0, 5.0])
def test_centre_within_a_pixel_over_the_field(scale, noise):
    ren = Renderer(CameraParams(noise_std=noise, scale=scale), np.random.default_rng(5))
    cam = ren.camera
    det = DiskDetector(camera=cam)
    a = cam.projected_radius_px(0.12, LINE)
    errors = []
    for px, py in GRID:
        lid, axis, _ = hanging(cam, px, py)
        found = det.detect(ren.render(ABOVE, LEVEL, lid, axis), expected_radius_px=a)
        errors.append(error(found, truth(cam, lid)))
        assert found.radius_px == pytest.approx(a, rel=0.1)
    assert max(errors) < 1.0
    assert np.median(errors) < 0.3 * scale


def test_sub_pixel_centre_follows_the_lid():
    """Steps of 0.2 px are resolved (the integer peak alone would not)."""
    ren = Renderer(CameraParams(noise_std=0.0), np.random.default_rng(5))
    det = DiskDetector(camera=ren.camera)
    for step in np.arange(0.0, 1.0, 0.2):
        lid, axis, _ = hanging(ren.camera, 100.0 + step, -50.0 + 0.5 * step)
        assert error(det.detect(ren.render(ABOVE, LEVEL, lid, axis)), truth(ren.camera, lid)) < 0.1


@pytest.mark.parametrize("scale", [1, 2])
def test_lid_found_beside_the_line_across_it(scale):
    ren = Renderer(CameraParams(noise_std=2.0, scale=scale), np.random.default_rng(6))
    cam = ren.camera
    det = DiskDetector(camera=cam)
    strict = DiskDetector(DetectorParams(line_fallback=False), cam)
    full_r = det.radius_for(None)
    for px, py in ((-400.0, -200.0), (0.0, 300.0), (500.0, 100.0)):
        lid, axis, cable = hanging(cam, px, py)
        img = ren.render(ABOVE, LEVEL, lid, axis, cable_points=cable)
        found = det.detect(img)
        assert error(found, truth(cam, lid)) < 1.0
        if scale == 1:  # (at scale 2 the line is thinner than a pixel and sometimes passes)
            assert found.diamond_radius == det.fallback_radius(None) < full_r
            assert strict.detect(img) is None  # no full-size diamond avoids the dark line


def clutter() -> list:
    return [
        BrightPatch(tuple(GROUND + np.array([-5.0, 6.0, 0.0])), 3.0),
        BrightPatch(tuple(GROUND + np.array([8.0, -9.0, 0.0])), 1.2),
        Glint(tuple(GROUND + np.array([2.0, 2.0, 0.0])), 0.05),
        Glint(tuple(GROUND + np.array([-7.0, -3.0, 0.0])), 0.08),
        Glint(tuple(GROUND + np.array([6.0, 9.0, 0.0])), 0.02),
        BrightLine(
            tuple(GROUND + np.array([-14.0, -12.0, 0.0])),
            tuple(GROUND + np.array([9.0, 3.0, 0.0])),
            0.3,
        ),
        BrightLine(
            tuple(GROUND + np.array([3.0, -15.0, 0.0])),
            tuple(GROUND + np.array([4.0, 15.0, 0.0])),
            0.15,
        ),
    ]


@pytest.mark.parametrize("scale", [1, 2])
def test_no_detection_without_the_lid(scale):
    det_cam = CameraParams(noise_std=5.0, scale=scale)
    for seed in range(3):
        ren = Renderer(det_cam, np.random.default_rng(seed))
        det = DiskDetector(camera=ren.camera)
        assert det.detect(ren.render(ABOVE, LEVEL)) is None
        assert det.detect(ren.render(ABOVE, LEVEL, distractors=clutter())) is None
        assert det.detect(ren.render(ABOVE, LEVEL), predicted_pixel=(10.0, -20.0)) is None


def test_lid_found_not_the_patch():
    ren = Renderer(CameraParams(noise_std=2.0), np.random.default_rng(8))
    cam = ren.camera
    det = DiskDetector(camera=cam)
    lid, axis, cable = hanging(cam, 250.0, -150.0)
    where = truth(cam, lid)
    img = ren.render(ABOVE, LEVEL, lid, axis, cable_points=cable, distractors=clutter())
    assert error(det.detect(img), where) < 1.0
    assert error(det.detect(img, predicted_pixel=where + 20.0), where) < 1.0


@pytest.mark.parametrize("aspect", ["paper", "square"])
def test_frame_edges(aspect):
    """A 30 cm road marking running out of the frame, its end 12-16 px inside, is not a lid
    (its continuation is out of view); a lid 35 px inside the edge is found."""
    ren = Renderer(CameraParams(noise_std=2.0, aspect=aspect), np.random.default_rng(12))
    cam = ren.camera
    det = DiskDetector(camera=cam)
    for inside, angle in ((12.0, 30.0), (12.0, 45.0), (16.0, 0.0), (16.0, 45.0)):
        d = cam.pixel_to_body(-(680.0 - inside), 40.0)
        end = ABOVE + 30.0 / d[2] * d  # on the ground
        t = math.radians(angle)
        out = end + 10.0 * np.array([-math.sin(t), -math.cos(t), 0.0])
        mark = BrightLine(tuple(end), tuple(out), 0.3)
        assert det.detect(ren.render(ABOVE, LEVEL, distractors=[mark])) is None
    for side in (-1.0, 1.0):
        lid, axis, cable = hanging(cam, side * (680.0 - 35.0), -100.0)
        found = det.detect(ren.render(ABOVE, LEVEL, lid, axis, cable_points=cable))
        assert error(found, truth(cam, lid)) < 1.0


def test_window_gating_and_fallback():
    """A lid-sized white disk on the ground is a decoy eq. 61 cannot tell from the lid;
    the window around the predicted pixel picks the right one."""
    ren = Renderer(CameraParams(noise_std=2.0), np.random.default_rng(9))
    cam = ren.camera
    det = DiskDetector(camera=cam)
    lid, axis, _ = hanging(cam, 300.0, 200.0)
    where = truth(cam, lid)
    decoy = BrightPatch(tuple(GROUND + np.array([4.0, -6.0, 0.0])), 0.26)  # ~lid size at 30 m
    decoy_px = np.array(cam.project(decoy.centre_ned, ABOVE, LEVEL)[:2], dtype=float)
    img = ren.render(ABOVE, LEVEL, lid, axis, distractors=[decoy])
    found = det.detect(img, predicted_pixel=where + np.array([30.0, -25.0]))
    assert found.searched_window and error(found, where) < 1.0
    found = det.detect(img, predicted_pixel=decoy_px)
    assert found.searched_window and error(found, decoy_px) < 1.0
    far = det.detect(img, predicted_pixel=(-600.0, 480.0))  # nothing there: whole frame
    assert far is not None and not far.searched_window
    lone = ren.render(ABOVE, LEVEL, lid, axis)
    found = det.detect(lone, predicted_pixel=(-600.0, 480.0))
    assert not found.searched_window and error(found, where) < 1.0


def test_coloured_disk():
    """Sec. 5.3's coloured option: a red disk on a bright (snowy) background."""
    ren = Renderer(CameraParams(noise_std=2.0), np.random.default_rng(4))
    cam = ren.camera
    lid, axis, _ = hanging(cam, -200.0, 100.0)
    gray = ren.render(ABOVE, LEVEL, lid, axis).astype(np.float64)
    lid_mask = gray > 200
    rgb = np.empty((*gray.shape, 3))
    rgb[...] = 235.0  # snow everywhere: the gray detector sees no dark ring
    rgb[lid_mask] = (200.0, 30.0, 30.0)
    rgb = np.clip(rgb + np.random.default_rng(0).normal(0, 2, rgb.shape), 0, 255).astype(np.uint8)
    det = DiskDetector(DetectorParams(color=(200.0, 30.0, 30.0)), cam)
    found = det.detect(rgb)
    assert error(found, truth(cam, lid)) < 1.0
    assert DiskDetector(camera=cam).detect(rgb[..., 0].copy()) is None


def test_benchmark_runs():
    rows = detector_benchmark(frames=2, rng=np.random.default_rng(0), repeats=1, progress=False)
    assert [r.name.split(" ")[0] for r in rows] == [
        "eqs.", "eqs.", "cv2.HoughCircles", "cv2.SimpleBlobDetector", "render",
    ]  # fmt: skip
    assert rows[0].misses == 0 and rows[0].false_without_lid == 0


# ----------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"sigma": 0.0}, "sigma"),
        ({"sigma": -1.0}, "sigma"),
        ({"mu": 300.0}, "mu"),
        ({"radius": 0}, "radius"),
        ({"radius": 1.5}, "radius"),
        ({"radius": True}, "radius"),
        ({"min_log_score": 1.0}, "min_log_score"),
        ({"min_log_score": math.nan}, "min_log_score"),
        ({"ring_margin": -1.0}, "ring_margin"),
        ({"ring_max": 230.0}, "ring_max"),
        ({"ring_max_bright_fraction": 2.0}, "ring_max_bright_fraction"),
        ({"min_area_fraction": -0.1}, "min_area_fraction"),
        ({"window": 0}, "window"),
        ({"max_blobs": 0}, "max_blobs"),
        ({"color": (1.0, 2.0)}, "color"),
        ({"color": (1.0, 2.0, 300.0)}, "color"),
        ({"line_fallback": "yes"}, "line_fallback"),
    ],
)
def test_bad_params(kwargs, field):
    with pytest.raises(ValueError, match=field):
        DetectorParams(**kwargs)


def test_bad_detect_inputs():
    det = DiskDetector(camera=CameraParams(scale=4))
    good = np.zeros((256, 340), np.uint8)
    with pytest.raises(ValueError, match="image"):
        det.detect(good.astype(np.float32))
    with pytest.raises(ValueError, match="image"):
        det.detect(np.zeros((1024, 1360), np.uint8))  # full size for a scale-4 camera
    with pytest.raises(ValueError, match="image"):
        det.detect(np.zeros((256, 340, 3), np.uint8))
    with pytest.raises(ValueError, match="image"):
        det.detect([[0, 1], [2, 3]])
    with pytest.raises(ValueError, match="predicted_pixel"):
        det.detect(good, predicted_pixel=(1.0, np.nan))
    with pytest.raises(ValueError, match="expected_radius_px"):
        det.detect(good, expected_radius_px=0.0)
    with pytest.raises(ValueError, match="camera"):
        DiskDetector(camera="GC1380")
    colour = DiskDetector(DetectorParams(color=(255.0, 0.0, 0.0)), CameraParams(scale=4))
    with pytest.raises(ValueError, match="image"):
        colour.detect(good)
    with pytest.raises(ValueError, match="r"):
        brute_force_log_score(good[:20, :20], 0, 220.0, 5.0)
    with pytest.raises(ValueError, match="sigma"):
        candidate_log_scores(good[:20, :20], 2, 220.0, 0.0, -20.0)
