"""Detector benchmark: eqs. 61-62 against cv2.HoughCircles and cv2.SimpleBlobDetector.

Frames are rendered at the full 1360 x 1024 (default camera, noise 2 gray levels): the
vehicle hovers 30 m above the ground with a few degrees of attitude, the hook 0.5 m below
and 0.5 m ahead of the camera, and the lid hangs on a straight 14.02 m line at a random
point of the inner 80 % of the frame (the line drawn, so it crosses the lid). Three sets:

- lid frames: the lid over plain textured ground (time and accuracy);
- distractor frames: a big bright patch (1-4 m radius), three glints (1-8 cm) and two road
  markings (10-30 cm wide, 10-40 m long) on the ground, without the lid;
- the same distractors with the lid in view.

Reported per detector: time per frame on the lid frames (median over repeats of the mean
over the frames; the detectors interleaved within each repeat on the same frames); centre
error [full-res px] against the renderer's projected lid centre (median, max) and misses;
false detections: any detection on a frame without the lid, and a detection more than
the lid's projected radius (~12 px) from its centre on a frame with it (a detection
within it is a hit, whatever its error). Also the render time per frame. Times are also
given over our full-frame detector's, measured beside it. Speed is reported, never asserted
(docs/design.md#performance-contracts). `detector_table` is the `detector` entry point of
`slung_env.benchmarks`.

OpenCV settings, tuned on these frames for a bright disk of the expected size (the lid's
semi-axes a_c, a_r in pixels at the nominal range):

- HoughCircles: HOUGH_GRADIENT, dp = 1, minDist = the frame width (the strongest circle
  only), param1 = 100 (Canny high threshold), param2 = 15 (accumulator votes), radius
  0.6 a_r ... 1.3 a_c. With the paper's aspect the lid is an ellipse (axis ratio 0.75), and
  the gradient votes of an ellipse pile up near its centres of curvature, (a_c^2 - a_r^2) /
  a_c ~ 5 px from its centre: Hough's error is structural, not a tuning problem.
- SimpleBlobDetector: thresholds 190 and 210 (minThreshold 190, maxThreshold 230, step 20),
  minRepeatability 2, no colour filter (it samples the blob's centre, which is where the dark
  line ends), area 0.5 ... 2 pi a_c a_r, inertia ratio >= 0.4 (the ellipse has 0.57),
  convexity >= 0.8, no circularity filter (the line's notch fails it). The keypoint nearest
  the expected size is taken.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np
from tqdm import tqdm

from slung_env.evaluation.benchmarks import BenchmarkTable
from slung_env.frames import quaternion_to_matrix
from slung_env.sensing.camera import CameraModel, CameraParams
from slung_env.sensing.detector import DiskDetector
from slung_env.sensing.distractors import BrightLine, BrightPatch, Glint
from slung_env.sensing.renderer import Renderer

ALTITUDE = 30.0  # [m] camera height above the ground; E: a typical slung-load hover
LINE_LENGTH = 14.02  # [m] hook to lid; Sec. 4 (46 ft)
LID_RADIUS = 0.12  # [m] E: the 0.24 m bucket (docs/parameters.md#load)
HOOK_OFFSET = (0.5, 0.0, 0.5)  # [m] camera -> hook, body frame; E: hook ahead of and below it
ATTITUDE_STD = math.radians(3.0)  # [rad] roll and pitch spread of the hover; E
WINDOW_ERROR_STD = 8.0  # [px] error of the predicted pixel given to the windowed search; E
FRAMES, REPEATS = 60, 7  # frames per set, timing repeats (median): full
QUICK_FRAMES, QUICK_REPEATS = 10, 3  # the same for quick=True
OURS = "eqs. 61-62 (full frame)"  # the baseline of the time ratios


@dataclass(frozen=True)
class DetectorBenchRow:
    """One detector: time [ms/frame], centre error [px], misses, false detections."""

    name: str
    time_ms: float  # per frame on the lid frames
    median_error_px: float  # over the hits; NaN when never found
    max_error_px: float
    misses: int  # lid frames without a detection on the lid (within its radius)
    lid_frames: int
    false_without_lid: int  # detections on distractor frames without the lid
    false_with_lid: int  # detections away from the lid on distractor frames with it
    distractor_frames: int  # in each of the two distractor sets


@dataclass(frozen=True)
class _Frame:
    image: np.ndarray
    truth: np.ndarray | None  # (2,) [px] projected lid centre, or None without the lid
    predicted: np.ndarray  # (2,) [px] the pixel given to the windowed search


def _scene(camera: CameraModel, rng: np.random.Generator):
    """A hover pose, and the lid hanging at a random pixel of the inner 80 % of the frame."""
    roll, pitch = rng.normal(0.0, ATTITUDE_STD, 2)
    yaw = rng.uniform(-math.pi, math.pi)
    # yaw-pitch-roll (z-y-x) Euler angles as a scalar-first quaternion, body -> NED
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    q = [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]
    body_to_ned = quaternion_to_matrix(q)
    position = np.array([rng.uniform(-100, 100), rng.uniform(-100, 100), -ALTITUDE])
    hook = position + body_to_ned @ np.array(HOOK_OFFSET)
    w, h = camera.params.width, camera.params.height
    px, py = rng.uniform(-0.4 * w, 0.4 * w), rng.uniform(-0.4 * h, 0.4 * h)
    d = body_to_ned @ camera.pixel_to_body(px, py)  # unit ray from the camera, NED
    # the lid on that ray at LINE_LENGTH from the hook: |position + t d - hook| = L
    e = position - hook
    b = float(d @ e)
    t = -b + math.sqrt(b * b - float(e @ e) + LINE_LENGTH**2)
    lid = position + t * d
    axis = (lid - hook) / np.linalg.norm(lid - hook)
    cable = np.linspace(hook, lid, 11)
    return position, body_to_ned, lid, axis, cable


def _distractors(position: np.ndarray, rng: np.random.Generator) -> list:
    """A big patch, three glints and two road markings on the visible ground."""
    half = 0.5 * ALTITUDE  # [m] about the half-width of the ground in view

    def ground():
        return (position[0] + rng.uniform(-half, half), position[1] + rng.uniform(-half, half), 0)

    items: list = [BrightPatch(ground(), rng.uniform(1.0, 4.0))]
    items += [Glint(ground(), rng.uniform(0.01, 0.08)) for _ in range(3)]
    for _ in range(2):
        start = np.array(ground(), dtype=np.float64)
        ang = rng.uniform(0, 2 * math.pi)
        end = start + rng.uniform(10.0, 40.0) * np.array([math.cos(ang), math.sin(ang), 0.0])
        items.append(BrightLine(tuple(start), tuple(end), rng.uniform(0.1, 0.3)))
    return items


def _opencv_detectors(a_c: float, a_r: float, width: int) -> dict[str, Callable]:
    """name -> image -> (row, col) or None, tuned as in the module docstring."""
    p = cv2.SimpleBlobDetector_Params()
    p.minThreshold, p.maxThreshold, p.thresholdStep = 190.0, 230.0, 20.0
    p.minRepeatability = 2
    p.filterByColor = False
    p.filterByArea = True
    p.minArea, p.maxArea = 0.5 * math.pi * a_c * a_r, 2.0 * math.pi * a_c * a_r
    p.filterByCircularity = False
    p.filterByInertia = True
    p.minInertiaRatio = 0.4
    p.filterByConvexity = True
    p.minConvexity = 0.8
    blob = cv2.SimpleBlobDetector_create(p)
    size = 2.0 * math.sqrt(a_c * a_r)  # the keypoint "size" is a diameter

    def simple_blob(image):
        keys = blob.detect(image)
        if not keys:
            return None
        k = min(keys, key=lambda k: abs(k.size - size))
        return k.pt[1], k.pt[0]

    lo, hi = max(1, round(0.6 * a_r)), max(2, round(1.3 * a_c))

    def hough(image):
        c = cv2.HoughCircles(
            image, cv2.HOUGH_GRADIENT, dp=1, minDist=width, param1=100, param2=15,
            minRadius=lo, maxRadius=hi,
        )  # fmt: skip
        if c is None:
            return None
        return float(c[0, 0, 1]), float(c[0, 0, 0])

    return {"cv2.HoughCircles": hough, "cv2.SimpleBlobDetector": simple_blob}


def detector_benchmark(
    frames: int = FRAMES,
    rng: np.random.Generator | None = None,
    repeats: int = REPEATS,
    camera_params: CameraParams | None = None,
    progress: bool = True,
) -> list[DetectorBenchRow]:
    """Time, accuracy and false detections of the detectors (module docstring).

    Parameters
    ----------
    frames : lid frames, and distractor frames in each of the two distractor sets.
    rng : numpy.random.Generator for the scenes, texture and noise (default seed 0).
    repeats : timing repeats (interleaved); the median is reported.
    camera_params : the camera (default: 1360 x 1024, eq. 63's aspect, noise 2).
    progress : show a progress bar over the rendered frames.

    Returns
    -------
    One row per detector, then a row "render" with the render time per lid frame.
    """
    if isinstance(frames, bool) or not isinstance(frames, int) or frames < 1:
        raise ValueError(f"frames: must be an integer >= 1, got {frames!r}")
    if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
        raise ValueError(f"repeats: must be an integer >= 1, got {repeats!r}")
    rng = np.random.default_rng(0) if rng is None else rng
    renderer = Renderer(camera_params, rng)
    camera = renderer.camera
    detector = DiskDetector(camera=camera)
    a = camera.projected_radius_px(LID_RADIUS, LINE_LENGTH)
    a_c, a_r = detector.semi_axes(a)
    on_lid = a  # [px] a detection farther than this from the lid's centre is false

    lid_set: list[_Frame] = []
    free_set: list[_Frame] = []
    cluttered_set: list[_Frame] = []
    render_times = []
    for _ in tqdm(range(frames), desc="detector benchmark", disable=not progress):
        position, body_to_ned, lid, axis, cable = _scene(camera, rng)
        t0 = time.perf_counter()
        image = renderer.render(position, body_to_ned, lid, axis, LID_RADIUS, cable)
        render_times.append(time.perf_counter() - t0)
        px, py, _ = camera.project(lid, position, body_to_ned)
        truth = np.array([px, py], dtype=np.float64)
        lid_set.append(_Frame(image, truth, truth + rng.normal(0.0, WINDOW_ERROR_STD, 2)))
        clutter = _distractors(position, rng)
        image = renderer.render(position, body_to_ned, None, None, distractors=clutter)
        guess = np.array([rng.uniform(-0.4, 0.4) * camera.params.width, 0.0])
        free_set.append(_Frame(image, None, guess))
        image = renderer.render(position, body_to_ned, lid, axis, LID_RADIUS, cable, clutter)
        cluttered_set.append(_Frame(image, truth, truth + rng.normal(0.0, WINDOW_ERROR_STD, 2)))

    def ours(windowed: bool):
        def run(frame: _Frame):
            pred = frame.predicted if windowed else None
            d = detector.detect(frame.image, predicted_pixel=pred, expected_radius_px=a)
            return None if d is None else np.array([d.px, d.py])

        return run

    def opencv(fn):
        def run(frame: _Frame):
            found = fn(frame.image)
            if found is None:
                return None
            return np.array(camera.index_to_offset(found[0], found[1]), dtype=np.float64)

        return run

    detectors = {
        OURS: ours(False),
        f"eqs. 61-62 (window +-{detector.params.window} px)": ours(True),
    }
    detectors.update(
        {k: opencv(v) for k, v in _opencv_detectors(a_c, a_r, camera.params.width).items()}
    )

    for run in detectors.values():  # warm up (compilation, OpenCV allocations)
        run(lid_set[0])
    times: dict[str, list[float]] = {name: [] for name in detectors}
    found: dict[str, list] = {}
    for _ in range(repeats):
        for name, run in detectors.items():
            t0 = time.perf_counter()
            found[name] = [run(f) for f in lid_set]
            times[name].append((time.perf_counter() - t0) / frames)

    rows = []
    for name, run in detectors.items():
        pairs = zip(found[name], lid_set, strict=True)
        errors = np.array([np.hypot(*(p - f.truth)) for p, f in pairs if p is not None])
        hits = errors[errors <= on_lid]
        false_free = sum(run(f) is not None for f in free_set)
        false_clutter = 0
        for f in cluttered_set:
            p = run(f)
            if p is not None and np.hypot(*(p - f.truth)) > on_lid:
                false_clutter += 1
        rows.append(
            DetectorBenchRow(
                name=name,
                time_ms=1e3 * float(np.median(times[name])),
                median_error_px=float(np.median(hits)) if hits.size else math.nan,
                max_error_px=float(np.max(hits)) if hits.size else math.nan,
                misses=frames - int(hits.size),
                lid_frames=frames,
                false_without_lid=int(false_free),
                false_with_lid=int(false_clutter),
                distractor_frames=frames,
            )
        )
    rows.append(
        DetectorBenchRow(
            name=f"render ({camera.image_shape[1]} x {camera.image_shape[0]}, lid and line)",
            time_ms=1e3 * float(np.median(render_times)),
            median_error_px=math.nan,
            max_error_px=math.nan,
            misses=0,
            lid_frames=frames,
            false_without_lid=0,
            false_with_lid=0,
            distractor_frames=0,
        )
    )
    return rows


def detector_table(quick: bool = False, progress: bool = True) -> BenchmarkTable:
    """Time over ours (full frame), accuracy and false detections per detector (entry point)."""
    frames, repeats = (QUICK_FRAMES, QUICK_REPEATS) if quick else (FRAMES, REPEATS)
    rows = detector_benchmark(frames, np.random.default_rng(0), repeats, progress=progress)
    (base,) = [r.time_ms for r in rows if r.name == OURS]

    def num(x: float) -> str:
        return "-" if math.isnan(x) else f"{x:.2f}"

    cells = []
    for r in rows:
        timing = (r.name, f"{r.time_ms:.2f}", f"{r.time_ms / base:.2f}")
        if r.distractor_frames == 0:  # the render row
            cells.append((*timing, "-", "-", "-", "-", "-"))
            continue
        cells.append(
            (
                *timing,
                num(r.median_error_px),
                num(r.max_error_px),
                f"{r.misses}/{r.lid_frames}",
                f"{r.false_without_lid}/{r.distractor_frames}",
                f"{r.false_with_lid}/{r.distractor_frames}",
            )
        )
    return BenchmarkTable(
        name="detector",
        title="Detector: eqs. 61-62 against OpenCV on rendered frames",
        columns=(
            "detector",
            "time [ms/frame]",
            "time / ours (full frame)",
            "centre error median [px]",
            "centre error max [px]",
            "misses",
            "false detections, no lid",
            "false detections, with lid",
        ),
        rows=tuple(cells),
        notes=f"{frames} frames per set (lid; distractors without the lid; distractors with it), "
        f"time per lid frame, median of {repeats} repeats, detectors interleaved. A detection "
        "farther than the lid's projected radius from its centre is false.",
    )
