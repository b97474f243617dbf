"""Camera: eq. 63 and its inverse, the mount, world projection, indexing, the renderer."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from slung_env.frames import quaternion_to_matrix
from slung_env.sensing.camera import (
    DOWNWARD_MOUNT,
    FRAME_LATENCY,
    FRAME_PERIOD,
    CameraModel,
    CameraParams,
)
from slung_env.sensing.distractors import BrightLine, BrightPatch, Glint
from slung_env.sensing.renderer import Renderer, RenderParams

CAMERA = CameraModel()
LEVEL = np.eye(3)  # body -> NED for a level vehicle heading north
ABOVE = np.array([3.0, -2.0, -30.0])  # [m] camera 30 m above the ground


def roll_pitch_yaw(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """body -> NED of z-y-x Euler angles [rad]."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return rz @ ry @ rx


def hanging_lid(camera: CameraModel, px: float, py: float, distance: float = 14.0):
    """A face-on lid at `distance` along the ray of pixel (px, py) from ABOVE (level)."""
    d = camera.pixel_to_body(px, py)
    return ABOVE + distance * d, d  # centre, axis (pointing away from the camera)


# ----------------------------------------------------------------------------- the lens


def test_constants_and_defaults():
    assert FRAME_PERIOD == pytest.approx(0.133)
    assert FRAME_LATENCY == pytest.approx(0.133)
    p = CameraParams()
    assert (p.width, p.height, p.scale) == (1360, 1024, 1)
    assert math.degrees(p.field_of_view) == pytest.approx(57.5)
    assert CAMERA.rho == pytest.approx(p.field_of_view / 1360)
    assert CAMERA.image_shape == (1024, 1360)
    assert CameraModel(CameraParams(scale=2)).image_shape == (512, 680)


@pytest.mark.parametrize("aspect", ["paper", "square"])
def test_eq63_literally(aspect):
    cam = CameraModel(CameraParams(aspect=aspect))
    px, py = 123.0, -77.0
    pyb = (1360 / 1024) * py if aspect == "paper" else py
    th = cam.rho * math.hypot(px, pyb)
    ph = math.atan2(pyb, px)
    expected = [math.cos(th), math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph)]
    np.testing.assert_allclose(cam.pixel_to_unit(px, py), expected, atol=1e-15)
    np.testing.assert_allclose(cam.pixel_to_unit(0.0, 0.0), [1.0, 0.0, 0.0], atol=0)


def test_aspect_fields_of_view():
    """Paper: vertical FOV = horizontal FOV; square pixels: vertical = FOV l_y / l_x."""
    fov = CameraParams().field_of_view
    for aspect, vertical in (("paper", fov), ("square", fov * 1024 / 1360)):
        cam = CameraModel(CameraParams(aspect=aspect))
        u = cam.pixel_to_unit(0.0, 512.0)
        assert 2 * math.acos(u[0]) == pytest.approx(vertical, rel=1e-12)
        u = cam.pixel_to_unit(680.0, 0.0)
        assert 2 * math.acos(u[0]) == pytest.approx(fov, rel=1e-12)
    assert CAMERA.pixel_angles == pytest.approx((CAMERA.rho, CAMERA.rho * 1360 / 1024))


@settings(deadline=None, max_examples=200)
@given(
    px=st.floats(-680, 680),
    py=st.floats(-512, 512),
    aspect=st.sampled_from(["paper", "square"]),
)
def test_pixel_unit_pixel_round_trip(px, py, aspect):
    cam = CameraModel(CameraParams(aspect=aspect))
    u = cam.pixel_to_unit(px, py)
    assert np.linalg.norm(u) == pytest.approx(1.0, abs=1e-14)
    qx, qy = cam.unit_to_pixel(u)
    assert float(qx) == pytest.approx(px, abs=1e-9)
    assert float(qy) == pytest.approx(py, abs=1e-9)
    bx, by = cam.body_to_pixel(cam.pixel_to_body(px, py))
    assert (float(bx), float(by)) == pytest.approx((px, py), abs=1e-9)


