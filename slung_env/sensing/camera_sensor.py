"""The camera as a sensor: render the frame from the truth, find the lid, give eq. 60's unit
vector in the vehicle frame (eq. 63 through the camera model and its mount).

The detector's search is gated by the UKF's predicted direction (converted to a pixel) and
sized by the expected projected lid radius at the predicted range; the last frame and
detection are kept for rendering.
"""

from __future__ import annotations

import numpy as np

from slung_env.frames import quaternion_to_matrix
from slung_env.sensing.camera import CameraModel, CameraParams
from slung_env.sensing.detector import Detection, DetectorParams, DiskDetector
from slung_env.sensing.renderer import Renderer
from slung_env.units import FT

LID_RADIUS = 0.12  # [m]; E: the 0.24 m bucket (docs/parameters.md#load)


class CameraSensor:
    """Callable (truth, predicted_unit_vector_body or None) -> unit vector (3,) body, or None.

    Parameters
    ----------
    camera : CameraParams;  detector : DetectorParams
    camera_offset : (3,) [m] body-frame CG -> camera
    rng : numpy Generator (texture and sensor noise)
    distractors : BrightPatch, Glint, BrightLine items on the ground
    """

    def __init__(
        self,
        camera: CameraParams,
        detector: DetectorParams,
        camera_offset,
        rng: np.random.Generator,
        distractors=(),
        lid_radius: float = LID_RADIUS,
        nominal_range: float = 46.0 * FT,
    ) -> None:
        self.model = CameraModel(camera)
        self.renderer = Renderer(camera, rng)
        self.detector = DiskDetector(detector, self.model)
        self.camera_offset = np.asarray(camera_offset, dtype=np.float64)
        self.distractors = tuple(distractors)
        self.lid_radius = float(lid_radius)
        self.nominal_range = float(nominal_range)  # [m] camera to lid, about the line length
        self.last_frame: np.ndarray | None = None
        self.last_detection: Detection | None = None

    def __call__(self, truth, predicted_body=None) -> np.ndarray | None:
        R = quaternion_to_matrix(truth.vehicle_attitude)
        camera = truth.vehicle_position + R @ self.camera_offset
        lid = np.asarray(truth.attachment_position, dtype=np.float64)
        axis = quaternion_to_matrix(truth.load_attitude)[:, 2]
        frame = self.renderer.render(
            camera, R, lid, axis, self.lid_radius, truth.cable_points, self.distractors
        )
        predicted_pixel, expected = None, None
        if predicted_body is not None:
            px, py = self.model.body_to_pixel(np.asarray(predicted_body, dtype=np.float64))
            if bool(np.all(self.model.in_image(px, py))):
                predicted_pixel = np.array([float(px), float(py)])
            # the lid's size from the nominal range (the line's length), never from the truth
            expected = self.model.projected_radius_px(self.lid_radius, self.nominal_range)
        detection = self.detector.detect(frame, predicted_pixel, expected)
        self.last_frame, self.last_detection = frame, detection
        if detection is None:
            return None
        u = np.asarray(self.model.pixel_to_body(detection.px, detection.py), dtype=np.float64)
        return u / np.linalg.norm(u)
