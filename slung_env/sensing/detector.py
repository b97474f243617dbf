"""The white-disk detector of Sec. 5.3 (eqs. 61-62), exact and fast.

Eq. 61 scores pixel (u, v) as S = prod_{(i, j) in R} Phi((P_{u+i, v+j} - mu) / sigma), with
R = {|i| + |j| <= r} the diamond of eq. 62. It is computed here as log S, a sum of logs of
the normal CDF (`scipy.special.log_ndtr` through a 256-entry table), so a dark pixel adds
a large negative number and never underflows to 0.

Speed comes from the bound log S <= log Phi((P_k - mu) / sigma), which holds for every pixel
k in the diamond because each factor is <= 1 (it holds in floating point too: adding a
non-positive number never increases a sum). Let t* be the lowest gray level whose own
log-CDF is still >= the threshold `min_log_score`. A pixel can then pass only if its whole
diamond is >= t*. So the frame is thresholded at t*, eroded with the diamond structuring
element (OpenCV), and the exact sum is evaluated only at the pixels that survive. Both run
only inside a box that must hold every such diamond: a diamond spans 2 r + 1 rows, so only
every (2 r + 1)-th row is read to find it. The set of pixels with log S >= min_log_score and
their scores are identical to the brute force (tests/slung_env/detector_reference.py), because the
compiled sum adds the same table entries in the same order.

Then, per candidate, the ring test: the ring of pixels just outside the expected lid must
be dark (rejects the inside of bright patches larger than the lid). Per blob, best score
first: the sub-pixel centre (a coverage-weighted centroid of the lid's pixels), the area
test (the blob is not much smaller than the lid: glints) and the isolation test (no bright
pixels out to twice the lid's size: road markings). If nothing passes with r, a diamond
of about half the size is tried (the dark line crosses the lid; `DiskDetector`). The
search is gated to a window around the predicted pixel when one is given, with a fallback
to the whole frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np
from numba import njit
from scipy.special import log_ndtr

from slung_env._validation import gray_image, in_interval, integer, positive
from slung_env.sensing.camera import CameraModel, CameraParams


@dataclass(frozen=True)
class DetectorParams:
    """Eq. 61-62 and the candidate tests around them."""

    mu: float = 220.0  # [gray] mean of the lid's pixel distribution; Sec. 5.3 (Fig. 5)
    sigma: float = 5.0  # [gray] its standard deviation; Sec. 5.3 (Fig. 5)
    # r of eq. 62 [rendered px], or None: r = max(1, floor(a - radius_margin)) with a the
    # lid's smaller projected semi-axis in rendered pixels. Sec. 5.3: "determined by the
    # length of the cable and the camera resolution"
    radius: int | None = None
    # [rendered px] how far inside the rim the diamond's tips stay when r is automatic. E:
    # half a pixel of peak quantization, the antialiased rim pixel, a few % of range error
    radius_margin: float = 1.0
    # threshold on log S. E: -20 = log Phi(-6.1), so one pixel 30 gray levels (6 sigma)
    # below mu rejects a candidate by itself, while a lid at 240 +- 5 gray scores about -1
    # over the 113 pixels of r = 7 (measured in tests); the floor t* is then gray 190
    min_log_score: float = -20.0
    # [rendered px] the ring test: samples on an ellipse this far outside the expected lid
    # semi-axes (samples off the image count as bright: the lid must be wholly in view). E:
    # clears the rim's antialiased pixels and a ~10 % range error at 14 m
    ring_margin: float = 3.0
    # [gray] a ring sample brighter than this is "bright"; also the level below which a
    # pixel gets no weight in the sub-pixel centroid. E: the ground's brightest level (140)
    # plus 4 sigma of the sensor noise (5)
    ring_max: float = 160.0
    # reject a candidate when more than this fraction of its ring samples are bright. E:
    # inside a larger patch it is > 0.5; around the lid only noise (< 2 %) or clutter
    # touching the ring; stripes are left to the isolation test (max_outer_fraction)
    ring_max_bright_fraction: float = 0.2
    # after the ring test, the lid's blob (the sub-pixel centroid's total weight) must cover
    # at least this fraction of the expected ellipse pi a_c a_r. E: allows 60 deg of tilt, a
    # 30 % range error and the line's shadow; a glint of 2 px radius is under 5 %
    min_area_fraction: float = 0.5
    # when nothing passes with r, search again with the smaller r' of
    # `DiskDetector.fallback_radius`. E: the line ends at the lid's centre and crosses its rim
    # whenever the camera is not exactly above it, so the full-size diamond always holds some
    # of its dark pixels; r' fits beside it (measured in tests)
    line_fallback: bool = True
    # isolation test: the blob's weight between the lid's ellipse (semi-axes a + 2 px) and
    # twice its size (2 a + 2, which must lie in the frame) must be at most this fraction of
    # the weight inside. E: a lid has ~0 there (dark ground, dark line); the end of a road
    # marking or a patch's edge ~1; inf switches the test off
    max_outer_fraction: float = 0.2
    max_blobs: int = 8  # bright blobs tried (best score first) before giving up; E
    window: int = 96  # [full-res px] half-size of the gated search; E: ~4 deg of swing at 14 m
    # RGB reference (0-255) of a coloured disk (Sec. 5.3: red or orange over snow), or None
    # for a gray image. With a colour, P = 255 - min(255, |RGB - reference|) feeds eq. 61
    color: tuple[float, float, float] | None = None
    lid_radius: float = 0.12  # [m] for the default expected radius. E: the 0.24 m bucket
    nominal_range: float = 14.02  # [m] camera -> lid if none is given; Sec. 4 (46 ft line)

    def __post_init__(self) -> None:
        in_interval("mu", self.mu, 0.0, 255.0)
        positive("sigma", self.sigma, "[gray]")
        if self.radius is not None and (
            isinstance(self.radius, bool)
            or not isinstance(self.radius, int | np.integer)
            or self.radius < 1
        ):
            raise ValueError(f"radius: must be None or an integer >= 1 [px], got {self.radius!r}")
        in_interval("radius_margin", self.radius_margin, 0.0)
        if not (isinstance(self.min_log_score, int | float) and self.min_log_score <= 0.0) or (
            math.isnan(self.min_log_score)
        ):
            raise ValueError(
                f"min_log_score: must be a number in [-inf, 0] (log S <= 0), "
                f"got {self.min_log_score!r}"
            )
        in_interval("ring_margin", self.ring_margin, 0.0)
        in_interval("ring_max", self.ring_max, 0.0, 255.0)
        if self.ring_max >= self.mu:
            raise ValueError(f"ring_max: must be below mu = {self.mu}, got {self.ring_max!r}")
        in_interval("ring_max_bright_fraction", self.ring_max_bright_fraction, 0.0, 1.0)
        in_interval("min_area_fraction", self.min_area_fraction, 0.0, 1.0)
        if not (isinstance(self.max_outer_fraction, int | float) and self.max_outer_fraction >= 0):
            raise ValueError(
                f"max_outer_fraction: must be a number >= 0 (inf: no isolation test), "
                f"got {self.max_outer_fraction!r}"
            )
        if not isinstance(self.line_fallback, bool):
            raise ValueError(f"line_fallback: must be a bool, got {self.line_fallback!r}")
        integer("max_blobs", self.max_blobs)
        integer("window", self.window)
        if self.color is not None:
            try:
                c = np.asarray(self.color, dtype=np.float64)
            except (TypeError, ValueError):
                c = np.full(1, np.nan)
            if c.shape != (3,) or not np.all(np.isfinite(c)) or np.any((c < 0) | (c > 255)):
                raise ValueError(f"color: must be None or 3 values in [0, 255], got {self.color}")
            object.__setattr__(self, "color", tuple(float(v) for v in c))
        positive("lid_radius", self.lid_radius, "[m]")
        positive("nominal_range", self.nominal_range, "[m]")


@dataclass(frozen=True)
class Detection:
    """A detected lid.

    px, py are offsets from the image centre in full-resolution pixels (the `CameraModel`
    convention, px along columns, py along rows), whatever the render scale: feed them to
    `CameraModel.pixel_to_body`.
    """

    px: float  # [full-res px] sub-pixel centre, along columns
    py: float  # [full-res px] sub-pixel centre, along rows
    log_score: float  # log S (eq. 61) at the best pixel, >= min_log_score
    radius_px: float  # [full-res px, along columns] apparent lid radius from the blob area
    searched_window: bool  # found in the gated window (False: whole frame, or its fallback)
    diamond_radius: int  # r of eq. 62 used [rendered px]


# ------------------------------------------------------------------------- eq. 61-62 parts


def diamond_offsets(r: int) -> np.ndarray:
    """Eq. 62: the offsets (i, j) with |i| + |j| <= r, shape (2 r^2 + 2 r + 1, 2), rows first."""
    integer("r", r)
    return np.array(
        [(i, j) for i in range(-r, r + 1) for j in range(-(r - abs(i)), r - abs(i) + 1)],
        dtype=np.int64,
    )


def log_cdf_table(mu: float, sigma: float) -> np.ndarray:
    """log Phi((g - mu) / sigma) for the gray levels g = 0..255, shape (256,)."""
    if not (np.isfinite(sigma) and sigma > 0):
        raise ValueError(f"sigma: must be > 0, got {sigma!r}")
    if not np.isfinite(mu):
        raise ValueError(f"mu: must be finite, got {mu!r}")
    return log_ndtr((np.arange(256, dtype=np.float64) - mu) / sigma)


def gray_floor(table: np.ndarray, min_log_score: float) -> int:
    """t*: the lowest gray level whose own log-CDF is >= min_log_score (256: none)."""
    ok = np.nonzero(table >= min_log_score)[0]
    return int(ok[0]) if ok.size else 256


@lru_cache(maxsize=64)
def _diamond(r: int) -> tuple[np.ndarray, np.ndarray]:
    offsets = diamond_offsets(r)
    kernel = np.zeros((2 * r + 1, 2 * r + 1), np.uint8)
    kernel[offsets[:, 0] + r, offsets[:, 1] + r] = 1
    return offsets, kernel


@lru_cache(maxsize=64)
def _ring(semi_col: float, semi_row: float) -> np.ndarray:
    """Integer offsets (n, 2) (row, col) on the ellipse of these semi-axes, deduplicated."""
    n = max(16, math.ceil(2.0 * math.pi * max(semi_col, semi_row)))
    ang = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    pts = np.stack([np.round(semi_row * np.sin(ang)), np.round(semi_col * np.cos(ang))], axis=1)
    return np.unique(pts.astype(np.int64), axis=0)


def _bright_box(
    gray: np.ndarray, floor: int, r_min: int, r_max: int
) -> tuple[int, int, np.ndarray] | None:
    """The binary image (1 where gray >= floor) cropped to a box that holds every diamond
    of radius r_min..r_max lying wholly in it, with the box's (row, col) origin; None if no
    such diamond can exist.

    A diamond of radius r spans 2 r + 1 rows, so it meets one of the rows sampled every
    2 r_min + 1; rows are kept within 2 r_max of a sampled row with a bright pixel, and the
    columns between the first and the last bright one of those rows. Exact, and it reads a
    fraction of the frame.
    """
    if floor > 255:
        return None
    stride = 2 * r_min + 1
    hits = np.flatnonzero(gray[::stride].max(axis=1) >= floor) * stride
    if hits.size == 0:
        return None
    row0 = max(int(hits[0]) - 2 * r_max, 0)
    band = gray[row0 : int(hits[-1]) + 2 * r_max + 1]
    cols = np.flatnonzero(band.max(axis=0) >= floor)
    _, bright = cv2.threshold(band[:, cols[0] : cols[-1] + 1], floor - 1, 1, cv2.THRESH_BINARY)
    return row0, int(cols[0]), bright


def _eroded(box: tuple[int, int, np.ndarray] | None, r: int) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols), row-major, of the pixels whose whole diamond lies in the bright box."""
    none = (np.zeros(0, np.int64), np.zeros(0, np.int64))
    if box is None:
        return none
    y, x, bright = box
    offsets, kernel = _diamond(r)
    h, w = bright.shape
    if h < 2 * r + 1 or w < 2 * r + 1 or cv2.countNonZero(bright) < len(offsets):
        return none
    eroded = cv2.erode(bright, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=0)
    pts = cv2.findNonZero(eroded)
    if pts is None:
        return none
    pts = pts.reshape(-1, 2).astype(np.int64)
    return pts[:, 1] + y, pts[:, 0] + x


