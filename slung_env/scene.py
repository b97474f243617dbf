"""A scene view a person can watch: top (x-y) and side (x-z) views of the world, drawn with
OpenCV into an RGB array. Vehicle (blue), line (gray), bucket (orange), load reference (green
cross), vehicle reference (blue cross), obstacles (grey: a pole a circle from above and a
rectangle from the side, a wall its stadium footprint from above and a rectangle from the side);
a 10 m grid; the view follows the load reference."""

from __future__ import annotations

import cv2
import numpy as np

from slung_env.maneuvers.obstacles import NO_OBSTACLES, Obstacles, Pole

VIEW_SIZE = 400  # [px] per panel
VIEW_SPAN = 40.0  # [m] shown across a panel
BLUE, GRAY, ORANGE, GREEN, WHITE = (
    (40, 90, 220),
    (120, 120, 120),
    (240, 140, 30),
    (30, 160, 60),
    (255, 255, 255),
)
OBSTACLE_FILL, OBSTACLE_EDGE = (200, 200, 200), (140, 140, 140)


def _footprint(obstacle) -> tuple[np.ndarray, np.ndarray, float, float]:
    """(start (2,), end (2,), radius, height) [m] of a Pole or a Wall's stadium footprint."""
    if isinstance(obstacle, Pole):
        return obstacle.center, obstacle.center, obstacle.radius, obstacle.height
    return obstacle.start, obstacle.end, 0.5 * obstacle.thickness, obstacle.height


def _draw_obstacles(image, obstacles: Obstacles, px, scale: float, top: bool) -> None:
    """Grey shapes of `obstacles`: from above the footprint (a pole's circle, a wall's stadium:
    its rectangle and round ends), from the side the rectangle north x altitude it covers."""
    for obstacle in obstacles:
        a, b, r, h = _footprint(obstacle)
        if top:
            radius = max(1, round(r * scale))
            shapes = []
            along = b - a
            length = float(np.hypot(*along))
            if length > 0.0:
                n = np.array([-along[1], along[0]]) * (r / length)
                corners = [a + n, b + n, b - n, a - n]
                shapes.append(np.array([px([c[0], c[1], 0.0]) for c in corners], np.int32))
            for fill, colour in ((True, OBSTACLE_FILL), (False, OBSTACLE_EDGE)):
                thickness = -1 if fill else 1
                for end in (a, b) if length > 0.0 else (a,):
                    cv2.circle(image, px([end[0], end[1], 0.0]), radius, colour, thickness,
                               cv2.LINE_AA)  # fmt: skip
                if shapes and fill:
                    cv2.fillPoly(image, shapes, colour, cv2.LINE_AA)
            if shapes:  # the long edges (the caps' outline is drawn above)
                for i in (0, 2):
                    p, q = shapes[0][i], shapes[0][i + 1]
                    cv2.line(image, tuple(map(int, p)), tuple(map(int, q)), OBSTACLE_EDGE, 1,
                             cv2.LINE_AA)  # fmt: skip
        else:
            north = (min(a[0], b[0]) - r, max(a[0], b[0]) + r)
            p0, p1 = px([north[0], 0.0, -h]), px([north[1], 0.0, 0.0])
            cv2.rectangle(image, p0, p1, OBSTACLE_FILL, -1)
            cv2.rectangle(image, p0, p1, OBSTACLE_EDGE, 1)


def render_scene(
    truth, load_reference, vehicle_reference, time: float, obstacles: Obstacles = NO_OBSTACLES
) -> np.ndarray:
    """(VIEW_SIZE, 2 VIEW_SIZE, 3) uint8 RGB: top view left, side view right; `obstacles`
    drawn in grey behind the vehicle, the line and the load."""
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
        _draw_obstacles(image, obstacles, px, scale, top=b == 1)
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