def test_vectorized_shapes():
    px = np.linspace(-600, 600, 12).reshape(3, 4)
    u = CAMERA.pixel_to_unit(px, 10.0)
    assert u.shape == (3, 4, 3)
    qx, qy = CAMERA.unit_to_pixel(u)
    np.testing.assert_allclose(qx, px, atol=1e-9)
    np.testing.assert_allclose(qy, 10.0, atol=1e-9)


# ----------------------------------------------------------------------------- mount, world


def test_default_mount_is_a_proper_downward_rotation():
    m = CAMERA.mount
    np.testing.assert_allclose(m.T @ m, np.eye(3), atol=1e-15)
    assert np.linalg.det(m) == pytest.approx(1.0)
    np.testing.assert_array_equal(m, np.array(DOWNWARD_MOUNT))
    np.testing.assert_allclose(m @ [1, 0, 0], [0, 0, 1])  # boresight: body down
    np.testing.assert_allclose(m @ [0, 1, 0], [0, 1, 0])  # columns: body right
    np.testing.assert_allclose(m @ [0, 0, 1], [-1, 0, 0])  # rows: body aft (top = nose)
    np.testing.assert_allclose(CAMERA.pixel_to_body(0.0, 0.0), [0, 0, 1], atol=1e-15)


def test_mount_as_quaternion():
    q = [math.cos(0.3), 0.0, math.sin(0.3), 0.0]
    p = CameraParams(mount_rotation=q)
    np.testing.assert_allclose(np.array(p.mount_rotation), quaternion_to_matrix(q))


@pytest.mark.parametrize(
    "attitude", [(0.0, 0.0, 0.0), (0.2, -0.1, 1.0), (-0.15, 0.25, -2.5)], ids=str
)
def test_point_on_the_boresight_projects_to_the_centre(attitude):
    r = roll_pitch_yaw(*attitude)
    below = ABOVE + 20.0 * (r @ [0.0, 0.0, 1.0])  # straight down the body z axis
    px, py, visible = CAMERA.project(below, ABOVE, r)
    assert (float(px), float(py)) == pytest.approx((0.0, 0.0), abs=1e-9)
    assert visible


def test_level_camera_straight_below_and_orientation():
    px, py, visible = CAMERA.project(ABOVE + np.array([0, 0, 30.0]), ABOVE, LEVEL)
    assert (float(px), float(py), bool(visible)) == pytest.approx((0.0, 0.0, True), abs=1e-9)
    # north of the point below: image top (py < 0); east: image right (px > 0)
    px, py, _ = CAMERA.project(ABOVE + np.array([5.0, 0.0, 30.0]), ABOVE, LEVEL)
    assert py < -100 and abs(px) < 1e-9
    px, py, _ = CAMERA.project(ABOVE + np.array([0.0, 5.0, 30.0]), ABOVE, LEVEL)
    assert px > 100 and abs(py) < 1e-9
    # above the camera, and far off to the side: not visible
    _, _, visible = CAMERA.project(
        [ABOVE + np.array([0, 0, -5.0]), ABOVE + np.array([0, 40.0, 1.0])], ABOVE, LEVEL
    )
    assert not np.any(visible)


@settings(deadline=None, max_examples=50)
@given(
    px=st.floats(-650, 650),
    py=st.floats(-500, 500),
    dist=st.floats(1.0, 100.0),
    roll=st.floats(-0.4, 0.4),
    yaw=st.floats(-3.1, 3.1),
)
def test_world_projection_matches_the_body_rays(px, py, dist, roll, yaw):
    r = roll_pitch_yaw(roll, 0.1, yaw)
    point = ABOVE + dist * (r @ CAMERA.pixel_to_body(px, py))
    qx, qy, visible = CAMERA.project(point, ABOVE, r)
    assert (float(qx), float(qy)) == pytest.approx((px, py), abs=1e-7)
    assert visible


