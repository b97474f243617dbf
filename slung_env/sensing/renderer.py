"""The camera's fast synthetic frames: ground, distractors, lid, line, blur and noise.

`Renderer` draws a flat textured ground, ground distractors (bright patches, bright lines,
glints: `slung_env.sensing.distractors`), the bucket's white lid (its exact projected
ellipse, edges antialiased by coverage), the line as a thin dark stroke, optional motion blur,
and Gaussian sensor noise, into a uint8 gray image of the `CameraModel`'s shape.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numba import njit
from scipy.special import ndtri

from slung_env._validation import (
    finite,
    finite_array,
    gray_level,
    integer,
    positive,
    vector3,
    vectors,
)
from slung_env.sensing.camera import CameraModel, CameraParams
from slung_env.sensing.distractors import BrightLine, BrightPatch, Distractor, Glint

__all__ = ["RenderParams", "Renderer"]


@dataclass(frozen=True)
class RenderParams:
    """The synthetic scene around the lid."""

    ground_altitude: float = 0.0  # [m] NED z of the flat ground; E: the maneuvers' origin level
    texel: float = 0.05  # [m] ground texture cell; E: ~2 px at 30 m, so the texture is smooth
    texture_size: int = 1024  # texels per side of the periodic texture tile (51 m); E
    # [gray] darkest, brightest ground level. E: grass, soil and asphalt are mid-grays when
    # the exposure keeps the white lid (~240) below saturation
    ground_gray: tuple[float, float] = (60.0, 140.0)
    sky_gray: float = 170.0  # [gray] rays that miss the ground (the horizon); E
    lid_gray: float = 240.0  # [gray] the white lid; E: "about 230-250" at that exposure
    cable_gray: float = 40.0  # [gray] the line; E: a dark braided line
    cable_diameter: float = 0.0064  # [m] 1/4 in line; docs/parameters.md#line
    supersample: int = 4  # subsamples per axis of a pixel on a shape's edge (coverage); E
    # [rendered px] the ground texture is sampled every ground_step pixels and bilinearly
    # upsampled. E: its finest grain (1.5 texels = 7.5 cm) is ~3 px wide at 30 m height
    ground_step: int = 2
    map_step: int = 8  # [samples] grid of exact ray-ground hits, bilinear between; E: < 0.01 px

    def __post_init__(self) -> None:
        finite("ground_altitude", self.ground_altitude, "[m]")
        positive("texel", self.texel)
        integer("texture_size", self.texture_size, 8)
        if np.shape(self.ground_gray) != (2,):
            raise ValueError(
                f"ground_gray: expected (darkest, brightest), got {self.ground_gray!r}"
            )
        lo, hi = self.ground_gray
        gray_level("ground_gray[0]", lo)
        gray_level("ground_gray[1]", hi)
        if lo > hi:
            raise ValueError(f"ground_gray: must be (darkest, brightest), got {self.ground_gray}")
        for name in ("sky_gray", "lid_gray", "cable_gray"):
            gray_level(name, getattr(self, name))
        positive("cable_diameter", self.cable_diameter)
        integer("supersample", self.supersample)
        integer("ground_step", self.ground_step)
        integer("map_step", self.map_step, 2)


# ---------------------------------------------------------------------- compiled kernels

_DISK, _STRIP = 0, 1  # shape kinds of _composite_shape (internal)
_TILE = 8  # [px] culling tile of _composite_shape


@njit(cache=True)
def _shape_coverage(
    px, py, o, rcn, rho, row_factor, kind, centre, normal, e1, half_length, size
):  # pragma: no cover - compiled
    """For the ray of pixel offsets (px, py) (eq. 63, the compiled twin of
    CameraModel.pixel_to_unit, rotated to NED by rcn): the signed distance [m] of its hit on the
    shape's plane from the shape's boundary (< 0 inside), the hit distance t [m] along the
    ray (t <= 0: no hit in front), and normal . ray (the cosine of the incidence)."""
    pyb = row_factor * py
    r = math.sqrt(px * px + pyb * pyb)
    th = rho * r
    c = math.cos(th)
    k = rho if r == 0.0 else math.sin(th) / r
    u0, u1, u2 = c, k * px, k * pyb
    d0 = rcn[0, 0] * u0 + rcn[0, 1] * u1 + rcn[0, 2] * u2
    d1 = rcn[1, 0] * u0 + rcn[1, 1] * u1 + rcn[1, 2] * u2
    d2 = rcn[2, 0] * u0 + rcn[2, 1] * u1 + rcn[2, 2] * u2
    den = normal[0] * d0 + normal[1] * d1 + normal[2] * d2
    if abs(den) < 1e-12:
        return 1e30, -1.0, den
    t = (
        normal[0] * (centre[0] - o[0])
        + normal[1] * (centre[1] - o[1])
        + normal[2] * (centre[2] - o[2])
    ) / den
    q0 = o[0] + t * d0 - centre[0]
    q1 = o[1] + t * d1 - centre[1]
    q2 = o[2] + t * d2 - centre[2]
    if kind == _DISK:  # disk of radius `size`
        return math.sqrt(q0 * q0 + q1 * q1 + q2 * q2) - size, t, den
    a = q0 * e1[0] + q1 * e1[1] + q2 * e1[2]  # along the strip, from its middle
    b2 = q0 * q0 + q1 * q1 + q2 * q2 - a * a
    excess = abs(a) - half_length
    if excess > 0.0:
        b2 += excess * excess
    return math.sqrt(max(b2, 0.0)) - size, t, den


@njit(cache=True)
def _composite_shape(
    img, row0, row1, col0, col1, row_c, col_c, scale, o, rcn, rho, row_factor,
    kind, centre, normal, e1, half_length, size, gray, ss,
):  # fmt: skip  # pragma: no cover - compiled
    """Blend a flat shape of gray level `gray` into img[row0:row1, col0:col1] by coverage.

    Tiles whose centre lies farther from the boundary than the tile's footprint are filled
    or skipped whole; pixels near the boundary are supersampled ss x ss, with the distance
    linearized across the pixel (two extra rays) unless the shape is under ~2 px across.
    """
    step = rho * scale * max(1.0, row_factor)  # [rad] angle of one image pixel, upper bound
    for tr in range(row0, row1, _TILE):
        for tc in range(col0, col1, _TILE):
            r_end = min(tr + _TILE, row1)
            c_end = min(tc + _TILE, col1)
            cy = 0.5 * (tr + r_end - 1)
            cx = 0.5 * (tc + c_end - 1)
            dist, t, den = _shape_coverage(
                scale * (cx - col_c), scale * (cy - row_c), o, rcn, rho, row_factor,
                kind, centre, normal, e1, half_length, size,
            )  # fmt: skip
            if t > 0.0:
                foot = t * step * _TILE / max(abs(den), 0.05)  # > the tile half-diagonal
                if dist > foot:
                    continue
                if dist < -foot:
                    for i in range(tr, r_end):
                        for j in range(tc, c_end):
                            img[i, j] = gray
                    continue
            for i in range(tr, r_end):
                for j in range(tc, c_end):
                    px = scale * (j - col_c)
                    py = scale * (i - row_c)
                    dist, t, den = _shape_coverage(
                        px, py, o, rcn, rho, row_factor, kind, centre, normal, e1,
                        half_length, size,
                    )  # fmt: skip
                    if t <= 0.0:
                        continue
                    foot = 1.5 * t * step / max(abs(den), 0.05)
                    if dist > foot:
                        continue
                    if dist < -foot:
                        img[i, j] = gray
                        continue
                    inside = 0
                    if size > 1.5 * foot:
                        # the boundary is straight within a pixel: linearize the distance
                        h = 0.5 * scale
                        gx = (
                            _shape_coverage(
                                px + h, py, o, rcn, rho, row_factor, kind, centre, normal, e1,
                                half_length, size,
                            )[0] - dist
                        ) / h  # fmt: skip
                        gy = (
                            _shape_coverage(
                                px, py + h, o, rcn, rho, row_factor, kind, centre, normal, e1,
                                half_length, size,
                            )[0] - dist
                        ) / h  # fmt: skip
                        for a in range(ss):
                            for b in range(ss):
                                dx = scale * ((b + 0.5) / ss - 0.5)
                                dy = scale * ((a + 0.5) / ss - 0.5)
                                if dist + gx * dx + gy * dy <= 0.0:
                                    inside += 1
                    else:  # a small shape (a glint, a thin line): ray by ray
                        for a in range(ss):
                            for b in range(ss):
                                sx = px + scale * ((b + 0.5) / ss - 0.5)
                                sy = py + scale * ((a + 0.5) / ss - 0.5)
                                d2, t2, _ = _shape_coverage(
                                    sx, sy, o, rcn, rho, row_factor, kind, centre, normal, e1,
                                    half_length, size,
                                )  # fmt: skip
                                if t2 > 0.0 and d2 <= 0.0:
                                    inside += 1
                    if inside > 0:
                        cov = inside / (ss * ss)
                        img[i, j] += cov * (gray - img[i, j])


@njit(cache=True)
def _quantize(img, noise_index, table, out):  # pragma: no cover - compiled
    """out = round(clip(img + table[noise_index])) as uint8; no noise if table is empty."""
    rows, cols = img.shape
    noisy = table.shape[0] > 0
    k = 0
    for i in range(rows):
        for j in range(cols):
            v = img[i, j] + 0.5
            if noisy:
                v += table[noise_index[k]]
                k += 1
            if v < 0.0:
                v = 0.0
            elif v > 255.0:
                v = 255.0
            out[i, j] = np.uint8(v)


def _periodic_texture(rng: np.random.Generator, n: int, gray: tuple[float, float]) -> np.ndarray:
    """A seeded periodic n x n ground texture (float32) spanning the gray range.

    White noise shaped by a sum of Gaussian low-pass filters (1.5 to 40 texels: grain, tufts,
    patches of soil), normalized to [gray[0], gray[1]].
    """
    white = rng.standard_normal((n, n))
    f = np.fft.fftfreq(n)[:, None] ** 2 + np.fft.rfftfreq(n)[None, :] ** 2  # [1/texel^2]
    shaping = np.zeros_like(f)
    for sigma, weight in ((1.5, 0.25), (4.0, 0.3), (12.0, 0.3), (40.0, 0.15)):
        gain = np.exp(-2.0 * np.pi**2 * sigma**2 * f)
        shaping += weight * gain / np.sqrt(np.sum(gain**2) / gain.size)  # unit variance each
    field_ = np.fft.irfft2(np.fft.rfft2(white) * shaping, s=(n, n))
    lo, hi = field_.min(), field_.max()
    return (gray[0] + (gray[1] - gray[0]) * (field_ - lo) / max(hi - lo, 1e-12)).astype(np.float32)


# Truncated Gaussian noise by inverse-CDF sampling of 16-bit uniforms: exact quantiles of
# N(0, 1) at 65536 levels, tails cut at +-4.33 sigma. Two random bytes per pixel are much
# cheaper than a normal variate each.
_NOISE_LEVELS = 65536
_UNIT_NOISE = ndtri((np.arange(_NOISE_LEVELS) + 0.5) / _NOISE_LEVELS)


class Renderer:
    """Synthetic frames of the downward camera.

    Parameters
    ----------
    camera_params : CameraParams
    rng : numpy.random.Generator
        Seeds the ground texture (once, here) and the sensor noise (every frame).
    params : RenderParams
        The scene (ground, lid, line gray levels).

    Notes
    -----
    The ground: exact ray-plane hits on a coarse grid (every `map_step` ground samples),
    bilinearly interpolated (cv2.resize) to ground samples every `ground_step` pixels, the
    periodic texture sampled there with cv2.remap (bilinear, BORDER_WRAP), and the result
    bilinearly upsampled to every pixel. The f-theta lens and the perspective are smooth, so
    the interpolated hit points are within 0.01 px of the exact ones; the texture has no
    detail finer than about 3 px at 30 m height, so sampling it every 2 px loses nothing.
    Shapes (lid, patches, lines, glints) are tested ray by ray (eq. 63 rays against the
    shape's plane) inside their projected bounding box only, whole 8 px tiles away from an
    edge at once, edge pixels supersampled for coverage.
    Noise is N(0, noise_std^2) truncated at 4.33 sigma (16-bit inverse-CDF sampling), added
    before rounding to uint8.
    """

    def __init__(
        self,
        camera_params: CameraParams | None = None,
        rng: np.random.Generator | None = None,
        params: RenderParams | None = None,
    ) -> None:
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng: must be a numpy.random.Generator, got {rng!r}")
        self.camera = CameraModel(camera_params)
        self.params = RenderParams() if params is None else params
        self.rng = rng
        p = self.params
        self.texture = _periodic_texture(rng, p.texture_size, p.ground_gray)
        self._period = p.texture_size * p.texel  # [m]
        self._noise_table = (self.camera.params.noise_std * _UNIT_NOISE).astype(np.float32)
        if self.camera.params.noise_std == 0.0:
            self._noise_table = np.zeros(0, np.float32)
        self._ground_grid()

    # ------------------------------------------------------------------ the ground

    def _ground_grid(self) -> None:
        """Camera-frame rays of the coarse grid of exact ray-ground hits.

        The ground is sampled every q = ground_step rendered pixels (sample j at image
        position q j + (q - 1) / 2, so that cv2.resize by q interpolates the samples onto the
        pixels exactly). The hits are exact on nodes every G = map_step samples (node k at
        sample position G (k - 1) + (G - 1) / 2, one node beyond each edge, so that
        cv2.resize by G interpolates them onto the samples exactly; the samples start at
        output offset G).
        """
        q, g = self.params.ground_step, self.params.map_step
        rows, cols = self.camera.image_shape
        self._samples = (-(-rows // q), -(-cols // q))
        nr, nc = -(-self._samples[0] // g) + 2, -(-self._samples[1] // g) + 2
        node_r = q * (g * (np.arange(nr) - 1) + (g - 1) / 2.0) + (q - 1) / 2.0
        node_c = q * (g * (np.arange(nc) - 1) + (g - 1) / 2.0) + (q - 1) / 2.0
        px, py = self.camera.index_to_offset(node_r[:, None], node_c[None, :])
        self._grid_rays = self.camera.pixel_to_unit(px, py)  # (nr, nc, 3)

    def _ground(self, o: np.ndarray, rcn: np.ndarray) -> np.ndarray:
        """The textured ground plane, float32 (rows, cols) [gray]."""
        p = self.params
        q, g = p.ground_step, p.map_step
        rows, cols = self.camera.image_shape
        d = self._grid_rays @ rcn.T  # (nr, nc, 3) NED ray directions
        dz = d[..., 2]
        height = p.ground_altitude - o[2]  # [m] > 0 when above the ground
        sky = (dz <= 1e-3) | (height <= 0.0)
        t = height / np.where(sky, 1.0, dz)
        origin = o[:2] - np.floor(o[:2] / self._period) * self._period  # keep coords small
        limit = 30000.0  # [texels] cv2.remap's fixed-point range
        tex_r = np.clip((origin[0] + t * d[..., 0]) / p.texel, -limit, limit)  # north: rows
        tex_c = np.clip((origin[1] + t * d[..., 1]) / p.texel, -limit, limit)  # east: cols
        coarse = np.stack([tex_c, tex_r], axis=-1).astype(np.float32)
        sr, sc = self._samples
        size = (g * coarse.shape[1], g * coarse.shape[0])
        maps = cv2.resize(coarse, size, interpolation=cv2.INTER_LINEAR)[g : g + sr, g : g + sc]
        img = cv2.remap(self.texture, maps, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)
        if np.any(sky):
            mask = cv2.resize(sky.astype(np.float32), size, interpolation=cv2.INTER_LINEAR)
            img[mask[g : g + sr, g : g + sc] > 0.5] = p.sky_gray
        if q > 1:
            img = cv2.resize(img, (q * sc, q * sr), interpolation=cv2.INTER_LINEAR)
            if img.shape != (rows, cols):
                img = np.ascontiguousarray(img[:rows, :cols])
        return img

    # ------------------------------------------------------------------ shapes

    def _bbox(self, points_ned, o, rcn) -> tuple[int, int, int, int] | None:
        """Index bounding box (row0, row1, col0, col1) of projected points, padded and clipped."""
        v_c = (points_ned - o) @ rcn
        if not np.any(v_c[:, 0] > 0.0):
            return None
        v_c = v_c[v_c[:, 0] > -0.5 * np.linalg.norm(v_c, axis=1)]  # drop points behind
        px, py = self.camera.unit_to_pixel(v_c)
        r, c = self.camera.offset_to_index(px, py)
        rows, cols = self.camera.image_shape
        pad = 2
        row0 = max(int(np.floor(r.min())) - pad, 0)
        row1 = min(int(np.ceil(r.max())) + pad + 1, rows)
        col0 = max(int(np.floor(c.min())) - pad, 0)
        col1 = min(int(np.ceil(c.max())) + pad + 1, cols)
        if row0 >= row1 or col0 >= col1:
            return None
        return row0, row1, col0, col1

    def _disk(self, img, o, rcn, centre, normal, radius, gray) -> None:
        a = np.cross(normal, [1.0, 0.0, 0.0])
        if np.linalg.norm(a) < 0.1:
            a = np.cross(normal, [0.0, 1.0, 0.0])
        a /= np.linalg.norm(a)
        b = np.cross(normal, a)
        ang = np.linspace(0.0, 2.0 * np.pi, 32, endpoint=False)[:, None]
        rim = centre + radius * (np.cos(ang) * a + np.sin(ang) * b)
        box = self._bbox(np.vstack([rim, centre]), o, rcn)
        if box is not None:
            self._shape(img, box, o, rcn, _DISK, centre, normal, a, 0.0, radius, gray)

    def _strip(self, img, o, rcn, line: BrightLine) -> None:
        start, end = np.array(line.start_ned), np.array(line.end_ned)
        along = (end - start) / np.linalg.norm(end - start)
        across = np.cross([0.0, 0.0, 1.0], along)
        across /= np.linalg.norm(across)
        normal = np.cross(along, across)
        half = 0.5 * line.width
        s = np.linspace(0.0, 1.0, 33)[:, None]
        edge = start + s * (end - start)
        box = self._bbox(np.vstack([edge + half * across, edge - half * across]), o, rcn)
        if box is not None:
            self._shape(
                img, box, o, rcn, _STRIP, 0.5 * (start + end), normal, along,
                0.5 * float(np.linalg.norm(end - start)), half, line.gray,
            )  # fmt: skip

    def _shape(self, img, box, o, rcn, kind, centre, normal, e1, half_length, size, gray):
        cam = self.camera
        _composite_shape(
            img, box[0], box[1], box[2], box[3], cam._centre[0], cam._centre[1],
            float(cam.params.scale), o, rcn, cam.rho, cam.row_factor, kind,
            np.asarray(centre, np.float64), np.asarray(normal, np.float64),
            np.asarray(e1, np.float64), float(half_length), float(size), float(gray),
            self.params.supersample,
        )  # fmt: skip

    def _cable(self, img, points: np.ndarray, o, rcn) -> None:
        """The line as a dark stroke: each segment split in 8, each piece as wide as the
        line's apparent width at its distance (alpha = width when under one pixel)."""
        pieces = 8
        s = np.linspace(0.0, 1.0, pieces + 1)[:-1, None, None]
        a, b = points[:-1], points[1:]
        nodes = np.concatenate([(a + s * (b - a)).transpose(1, 0, 2).reshape(-1, 3), b[-1:]])
        v_c = (nodes - o) @ rcn
        dist = np.linalg.norm(v_c, axis=1)
        front = v_c[:, 0] > 0.1 * dist  # within ~84 deg of the boresight
        px, py = self.camera.unit_to_pixel(np.where(front[:, None], v_c, [1.0, 0.0, 0.0]))
        r, c = self.camera.offset_to_index(px, py)
        shift = 4  # cv2 sub-pixel bits
        pts = np.round(np.stack([c, r], axis=1) * (1 << shift))
        ok = front & np.all(np.abs(pts) < 2**28, axis=1)
        rho_img = self.camera.rho * self.camera.params.scale
        mask = np.zeros(img.shape, np.uint8)
        drawn = False
        for k in range(len(nodes) - 1):
            if not (ok[k] and ok[k + 1]):
                continue
            width = self.params.cable_diameter / (0.5 * (dist[k] + dist[k + 1]) * rho_img)
            p0 = (int(pts[k, 0]), int(pts[k, 1]))
            p1 = (int(pts[k + 1, 0]), int(pts[k + 1, 1]))
            value = round(255 * min(width, 1.0))
            thick = max(1, round(width))
            cv2.line(mask, p0, p1, value, thick, cv2.LINE_AA, shift)
            drawn = True
        if drawn:
            box = cv2.boundingRect(mask)
            x, y, w, h = box
            sub = img[y : y + h, x : x + w]
            sub += (mask[y : y + h, x : x + w].astype(np.float32) / 255.0) * (
                self.params.cable_gray - sub
            )

    # ------------------------------------------------------------------ frame

    def render(
        self,
        camera_position_ned,
        body_to_ned,
        lid_centre_ned=None,
        lid_axis_ned=None,
        lid_radius: float = 0.12,
        cable_points=None,
        distractors: tuple[Distractor, ...] | list[Distractor] | None = (),
        blur_px=None,
    ) -> np.ndarray:
        """One gray frame.

        Parameters
        ----------
        camera_position_ned : (3,) [m] the camera's position, NED (above the ground).
        body_to_ned : (3, 3) the vehicle attitude, body -> NED (the mount is applied here).
        lid_centre_ned : (3,) [m] NED centre of the lid, or None for a frame without the load.
        lid_axis_ned : (3,) the bucket's axis (normalized here), pointing DOWN out of the lid
            into the bucket (the load's body z, `slung_env.sim.load`). The lid's outward
            normal is -lid_axis_ned, which points up towards the camera when the bucket
            hangs; the lid is drawn only when the camera is on that side. Required with
            lid_centre_ned.
        lid_radius : [m] radius of the lid. E: the 0.24 m bucket (docs/parameters.md#load).
        cable_points : (n, 3) [m] NED points along the line (n >= 2), or None. Drawn over the
            lid (the line is between the camera and the lid).
        distractors : BrightPatch, Glint and BrightLine items, drawn in order under the lid
            (None or empty: none).
        blur_px : (2,) [full-res px] image motion during the exposure (columns, rows); None
            uses camera_params.blur_px. Applied only when camera_params.motion_blur is True.

        Returns
        -------
        (height // scale, width // scale) uint8 gray image.
        """
        o = vector3("camera_position_ned", camera_position_ned)
        rcn = self.camera.camera_to_ned(body_to_ned)
        img = self._ground(o, rcn)
        for item in distractors or ():
            if isinstance(item, BrightPatch):
                c = np.array(item.centre_ned)
                self._disk(img, o, rcn, c, np.array([0.0, 0.0, 1.0]), item.radius, item.gray)
            elif isinstance(item, Glint):
                c = np.array(item.centre_ned)
                n = c - o
                if np.linalg.norm(n) > item.radius:
                    n /= np.linalg.norm(n)
                    self._disk(img, o, rcn, c, n, item.radius, item.gray)
            elif isinstance(item, BrightLine):
                self._strip(img, o, rcn, item)
            else:
                raise ValueError(
                    f"distractors: items must be BrightPatch, Glint or BrightLine, got {item!r}"
                )
        if lid_centre_ned is not None:
            centre = vector3("lid_centre_ned", lid_centre_ned)
            if lid_axis_ned is None:
                raise ValueError("lid_axis_ned: required with lid_centre_ned, a (3,) unit vector")
            axis = vector3("lid_axis_ned", lid_axis_ned)
            norm = float(np.linalg.norm(axis))
            if norm < 1e-9:
                raise ValueError("lid_axis_ned: must be nonzero")
            positive("lid_radius", lid_radius)
            up = -axis / norm  # the lid's outward normal
            if float(up @ (o - centre)) > 0.0:
                self._disk(img, o, rcn, centre, up, lid_radius, self.params.lid_gray)
        if cable_points is not None:
            pts = vectors("cable_points", cable_points)
            if pts.ndim != 2 or pts.shape[0] < 2:
                raise ValueError(f"cable_points: expected shape (n >= 2, 3), got {pts.shape}")
            self._cable(img, pts, o, rcn)
        cam = self.camera.params
        blur = cam.blur_px if blur_px is None else finite_array("blur_px", blur_px)
        if np.shape(blur) != (2,):
            raise ValueError(f"blur_px: expected 2 numbers [px], got {blur!r}")
        if cam.motion_blur:
            img = self._blur(img, np.asarray(blur, np.float64) / cam.scale)
        out = np.empty(img.shape, np.uint8)
        if self._noise_table.size:
            index = np.frombuffer(self.rng.bytes(2 * img.size), np.uint16)
        else:
            index = np.zeros(0, np.uint16)
        _quantize(img, index, self._noise_table, out)
        return out

    @staticmethod
    def _blur(img: np.ndarray, motion: np.ndarray) -> np.ndarray:
        """Average along the image-space motion (col, row) [rendered px]: a 1-D line kernel."""
        length = float(np.hypot(*motion))
        if length < 0.5:
            return img
        half = math.ceil(length / 2.0)
        size = 2 * half + 1
        kernel = np.zeros((size, size), np.float32)
        samples = max(2, math.ceil(4 * length))
        for s in np.linspace(-0.5, 0.5, samples):
            x, y = half + s * motion[0], half + s * motion[1]
            x0, y0 = math.floor(x), math.floor(y)
            fx, fy = x - x0, y - y0
            for dy, wy in ((0, 1 - fy), (1, fy)):
                for dx, wx in ((0, 1 - fx), (1, fx)):
                    if 0 <= y0 + dy < size and 0 <= x0 + dx < size:
                        kernel[y0 + dy, x0 + dx] += wy * wx
        kernel /= kernel.sum()
        return cv2.filter2D(img, -1, kernel, borderType=cv2.BORDER_REFLECT)
