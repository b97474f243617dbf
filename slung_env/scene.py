"""A scene view a person can watch: top (x-y) and side (x-z) views of the world, drawn with
OpenCV into an RGB array. Vehicle (blue), line (gray), bucket (orange), load reference (green
cross), vehicle reference (blue cross); a 10 m grid; the view follows the load reference."""

from __future__ import annotations

import cv2
import numpy as np

VIEW_SIZE = 400  # [px] per panel
VIEW_SPAN = 40.0  # [m] shown across a panel
BLUE, GRAY, ORANGE, GREEN, WHITE = (
    (40, 90, 220),
    (120, 120, 120),
    (240, 140, 30),
    (30, 160, 60),
    (255, 255, 255),
)


def render_scene(truth, load_reference, vehicle_reference, time: float) -> np.ndarray:
    """(VIEW_SIZE, 2 VIEW_SIZE, 3) uint8 RGB: top view left, side view right."""
    image = np.full((VIEW_SIZE, 2 * VIEW_SIZE, 3), 250, np.uint8)
    centre = np.asarray(load_reference, dtype=np.float64)
    scale = VIEW_SIZE / VIEW_SPAN
    panels = (
        ((0, 1), 0, "top: north up, east right"),
        ((0, 2), VIEW_SIZE, "side: north right, up"),
    )
    for (a, b), x0, title in panels:

        def px(p, a=a, b=b, x0=x0):
            d = np.asarray(p, dtype=np.float64) - centre
            if b == 1:  # top view: north (x) up, east (y) right
                return (int(x0 + VIEW_SIZE / 2 + scale * d[1]), int(VIEW_SIZE / 2 - scale * d[0]))
            # side view: north (x) right, down (z) down, centred a line length above the load
            return (int(x0 + VIEW_SIZE / 2 + scale * d[0]), int(VIEW_SIZE * 0.8 + scale * d[2]))

        for k in range(-2, 3):  # a 10 m grid
            g = round(k * 10.0 * scale)
            cv2.line(
                image,
                (x0 + VIEW_SIZE // 2 + g, 0),
                (x0 + VIEW_SIZE // 2 + g, VIEW_SIZE),
                (228, 228, 228),
                1,
            )
            row = VIEW_SIZE // 2 + g if b == 1 else int(VIEW_SIZE * 0.8) + g
            cv2.line(image, (x0, row), (x0 + VIEW_SIZE, row), (228, 228, 228), 1)
        points = [px(p) for p in truth.cable_points]
        cv2.polylines(image, [np.array(points, np.int32)], False, GRAY, 1, cv2.LINE_AA)
        cv2.drawMarker(image, px(load_reference), GREEN, cv2.MARKER_CROSS, 14, 2)
        cv2.drawMarker(image, px(vehicle_reference), BLUE, cv2.MARKER_CROSS, 14, 1)
        cv2.circle(image, px(truth.vehicle_position), 7, BLUE, -1, cv2.LINE_AA)
        cv2.circle(image, px(truth.load_position), 5, ORANGE, -1, cv2.LINE_AA)
        cv2.putText(image, title, (x0 + 8, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (60, 60, 60), 1)
    cv2.line(image, (VIEW_SIZE, 0), (VIEW_SIZE, VIEW_SIZE), (180, 180, 180), 1)
    cv2.putText(
        image,
        f"t = {time:6.1f} s",
        (8, VIEW_SIZE - 10),
        cv2.FONT_HERSHEY_SIMPLEX,
        0.5,
        (60, 60, 60),
        1,
    )
    return image


def camera_panel(camera, height: int) -> np.ndarray:
    """The last camera frame as RGB, `height` rows tall, with the detection circled (red)."""
    frame = camera.last_frame
    rgb = cv2.cvtColor(frame, cv2.COLOR_GRAY2RGB)
    detection = camera.last_detection
    if detection is not None:
        rows, cols = camera.model.offset_to_index(detection.px, detection.py)
        scale = frame.shape[1] / camera.model.params.width
        radius = max(3, round(2 * detection.radius_px * scale))
        cv2.circle(
            rgb,
            (round(float(cols)), round(float(rows))),
            radius,
            (220, 30, 30),
            max(1, frame.shape[1] // 400),
            cv2.LINE_AA,
        )
    width = round(frame.shape[1] * height / frame.shape[0])
    return cv2.resize(rgb, (width, height), interpolation=cv2.INTER_AREA)