def test_index_offset_conversions_with_scale():
    for scale in (1, 2, 3):
        cam = CameraModel(CameraParams(scale=scale))
        rows, cols = cam.image_shape
        px, py = cam.index_to_offset((rows - 1) / 2, (cols - 1) / 2)
        assert (float(px), float(py)) == (0.0, 0.0)
        r, c = cam.offset_to_index(*cam.index_to_offset(7.25, 11.5))
        assert (float(r), float(c)) == pytest.approx((7.25, 11.5))
    # scale 2: rendered pixel 0 covers full-res pixels 0 and 1, centred at -679 from the middle
    px, _ = CameraModel(CameraParams(scale=2)).index_to_offset(0, 0)
    assert float(px) == pytest.approx(-679.0)


def test_projected_radius():
    a = CAMERA.projected_radius_px(0.12, 14.02)
    assert a == pytest.approx(math.atan2(0.12, 14.02) / CAMERA.rho)
    # the ~23 px wide bucket at 14 m with the 8 mm lens (docs/parameters.md#derived-figures)
    assert 11.0 < a < 12.5


# ----------------------------------------------------------------------------- renderer


def lid_blob(img: np.ndarray, level: float = 190.0):
    """Area [px^2] and centroid (row, col) of the pixels brighter than `level`."""
    mask = (img > level).astype(np.float64)
    rows, cols = np.nonzero(mask)
    return mask.sum(), rows.mean(), cols.mean()


def test_render_shape_dtype_determinism_and_ground_levels():
    p = CameraParams(noise_std=0.0)
    a = Renderer(p, np.random.default_rng(7)).render(ABOVE, LEVEL)
    b = Renderer(p, np.random.default_rng(7)).render(ABOVE, LEVEL)
    assert a.dtype == np.uint8 and a.shape == (1024, 1360)
    np.testing.assert_array_equal(a, b)
    assert 60 <= a.min() and a.max() <= 140 and a.std() > 5  # textured mid-gray ground
    c = Renderer(CameraParams(scale=2), np.random.default_rng(7)).render(ABOVE, LEVEL)
    assert c.shape == (512, 680)
    noisy = Renderer(CameraParams(noise_std=5.0), np.random.default_rng(7)).render(ABOVE, LEVEL)
    assert np.std(noisy.astype(float) - a) == pytest.approx(5.0, rel=0.05)


def test_ground_is_the_exact_textured_plane():
    """The interpolated ray-ground hits sample the texture where exact hits would."""
    ren = Renderer(
        CameraParams(noise_std=0.0), np.random.default_rng(1), RenderParams(ground_step=1)
    )
    r = roll_pitch_yaw(0.1, -0.05, 0.7)
    img = ren.render(ABOVE, r)
    rng = np.random.default_rng(2)
    rows, cols = rng.integers(0, 1024, 200), rng.integers(0, 1360, 200)
    px, py = ren.camera.index_to_offset(rows, cols)
    d = ren.camera.pixel_to_unit(px, py) @ ren.camera.camera_to_ned(r).T
    t = (0.0 - ABOVE[2]) / d[:, 2]
    hit = (ABOVE[None, :2] + t[:, None] * d[:, :2]) / ren.params.texel
    exact = cv2.remap(
        ren.texture,
        hit[:, 1].astype(np.float32)[None, :],
        hit[:, 0].astype(np.float32)[None, :],
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_WRAP,
    )[0]
    assert np.max(np.abs(img[rows, cols] - exact)) <= 1.0  # rounding to uint8 only