@njit(cache=True)
def _scores(
    gray, rows, cols, table, offsets, ring, ring_max, max_bright_fraction, use_ring
):  # pragma: no cover - compiled
    """log S at (rows[k], cols[k]) (the table summed over `offsets` in order, as the brute
    force does); -inf where the ring test fails: more than max_bright_fraction of the ring
    samples brighter than ring_max, or off the image (where nothing says they are dark)."""
    h, w = gray.shape
    out = np.empty(rows.shape[0])
    for k in range(rows.shape[0]):
        u, v = rows[k], cols[k]
        if use_ring:
            bright = 0
            for m in range(ring.shape[0]):
                a, b = u + ring[m, 0], v + ring[m, 1]
                if not (0 <= a < h and 0 <= b < w) or gray[a, b] > ring_max:
                    bright += 1
            if bright > max_bright_fraction * ring.shape[0]:
                out[k] = -np.inf
                continue
        s = 0.0
        for m in range(offsets.shape[0]):
            s += table[gray[u + offsets[m, 0], v + offsets[m, 1]]]
        out[k] = s
    return out


@njit(cache=True)
def _weighted_centroid(gray, row, col, semi_row, semi_col, low, high):  # pragma: no cover
    """Sum of the weights clip((P - low) / (high - low), 0, 1) over the ellipse of these
    semi-axes around (row, col), and the weighted mean (row, col)."""
    h, w = gray.shape
    r0 = max(math.floor(row - semi_row), 0)
    r1 = min(math.ceil(row + semi_row), h - 1)
    c0 = max(math.floor(col - semi_col), 0)
    c1 = min(math.ceil(col + semi_col), w - 1)
    total = 0.0
    sr = 0.0
    sc = 0.0
    for i in range(r0, r1 + 1):
        di = (i - row) / semi_row
        for j in range(c0, c1 + 1):
            dj = (j - col) / semi_col
            if di * di + dj * dj > 1.0:
                continue
            wt = (gray[i, j] - low) / (high - low)
            if wt <= 0.0:
                continue
            if wt > 1.0:
                wt = 1.0
            total += wt
            sr += wt * i
            sc += wt * j
    if total == 0.0:
        return 0.0, row, col
    return total, sr / total, sc / total


