"""The downward camera: eq. 63's f-theta lens model, the mount, and pixel indexing.

Camera frame (eq. 63, Fig. 3b): x_c is the boresight, y_c the image's +px direction (along
columns, to the right) and z_c the image's +py direction (along rows, down). Pixel offsets
(px, py) are measured from the image centre in FULL-RESOLUTION pixels (px along columns, py
along rows), whatever the render `scale`; they give the unit vector

    u_c = [cos th, sin th cos ph, sin th sin ph],
    th = rho sqrt(px^2 + pyb^2),  ph = atan2(pyb, px),  pyb = (l_x / l_y) py,  rho = FOV / l_x,

an equidistant (f-theta) lens: the angle from the boresight grows linearly with the distance
from the centre. With `aspect="paper"` (default) this is eq. 63 exactly. The scaling of p_y by
l_x / l_y makes one row span l_x / l_y = 1.33 times the angle of one column, so the vertical
field of view equals the horizontal one (57.5 deg). A round lid seen face-on then spans
l_y / l_x = 0.753 times as many rows as columns. A real GC1380 has square pixels, so the
formula overstates its vertical field (44.9 deg with the 8 mm lens). Rendering and detection
use the same model, so the simulation is self-consistent either way. `aspect="square"` drops
the scaling (rho per pixel in both directions, the physical sensor).

The mount rotation maps camera-frame vectors to the body frame (FRD). The default looks down:
boresight x_c = body +z, image columns y_c = body +y (right), image rows z_c = body -x. So the
top of the image is the vehicle's nose. Vectors go camera -> body -> NED:
v_ned = R_body_to_ned @ R_mount @ v_c.

A rendered image has (height // scale, width // scale) pixels. Pixel (row, col) of it covers
a scale x scale block of the full-resolution sensor and sits at the offsets
px = scale (col - (W_s - 1) / 2), py = scale (row - (H_s - 1) / 2), with W_s, H_s the
rendered width and height (`CameraModel.index_to_offset` / `offset_to_index`).

The synthetic frames are `slung_env.sensing.renderer.Renderer`'s, the scene's distractors
`slung_env.sensing.distractors`'. The camera's frame period and latency (Sec. 8) are exposed
as constants for the pipeline.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from slung_env._validation import finite_array, integer, nonnegative, rotation, vector3, vectors

__all__ = [
    "DOWNWARD_MOUNT",
    "FRAME_LATENCY",
    "FRAME_PERIOD",
    "Aspect",
    "CameraModel",
    "CameraParams",
]

FRAME_PERIOD = 0.133  # [s] one camera frame processed per 0.133 s (~7.5 Hz); Sec. 8
FRAME_LATENCY = 0.133  # [s] capture to measurement: one processing period; Sec. 8

# Camera -> body for a camera looking straight down (rows of the matrix; its columns are the
# camera axes in the body frame): x_c = +z_b (boresight down), y_c = +y_b (image right = body
# right), z_c = -x_b (image down = body aft, so the image top is the nose). det = +1.
DOWNWARD_MOUNT = ((0.0, 0.0, -1.0), (0.0, 1.0, 0.0), (1.0, 0.0, 0.0))

Aspect = Literal["paper", "square"]


@dataclass(frozen=True)
class CameraParams:
    """The camera: sensor, lens (eq. 63), mount, rendering resolution and sensor noise."""

    width: int = 1360  # l_x [px]; F: Prosilica GC1380, 1360 x 1024 (docs/parameters.md#camera)
    height: int = 1024  # l_y [px]; F: as above
    # [rad] horizontal field of view (rho = FOV / l_x). E: an 8 mm lens on the 2/3 in sensor
    # (docs/parameters.md#camera; the paper does not name the lens); the bucket is then ~23 px
    # wide at 14 m
    field_of_view: float = math.radians(57.5)
    # "paper": eq. 63 exactly (p_y scaled by l_x / l_y; vertical FOV = horizontal FOV);
    # "square": square angular pixels (rho in both directions), the physical sensor. Sec. 5.3
    aspect: Aspect = "paper"
    # camera -> body rotation, (3, 3) rows or (4,) quaternion (w, x, y, z); stored as the
    # (3, 3) matrix. E: looking straight down, image top = nose (DOWNWARD_MOUNT)
    mount_rotation: tuple = DOWNWARD_MOUNT
    scale: int = 1  # render every scale-th pixel (image (l_y // scale, l_x // scale)); E: speed
    # [gray levels] 1 sigma of the additive sensor noise. E: read + shot noise of an 8-bit
    # CCD at mid scale is about 1 % of full scale
    noise_std: float = 2.0
    motion_blur: bool = False  # blur the frame along `blur_px` (Renderer.render); E: off
    # [full-res px] image motion during one exposure (along columns, along rows). E: ~30 deg/s
    # of body rate (a gusty hover) over a ~3 ms exposure at rho = 0.74 mrad/px
    blur_px: tuple[float, float] = (2.0, 0.0)

    def __post_init__(self) -> None:
        integer("width", self.width)
        integer("height", self.height)
        fov = self.field_of_view
        if not (isinstance(fov, int | float) and np.isfinite(fov) and 0.0 < fov < math.pi):
            raise ValueError(f"field_of_view: must be in (0, pi) rad, got {fov!r}")
        if self.aspect not in ("paper", "square"):
            raise ValueError(f"aspect: must be 'paper' or 'square', got {self.aspect!r}")
        mount = rotation("mount_rotation", self.mount_rotation)
        object.__setattr__(self, "mount_rotation", tuple(tuple(float(v) for v in r) for r in mount))
        integer("scale", self.scale)
        if self.scale > min(self.width, self.height):
            raise ValueError(
                f"scale: must be in [1, {min(self.width, self.height)}], got {self.scale}"
            )
        nonnegative("noise_std", self.noise_std)
        if not isinstance(self.motion_blur, bool):
            raise ValueError(f"motion_blur: must be a bool, got {self.motion_blur!r}")
        blur = np.asarray(self.blur_px, dtype=np.float64)
        if blur.shape != (2,) or not np.all(np.isfinite(blur)):
            raise ValueError(f"blur_px: must be 2 finite numbers [px], got {self.blur_px!r}")
        object.__setattr__(self, "blur_px", (float(blur[0]), float(blur[1])))


class CameraModel:
    """Eq. 63 and its inverse, the mount, projection of world points, and pixel indexing.

    Parameters
    ----------
    params : CameraParams
    """

    def __init__(self, params: CameraParams | None = None) -> None:
        self.params = CameraParams() if params is None else params
        p = self.params
        self.rho = p.field_of_view / p.width  # [rad/px] eq. 63
        # pyb = row_factor * py: l_x / l_y for eq. 63 as printed, 1 for square pixels
        self.row_factor = p.width / p.height if p.aspect == "paper" else 1.0
        mount = np.array(p.mount_rotation, dtype=np.float64)
        mount.setflags(write=False)
        self.mount = mount  # (3, 3) camera -> body
        self.image_shape = (p.height // p.scale, p.width // p.scale)  # (rows, cols) rendered
        self._centre = ((self.image_shape[0] - 1) / 2.0, (self.image_shape[1] - 1) / 2.0)

    # ------------------------------------------------------------------ lens (camera frame)

    @property
    def pixel_angles(self) -> tuple[float, float]:
        """Angle spanned by one full-resolution pixel near the centre [rad]: (column, row)."""
        return self.rho, self.rho * self.row_factor

    def pixel_to_unit(self, px, py) -> np.ndarray:
        """Eq. 63: unit vectors (..., 3), camera frame, of pixel offsets px, py [px] (broadcast)."""
        px = finite_array("px", px)
        py = finite_array("py", py)
        pyb = self.row_factor * py
        th = self.rho * np.hypot(px, pyb)
        k = self.rho * np.sinc(th / np.pi)  # sin(th) / sqrt(px^2 + pyb^2), finite at 0
        return np.stack(np.broadcast_arrays(np.cos(th), k * px, k * pyb), axis=-1)

    def unit_to_pixel(self, u) -> tuple[np.ndarray, np.ndarray]:
        """Inverse of eq. 63: pixel offsets (px, py) [px] of camera-frame directions u : (..., 3).

        `u` need not be normalized. Exact for directions less than pi from the boresight; the
        image itself only covers angles up to FOV / 2 (along columns).
        """
        u = vectors("u", u)
        s = np.hypot(u[..., 1], u[..., 2])
        if np.any((s == 0.0) & (u[..., 0] <= 0.0)):
            raise ValueError("u: must be nonzero and not straight behind the camera")
        th = np.arctan2(s, u[..., 0])
        k = np.divide(th / self.rho, s, out=np.zeros_like(s), where=s > 0.0)
        return k * u[..., 1], k * u[..., 2] / self.row_factor

    # ------------------------------------------------------------------ body and world

    def pixel_to_body(self, px, py) -> np.ndarray:
        """Unit vectors (..., 3) in the body frame (FRD) of pixel offsets px, py [px]."""
        return self.pixel_to_unit(px, py) @ self.mount.T

    def body_to_pixel(self, v_body) -> tuple[np.ndarray, np.ndarray]:
        """Pixel offsets (px, py) [px] of body-frame directions v_body : (..., 3)."""
        return self.unit_to_pixel(vectors("v_body", v_body) @ self.mount)

    def camera_to_ned(self, body_to_ned) -> np.ndarray:
        """Rotation (3, 3) camera -> NED for the vehicle attitude body_to_ned : (3, 3)."""
        return rotation("body_to_ned", body_to_ned) @ self.mount

    def project(
        self, point_ned, camera_position_ned, body_to_ned
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pixel offsets of world points.

        Parameters
        ----------
        point_ned : (..., 3) [m] NED points.
        camera_position_ned : (3,) [m] the camera's position, NED.
        body_to_ned : (3, 3) the vehicle attitude (body -> NED).

        Returns
        -------
        px, py : (...) [px] offsets from the image centre, full resolution.
        visible : (...) bool, the point is in front of the lens (less than 90 deg off the
            boresight) and inside the image.
        """
        points = vectors("point_ned", point_ned)
        o = vector3("camera_position_ned", camera_position_ned)
        v_c = (points - o) @ self.camera_to_ned(body_to_ned)  # rows: R_cn^T (p - o)
        if np.any(np.all(v_c == 0.0, axis=-1)):
            raise ValueError("point_ned: a point coincides with camera_position_ned")
        front = v_c[..., 0] > 0.0
        # straight behind has no pixel: map it to the boresight, it is not visible anyway
        behind = ~front & (np.hypot(v_c[..., 1], v_c[..., 2]) == 0.0)
        px, py = self.unit_to_pixel(np.where(behind[..., None], [1.0, 0.0, 0.0], v_c))
        visible = front & self.in_image(px, py)
        return px, py, visible

    # ------------------------------------------------------------------ image indexing

    def in_image(self, px, py) -> np.ndarray:
        """Whether offsets px, py [px] fall on the sensor (|px| < l_x / 2, |py| < l_y / 2)."""
        return (np.abs(px) < self.params.width / 2.0) & (np.abs(py) < self.params.height / 2.0)

    def index_to_offset(self, row, col) -> tuple[np.ndarray, np.ndarray]:
        """Pixel offsets (px, py) [full-res px] of (sub-pixel) indices of the rendered image."""
        s = self.params.scale
        return (
            s * (np.asarray(col, dtype=np.float64) - self._centre[1]),
            s * (np.asarray(row, dtype=np.float64) - self._centre[0]),
        )

    def offset_to_index(self, px, py) -> tuple[np.ndarray, np.ndarray]:
        """(Sub-pixel) indices (row, col) in the rendered image of offsets px, py [px]."""
        s = self.params.scale
        return (
            np.asarray(py, dtype=np.float64) / s + self._centre[0],
            np.asarray(px, dtype=np.float64) / s + self._centre[1],
        )

    def projected_radius_px(self, radius: float, distance: float) -> float:
        """Radius [full-res px, along columns] of a face-on disk at the image centre.

        radius [m] of the disk, distance [m] from the camera to its centre. The disk spans
        1 / row_factor times as many rows (`pixel_angles`). This is the `expected_radius_px`
        the detector takes.
        """
        if not (np.isfinite(radius) and radius > 0):
            raise ValueError(f"radius: must be a finite number > 0 [m], got {radius!r}")
        if not (np.isfinite(distance) and distance > 0):
            raise ValueError(f"distance: must be a finite number > 0 [m], got {distance!r}")
        return float(math.atan2(radius, distance) / self.rho)