@pytest.mark.parametrize("scale", [1, 2])
def test_lid_is_the_projected_ellipse(scale):
    ren = Renderer(CameraParams(noise_std=0.0, scale=scale), np.random.default_rng(3))
    cam = ren.camera
    for px, py in ((0.0, 0.0), (-400.0, 250.0)):
        centre, axis = hanging_lid(cam, px, py)
        img = ren.render(ABOVE, LEVEL, centre, axis)
        area, row, col = lid_blob(img)
        a_c = cam.projected_radius_px(0.12, 14.0) / scale
        expected = math.pi * a_c * a_c / cam.row_factor
        assert area == pytest.approx(expected, rel=0.06)
        tr, tc = cam.offset_to_index(px, py)
        assert (row, col) == pytest.approx((float(tr), float(tc)), abs=0.15)


def test_lid_hidden_from_below_and_arguments():
    ren = Renderer(CameraParams(noise_std=0.0), np.random.default_rng(3))
    centre, axis = hanging_lid(ren.camera, 0.0, 0.0)
    seen = ren.render(ABOVE, LEVEL, centre, axis)
    flipped = ren.render(ABOVE, LEVEL, centre, -axis)  # lid facing away: the bucket's bottom
    assert seen.max() > 230 and flipped.max() <= 140
    with pytest.raises(ValueError, match="lid_axis_ned"):
        ren.render(ABOVE, LEVEL, centre, None)
    with pytest.raises(ValueError, match="lid_radius"):
        ren.render(ABOVE, LEVEL, centre, axis, lid_radius=0.0)


def test_cable_is_a_dark_line():
    ren = Renderer(CameraParams(noise_std=0.0), np.random.default_rng(3))
    cam = ren.camera
    centre, axis = hanging_lid(cam, 300.0, 0.0)
    hook = ABOVE + np.array([0.0, 0.0, 1.0])
    cable = np.linspace(hook, centre, 11)
    plain = ren.render(ABOVE, LEVEL, centre, axis)
    img = ren.render(ABOVE, LEVEL, centre, axis, cable_points=cable)
    px, py, _ = cam.project(cable[3:9], ABOVE, LEVEL)  # away from the lid and the hook
    rows, cols = cam.offset_to_index(px, py)
    rows, cols = np.round(rows).astype(int), np.round(cols).astype(int)
    assert np.all(img[rows, cols] < plain[rows, cols] - 20)  # a dark stroke, over the lid too
    assert img[rows[0], cols[0]] < 60  # wider than a pixel near the hook: the line's own gray


def test_distractors_are_drawn():
    ren = Renderer(CameraParams(noise_std=0.0), np.random.default_rng(3))
    cam = ren.camera
    ground = ABOVE + np.array([0.0, 0.0, 30.0])
    patch = BrightPatch(tuple(ground + np.array([-4.0, -6.0, 0.0])), 2.0)
    glint = Glint(tuple(ground + np.array([5.0, 5.0, 0.0])), 0.05)
    line = BrightLine(
        tuple(ground + np.array([-10.0, 8.0, 0.0])), tuple(ground + np.array([10.0, 8.0, 0.0])), 0.3
    )
    img = ren.render(ABOVE, LEVEL, distractors=[patch, glint, line])
    for point in (patch.centre_ned, glint.centre_ned, ground + np.array([0.0, 8.0, 0.0])):
        px, py, visible = cam.project(point, ABOVE, LEVEL)
        r, c = cam.offset_to_index(px, py)
        assert visible and img[round(float(r)), round(float(c))] >= 230
    area = (img > 190).sum()
    patch_px = math.pi * (2.0 / 30.0 / cam.rho) ** 2 / cam.row_factor
    assert patch_px < area < 1.5 * patch_px + 2000