@njit(cache=True)
def _color_similarity(image, ref, out):  # pragma: no cover - compiled
    """out = 255 - min(255, |RGB - ref|) per pixel (uint8)."""
    h, w, _ = image.shape
    for i in range(h):
        for j in range(w):
            d0 = image[i, j, 0] - ref[0]
            d1 = image[i, j, 1] - ref[1]
            d2 = image[i, j, 2] - ref[2]
            d = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            out[i, j] = np.uint8(255.0 - min(255.0, d) + 0.5) if d < 255.0 else np.uint8(0)


def candidate_log_scores(
    image, r: int, mu: float, sigma: float, min_log_score: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every pixel with log S >= min_log_score (eq. 61), found by threshold and erosion.

    Parameters
    ----------
    image : (rows, cols) uint8
    r : diamond radius of eq. 62 [px], >= 1
    mu, sigma : [gray] eq. 61; sigma > 0
    min_log_score : threshold, <= 0 (-inf: every pixel whose diamond fits in the image)

    Returns
    -------
    rows, cols : (n,) int64, row-major order; scores : (n,) float64, exactly the brute
    force's values there.
    """
    img = gray_image("image", image)
    table = log_cdf_table(mu, sigma)
    offsets, _ = _diamond(r)
    rows, cols = _eroded(_bright_box(img, gray_floor(table, min_log_score), r, r), r)
    scores = _scores(img, rows, cols, table, offsets, np.zeros((0, 2), np.int64), 0.0, 1.0, False)
    keep = scores >= min_log_score
    return rows[keep], cols[keep], scores[keep]


# ------------------------------------------------------------------------------- detector


class DiskDetector:
    """Finds the lid in a frame of `camera` (eqs. 61-62 with ring test and sub-pixel centre).

    Parameters
    ----------
    params : DetectorParams
    camera : CameraModel or CameraParams of the frames (their size and render scale).

    Notes
    -----
    r (eq. 62), when `params.radius` is None: from the expected projected lid radius a
    [full-res px along columns] (the pipeline passes it from the predicted range, see
    `CameraModel.projected_radius_px`; by default the nominal range), the lid's semi-axes in
    rendered pixels are a_c = a / scale along columns and a_r = a_c / row_factor along rows,
    and r = max(1, floor(min(a_c, a_r) - radius_margin)): the largest diamond whose tips
    stay radius_margin inside the rim. A lid at the predicted range then always contains the
    diamond, the centres where it fits form a small plateau (about 2 px across the short
    axis), and bright blobs narrower than 2 r + 1 px cannot pass. With the paper's aspect the
    lid is 1.33 times wider in columns, so the plateau is ~2 (a_c - a_r) + 2 px long there.
    The sub-pixel centre does not depend on where on the plateau the peak falls.

    The line: it ends at the lid's centre, so unless the camera is exactly above it, a dark
    stroke runs from the centre across the rim, and no diamond of r ~ a avoids it (one dark
    pixel vetoes eq. 61). With `line_fallback` the search is repeated with
    r' = max(1, floor((min(a_c, a_r) - radius_margin - 1) / 2)) (`fallback_radius`), which
    fits in the half of the lid beside the stroke; the area test (blob >= min_area_fraction
    of the expected ellipse) then keeps glints out, which r' alone would let pass.

    The frame's edges: ring samples off the image count as bright, and the isolation ellipse
    (semi-axes 2 a + 2) must lie in the image, so a lid is found only when its centre is at
    least 2 a_c + 2 px from the left and right edges and 2 a_r + 2 px from the top and bottom
    (~25 and ~19 px at 14 m): a bright object cut by the edge (a road marking running out of
    the frame) looks like a small isolated blob otherwise.

    Sub-pixel centre: the mean position of the pixels around the peak weighted by
    clip((P - ring_max) / (mu - ring_max), 0, 1): 0 on the dark surroundings, 1 on the lid,
    increasing with the coverage of the rim pixels, so the weights are symmetric about the
    lid's centre. First over an ellipse large enough for the whole lid from any plateau
    pixel (semi-axes 2 a - r + 2), then twice over the ellipse of semi-axes a + 2 around the
    previous centre (which keeps out nearby bright clutter). The total weight is the blob's
    area in rendered pixels, which gives `Detection.radius_px` and the area test.
    """

    def __init__(
        self, params: DetectorParams | None = None, camera: CameraModel | CameraParams | None = None
    ) -> None:
        self.params = DetectorParams() if params is None else params
        if camera is None or isinstance(camera, CameraParams):
            camera = CameraModel(camera)
        if not isinstance(camera, CameraModel):
            raise ValueError(f"camera: must be a CameraModel or CameraParams, got {camera!r}")
        self.camera = camera
        p = self.params
        self.table = log_cdf_table(p.mu, p.sigma)
        self.floor = gray_floor(self.table, p.min_log_score)  # t*
        self._default_radius_px = camera.projected_radius_px(p.lid_radius, p.nominal_range)
        self._ref = None if p.color is None else np.array(p.color, dtype=np.float64)

    def semi_axes(self, expected_radius_px: float | None = None) -> tuple[float, float]:
        """The lid's expected semi-axes in rendered pixels (along columns, along rows)."""
        a = self._default_radius_px if expected_radius_px is None else expected_radius_px
        positive("expected_radius_px", a, "[px]")
        a_c = a / self.camera.params.scale
        return a_c, a_c / self.camera.row_factor

    def radius_for(self, expected_radius_px: float | None = None) -> int:
        """r of eq. 62 [rendered px] for a lid of this projected radius [full-res px]."""
        if self.params.radius is not None:
            return int(self.params.radius)
        a_c, a_r = self.semi_axes(expected_radius_px)
        return max(1, math.floor(min(a_c, a_r) - self.params.radius_margin))

    def fallback_radius(self, expected_radius_px: float | None = None) -> int:
        """r' [rendered px] of the second search (`line_fallback`): max(1, radius // 2) for a
        fixed radius, else max(1, floor((min(a_c, a_r) - radius_margin - 1) / 2)), the
        largest diamond that fits between the rim (radius_margin inside it) and a line 1 px
        wide through the lid's centre."""
        if self.params.radius is not None:
            return max(1, int(self.params.radius) // 2)
        a_c, a_r = self.semi_axes(expected_radius_px)
        return max(1, math.floor((min(a_c, a_r) - self.params.radius_margin - 1.0) / 2.0))

    def _gray(self, image) -> np.ndarray:
        shape = self.camera.image_shape
        if self._ref is None:
            return gray_image("image", image, shape)
        if (
            not isinstance(image, np.ndarray)
            or image.dtype != np.uint8
            or image.shape != (*shape, 3)
        ):
            got = f"{image.dtype} {image.shape}" if isinstance(image, np.ndarray) else image
            raise ValueError(f"image: must be a uint8 RGB array of shape {(*shape, 3)}, got {got}")
        out = np.empty(shape, np.uint8)
        _color_similarity(image, self._ref, out)
        return out

    def detect(
        self, image, predicted_pixel=None, expected_radius_px: float | None = None
    ) -> Detection | None:
        """The lid in one frame, or None.

        Parameters
        ----------
        image : (rows, cols) uint8 gray frame of the camera (rows, cols = camera.image_shape),
            or (rows, cols, 3) uint8 RGB when params.color is set.
        predicted_pixel : (2,) [full-res px] predicted (px, py) of the lid, or None. The search
            is then gated to the window of half-size params.window around it (candidate
            centres within it), and falls back to the whole frame when nothing passes there.
        expected_radius_px : [full-res px along columns] predicted projected lid radius
            (`CameraModel.projected_radius_px`), or None for the nominal range.

        Returns
        -------
        Detection or None (no pixel passes the threshold, the ring and the area tests).

        Notes
        -----
        The searches, in order until one finds the lid: the window with r, the window with
        r' (`fallback_radius`, if `line_fallback`), the frame with r, the frame with r'.
        """
        gray = self._gray(image)
        a_c, a_r = self.semi_axes(expected_radius_px)
        r = self.radius_for(expected_radius_px)
        radii = [r]
        if self.params.line_fallback and self.fallback_radius(expected_radius_px) < r:
            radii.append(self.fallback_radius(expected_radius_px))
        windows: list[tuple[float, float, int] | None] = [None]
        if predicted_pixel is not None:
            pred = np.asarray(predicted_pixel, dtype=np.float64)
            if pred.shape != (2,) or not np.all(np.isfinite(pred)):
                raise ValueError(f"predicted_pixel: must be 2 finite numbers [px], got {pred}")
            row, col = self.camera.offset_to_index(pred[0], pred[1])
            half = math.ceil(self.params.window / self.camera.params.scale)
            windows.insert(0, (float(row), float(col), half))
        ring = _ring(a_c + self.params.ring_margin, a_r + self.params.ring_margin)
        for window in windows:
            region = self._region(gray, window, r)
            if region is None:
                continue
            box = _bright_box(region[0], self.floor, min(radii), max(radii))
            if box is None:
                continue
            box = (box[0] + region[1], box[1] + region[2], box[2])
            for rr in radii:
                found = self._search(gray, box, rr, ring, a_c, a_r, region[3])
                if found is not None:
                    return found
        return None

    @staticmethod
    def _region(gray, window, r):
        """(sub-image, row0, col0, centre limits (lo_r, hi_r, lo_c, hi_c) or None) to search:
        the window (row, col, half-size) padded by r, or the whole frame; None if empty."""
        if window is None:
            return gray, 0, 0, None
        h, w = gray.shape
        row, col, half = window
        lo_r, hi_r = max(math.floor(row - half), 0), min(math.ceil(row + half), h - 1)
        lo_c, hi_c = max(math.floor(col - half), 0), min(math.ceil(col + half), w - 1)
        if lo_r > hi_r or lo_c > hi_c:
            return None
        row0, col0 = max(lo_r - r, 0), max(lo_c - r, 0)
        sub = gray[row0 : min(hi_r + r + 1, h), col0 : min(hi_c + r + 1, w)]
        return sub, row0, col0, (lo_r, hi_r, lo_c, hi_c)

    def _search(self, gray, box, r, ring, a_c, a_r, limits) -> Detection | None:
        """The best blob passing threshold, ring, area and isolation tests, with centres in
        `limits` (the window) or anywhere."""
        rows, cols = _eroded(box, r)
        if limits is not None:
            lo_r, hi_r, lo_c, hi_c = limits
            inside = (rows >= lo_r) & (rows <= hi_r) & (cols >= lo_c) & (cols <= hi_c)
            rows, cols = rows[inside], cols[inside]
        if rows.size == 0:
            return None
        p = self.params
        offsets, _ = _diamond(r)
        scores = _scores(
            gray, rows, cols, self.table, offsets, ring, p.ring_max,
            p.ring_max_bright_fraction, True,
        )  # fmt: skip
        min_area = p.min_area_fraction * math.pi * a_c * a_r
        for _ in range(p.max_blobs):
            best = int(np.argmax(scores))  # ties: the first in row-major order
            if not scores[best] >= p.min_log_score:
                return None
            total, outer, cr, cc = self._centroid(gray, rows[best], cols[best], r, a_c, a_r)
            isolated = math.isinf(p.max_outer_fraction) or (
                outer <= p.max_outer_fraction * total
                and 2.0 * a_r + 2.0 <= min(cr, gray.shape[0] - 1 - cr)
                and 2.0 * a_c + 2.0 <= min(cc, gray.shape[1] - 1 - cc)
            )  # the isolation ellipse must be in view: off the frame nothing says it is dark
            if total >= min_area and isolated:
                px, py = self.camera.index_to_offset(cr, cc)
                s = self.camera.params.scale
                radius = s * math.sqrt(total * self.camera.row_factor / math.pi)
                return Detection(
                    float(px), float(py), float(scores[best]), radius, limits is not None, r
                )
            # too small (a glint) or not isolated (a line): drop this blob, try the next one
            near = ((rows - cr) / (2.0 * a_r + 1.0)) ** 2 + ((cols - cc) / (2.0 * a_c + 1.0)) ** 2
            scores[near <= 1.0] = -np.inf
            scores[best] = -np.inf
        return None

    def _centroid(self, gray, row, col, r, a_c, a_r) -> tuple[float, float, float, float]:
        """Coverage-weighted centroid of the blob at (row, col): its weight [rendered px^2]
        within the lid's ellipse, the weight outside it up to twice the size, row, col."""
        low, high = self.params.ring_max, self.params.mu
        total, cr, cc = _weighted_centroid(
            gray, float(row), float(col), 2.0 * a_r - r + 2.0, 2.0 * a_c - r + 2.0, low, high
        )
        for _ in range(2):
            total, cr, cc = _weighted_centroid(gray, cr, cc, a_r + 2.0, a_c + 2.0, low, high)
        big = _weighted_centroid(gray, cr, cc, 2.0 * a_r + 2.0, 2.0 * a_c + 2.0, low, high)[0]
        return total, big - total, cr, cc


__all__ = [
    "Detection",
    "DetectorParams",
    "DiskDetector",
    "candidate_log_scores",
    "diamond_offsets",
    "gray_floor",
    "log_cdf_table",
]