def test_motion_blur_spreads_along_the_motion():
    centre, axis = hanging_lid(CAMERA, 0.0, 0.0)

    def lid_only(params: CameraParams) -> np.ndarray:
        """The lid's contribution: the frame with it minus the frame without (blur is linear)."""
        with_lid = Renderer(params, np.random.default_rng(3)).render(
            ABOVE, LEVEL, centre, axis, blur_px=(12.0, 0.0)
        )
        ground = Renderer(params, np.random.default_rng(3)).render(
            ABOVE, LEVEL, blur_px=(12.0, 0.0)
        )
        return with_lid.astype(float) - ground

    sharp = lid_only(CameraParams(noise_std=0.0))
    blurred = lid_only(CameraParams(noise_std=0.0, motion_blur=True))

    def extent(img, axis_):
        return np.count_nonzero((img > 3).any(axis=axis_))

    assert extent(blurred, 0) >= extent(sharp, 0) + 10  # 12 px longer along columns
    assert abs(extent(blurred, 1) - extent(sharp, 1)) <= 1  # not taller
    assert blurred.sum() == pytest.approx(sharp.sum(), rel=0.02)  # the kernel sums to 1


# ----------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"width": 0}, "width"),
        ({"height": 10.5}, "height"),
        ({"field_of_view": 0.0}, "field_of_view"),
        ({"field_of_view": 4.0}, "field_of_view"),
        ({"aspect": "round"}, "aspect"),
        ({"scale": 0}, "scale"),
        ({"scale": 2000}, "scale"),
        ({"noise_std": -1.0}, "noise_std"),
        ({"mount_rotation": np.diag([1.0, 1.0, -1.0])}, "mount_rotation"),  # improper
        ({"mount_rotation": 2.0 * np.eye(3)}, "mount_rotation"),  # not orthonormal
        ({"mount_rotation": [0.0, 0.0, 0.0, 0.0]}, "mount_rotation"),
        ({"mount_rotation": np.eye(2)}, "mount_rotation"),
        ({"motion_blur": 1}, "motion_blur"),
        ({"blur_px": (1.0, np.nan)}, "blur_px"),
    ],
)
def test_bad_camera_params(kwargs, field):
    with pytest.raises(ValueError, match=field):
        CameraParams(**kwargs)


def test_bad_model_inputs():
    with pytest.raises(ValueError, match="px"):
        CAMERA.pixel_to_unit(np.nan, 0.0)
    with pytest.raises(ValueError, match="u"):
        CAMERA.unit_to_pixel([1.0, 2.0])
    with pytest.raises(ValueError, match="u"):
        CAMERA.unit_to_pixel([0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="body_to_ned"):
        CAMERA.project([0.0, 0.0, 0.0], ABOVE, 2.0 * np.eye(3))
    with pytest.raises(ValueError, match="camera_position_ned"):
        CAMERA.project([0.0, 0.0, 0.0], [0.0, 1.0], LEVEL)
    with pytest.raises(ValueError, match="point_ned"):
        CAMERA.project(ABOVE, ABOVE, LEVEL)
    with pytest.raises(ValueError, match="distance"):
        CAMERA.projected_radius_px(0.12, 0.0)


def test_bad_scene_inputs():
    with pytest.raises(ValueError, match="rng"):
        Renderer(CameraParams(), 42)
    with pytest.raises(ValueError, match="radius"):
        BrightPatch((0.0, 0.0, 0.0), -1.0)
    with pytest.raises(ValueError, match="gray"):
        Glint((0.0, 0.0, 0.0), 0.1, gray=300.0)
    with pytest.raises(ValueError, match="end_ned"):
        BrightLine((0.0, 0.0, 0.0), (0.0, 0.0, 5.0), 0.1)
    with pytest.raises(ValueError, match="ground_gray"):
        RenderParams(ground_gray=(150.0, 100.0))
    ren = Renderer(CameraParams(scale=4), np.random.default_rng(0))
    with pytest.raises(ValueError, match="cable_points"):
        ren.render(ABOVE, LEVEL, cable_points=[[0.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match="distractors"):
        ren.render(ABOVE, LEVEL, distractors=["snow"])
    with pytest.raises(ValueError, match="body_to_ned"):
        ren.render(ABOVE, np.ones((3, 3)))
