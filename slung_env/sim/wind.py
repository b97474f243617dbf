"""Steady wind plus Dryden turbulence (low-altitude model of MIL-F-8785C / MIL-HDBK-1797).

The wind the vehicle, the line and the bucket feel is

    wind = steady + gust,   steady = speed * (cos(direction), sin(direction), 0)  (NED),

with `direction` the heading the wind blows TO, from north towards east. The steady wind is
uniform in altitude (E: the helicopter stays within ~20-40 m; MIL-F-8785C's logarithmic profile
from W20 is not modelled, so `speed` and the turbulence intensity W20 are set independently).

Turbulence
----------
The gust is the low-altitude Dryden model (docs/parameters.md#wind-and-turbulence, "Dryden
form"). With h the altitude in FEET, clamped to [10 ft, 1000 ft] (the model's range; the
vehicle flies at ~34 m):

    L_w = h,   L_u = L_v = h / (0.177 + 0.000823 h)^1.2,
    sigma_w = 0.1 W20,   sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4,

and the one-sided spectra (integral over omega in [0, inf) = sigma^2, see `dryden_psd`)

    Phi_u(w) = sigma_u^2 (2 L_u / (pi V)) / (1 + (L_u w / V)^2),
    Phi_v(w) = sigma_v^2 (L_v / (pi V)) (1 + 3 (L_v w / V)^2) / (1 + (L_v w / V)^2)^2,

Phi_w like Phi_v with L_w, sigma_w. The components are along the MEAN-WIND axes: u along the
horizontal wind direction, v across it (to the right looking downwind: east for a wind towards
north), w vertical (positive DOWN, like NED z). They are rotated into NED by `direction`.

Each component is a shaping filter driven by white noise, discretized EXACTLY (zero-order hold
on the noise, i.e. matched covariance), so the samples have the Dryden variance and correlation
at any time step: they are the continuous process sampled every dt. With tau = L / V and
theta = dt / tau, the states are scaled to unit stationary covariance (the scaling is free of
tau, so a change of altitude or airspeed between steps keeps the state stationary; the sigma of
the new altitude scales the output):

- u, first order: z_{k+1} = a z_k + sqrt(1 - a^2) n_k, a = exp(-theta) (exact theta, no
  cache), gust_u = sigma_u z; n_k are standard normals.
- v and w, second order, H(s) = sigma sqrt(L / (pi V)) (1 + sqrt(3) L s / V) / (1 + L s / V)^2,
  realized as z' = (1 / tau) [[0, 1], [-1, -2]] z + noise of intensity diag(0, 4 / tau),
  gust = sigma (z_1 / 2 + sqrt(3) / 2 z_2). The state matrix has the double eigenvalue
  -1 / tau, so the transition matrix and the discrete noise covariance have a closed form
  (`second_order_discretization`): Phi = exp(-theta) [[1 + theta, theta], [-theta, 1 - theta]]
  and Qd = 4 int_0^theta exp(-2s) [s, 1 - s]^T [s, 1 - s] ds, whose integrals are regularized
  incomplete gamma functions, evaluated without cancellation at small theta. They are exact
  for every theta (no cache, no rounding) and equal Van Loan's block exponential (`_van_loan`,
  kept as the tests' reference) to round-off. The same compiled coefficients serve
  `DrydenTurbulence` and the batched environment.

V is the airspeed, floored at `AIRSPEED_FLOOR` = 1 m/s: Taylor's frozen-turbulence hypothesis,
which turns the spatial spectra into temporal ones through V, fails as V -> 0, where tau = L / V
would freeze the gust for ever (a calm hover). The floor keeps the correlation time finite
(L_u / 1 m/s ~ 150 s at 30 m) and the filters well conditioned.

The spatial variation of the frozen turbulence along the 14 m line is ignored: one gust vector
acts on the whole vehicle-line-load system (14 m << L_u ~ 150 m; the vertical L_w = h is
~20-35 m, so this is the coarser approximation for w).

Randomness comes only from the `numpy.random.Generator` given (or an int seed). The state and
the random stream advance the same way whatever the intensity, so two runs with the same seed
and different W20 see gusts that differ only by the factor W20 (common random numbers).

Examples
--------
>>> wind = WindField(WindParams(speed=2.0, direction=np.pi / 2, turbulence="light"), 7)
>>> wind.velocity(0.01, 34.0, 2.0).shape
(3,)
>>> wind.sample(1000, 0.01, 34.0, 2.0).shape
(1000, 3)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal, NamedTuple, get_args

import numpy as np
import scipy.linalg
from numba import njit
from numpy.typing import ArrayLike

from slung_env._validation import finite, nonnegative, positive
from slung_env.units import FT

__all__ = [
    "AIRSPEED_FLOOR",
    "ALTITUDE_MAX",
    "ALTITUDE_MIN",
    "KNOT",
    "TURBULENCE_LEVELS",
    "TURBULENCE_W20",
    "DrydenScales",
    "DrydenTurbulence",
    "Turbulence",
    "WindField",
    "WindParams",
    "dryden_psd",
    "dryden_scales",
]

KNOT = 1852.0 / 3600.0  # [m/s] per international knot

Turbulence = Literal["none", "light", "moderate", "severe"]
TURBULENCE_LEVELS: tuple[str, ...] = get_args(Turbulence)

# W20, the wind speed 20 ft above ground that sets the low-altitude intensity [m/s].
TURBULENCE_W20: dict[str, float] = {
    "none": 0.0,  # no turbulence
    "light": 15.0 * KNOT,  # 7.72; F: MathWorks Dryden doc (MIL-F-8785C)
    "moderate": 30.0 * KNOT,  # 15.4; F: as above, Modelica doc "30 kts for medium"
    "severe": 45.0 * KNOT,  # 23.2; R: recalled (docs/parameters.md#wind-and-turbulence)
}

ALTITUDE_MIN = 10.0 * FT  # [m] 3.05; F: low-altitude Dryden model range, MIL-F-8785C
ALTITUDE_MAX = 1000.0 * FT  # [m] 304.8; F: as above (h < 1000 ft)
AIRSPEED_FLOOR = 1.0  # [m/s] E: frozen-turbulence hypothesis fails at V -> 0 (module doc)
_THETA_VAN_LOAN = 0.5  # E: Van Loan's block expm is accurate to ~1e-16 here, not beyond ~5
_SERIES_LIMIT = 1.0  # E: below it the incomplete gamma is summed as a series (no cancellation)
_SERIES_TERMS = 30  # E: x^30 / 30! < 1e-32 for x <= 1
_THETA_MAX = 1000.0  # E: theta is clamped here; exp(-1000) = 0, the filters are memoryless
_CHUNK = 65536  # samples per noise block in `sample` (bounds memory; same random stream)

_DRYDEN_A = 0.177  # F: MIL-F-8785C low-altitude scale-length formula (MathWorks, Modelica docs)
_DRYDEN_B = 0.000823  # [1/ft] F: as above (the radlab-sketch code's 0.00823 is a typo)
_SIGMA_W_PER_W20 = 0.1  # F: sigma_w = 0.1 W20, MIL-F-8785C

_C1 = 0.5  # output weights of the unit second-order state: gust = sigma (C1 z1 + C2 z2)
_C2 = 0.5 * math.sqrt(3.0)
_M2 = np.array([[0.0, 1.0], [-1.0, -2.0]])  # tau * state matrix of the unit 2nd-order filter
_Q2 = np.array([[0.0, 0.0], [0.0, 4.0]])  # tau * noise intensity of the same
_STATE_SIZE = 5  # u, (v1, v2), (w1, w2)


# ----------------------------------------------------------------------------- validation


def _generator(rng: Any) -> np.random.Generator:
    if isinstance(rng, np.random.Generator):
        return rng
    if isinstance(rng, int | np.integer) and not isinstance(rng, bool) and rng >= 0:
        return np.random.default_rng(int(rng))
    raise ValueError(f"rng: must be a numpy.random.Generator or an int seed >= 0, got {rng!r}")


# ----------------------------------------------------------------------------- parameters


@dataclass(frozen=True)
class WindParams:
    """Steady wind and turbulence intensity.

    Attributes
    ----------
    speed : float
        Steady horizontal wind speed [m/s], >= 0.
    direction : float
        Direction the wind blows TO [rad], from north towards east (pi/2: towards east, +y).
    turbulence : {"none", "light", "moderate", "severe"}
        Dryden intensity: W20 = 0, 15, 30, 45 kt.
    w20 : float or None
        Override of W20 [m/s], >= 0 (None: from `turbulence`). Wins over `turbulence`.
    """

    speed: float = 0.0  # [m/s] E: calm; the paper's flight test had 2.3 mph = 1.0 m/s, Sec. 8
    direction: float = 0.0  # [rad] E: towards north; any value (the paper's were "varied")
    turbulence: Turbulence = "none"  # E: none by default; levels F/R in TURBULENCE_W20
    # [m/s] E: None = the level's W20 (docs/parameters.md#wind-and-turbulence)
    w20: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "speed", nonnegative("speed", self.speed, "[m/s]"))
        object.__setattr__(self, "direction", finite("direction", self.direction, "[rad]"))
        if not isinstance(self.turbulence, str) or self.turbulence not in TURBULENCE_LEVELS:
            raise ValueError(
                f"turbulence: must be one of {TURBULENCE_LEVELS}, got {self.turbulence!r}"
            )
        if self.w20 is not None:
            object.__setattr__(self, "w20", nonnegative("w20", self.w20, "[m/s]"))

    @property
    def w20_effective(self) -> float:
        """W20 in use [m/s]: `w20` if given, else the `turbulence` level's."""
        return TURBULENCE_W20[self.turbulence] if self.w20 is None else float(self.w20)

    @property
    def steady_velocity(self) -> np.ndarray:
        """Steady wind, (3,) NED [m/s]: speed * (cos direction, sin direction, 0)."""
        return np.array(
            [self.speed * math.cos(self.direction), self.speed * math.sin(self.direction), 0.0]
        )


class DrydenScales(NamedTuple):
    """Dryden intensities [m/s] and scale lengths [m] at one altitude, SI."""

    sigma_u: float
    sigma_v: float
    sigma_w: float
    length_u: float
    length_v: float
    length_w: float


@njit(cache=True)
def _scale_values(altitude, w20):
    """(sigma_u, sigma_v, sigma_w [m/s], L_u, L_v, L_w [m]) at altitude [m] for W20 [m/s]."""
    h = min(max(altitude, ALTITUDE_MIN), ALTITUDE_MAX) / FT  # [ft]
    base = _DRYDEN_A + _DRYDEN_B * h
    sigma_w = _SIGMA_W_PER_W20 * w20
    sigma_uv = sigma_w / base**0.4
    length_uv = h / base**1.2 * FT
    return sigma_uv, sigma_uv, sigma_w, length_uv, length_uv, h * FT


def _scales(altitude: float, w20: float) -> DrydenScales:
    """`dryden_scales` without validation."""
    return DrydenScales(*_scale_values(float(altitude), float(w20)))


def dryden_scales(altitude: float, w20: float) -> DrydenScales:
    """Low-altitude Dryden intensities and scale lengths.

    Parameters
    ----------
    altitude : float
        Height above ground h = -z [m], > 0; clamped to [10 ft, 1000 ft] = [3.05, 304.8] m.
    w20 : float
        Wind speed at 20 ft [m/s], >= 0 (see `TURBULENCE_W20`).

    Returns
    -------
    DrydenScales
        sigma_u = sigma_v, sigma_w [m/s]; L_u = L_v, L_w [m].

    Examples
    --------
    >>> s = dryden_scales(30.0, 15 * KNOT)
    >>> round(s.length_u), round(s.sigma_u / s.sigma_w, 2)
    (152, 1.72)
    """
    return _scales(positive("altitude", altitude, "[m]"), nonnegative("w20", w20, "[m/s]"))


def dryden_psd(
    component: Literal["u", "v", "w"],
    omega: ArrayLike,
    altitude: float,
    airspeed: float,
    w20: float,
) -> np.ndarray:
    """One-sided Dryden power spectral density of one gust component.

    Parameters
    ----------
    component : {"u", "v", "w"}
        Along-wind, cross-wind or vertical component.
    omega : array_like
        Angular frequencies [rad/s], any shape, finite and >= 0.
    altitude : float
        h [m], > 0 (clamped as in `dryden_scales`).
    airspeed : float
        V [m/s], >= 0 (floored at `AIRSPEED_FLOOR`, as in the generator).
    w20 : float
        [m/s], >= 0.

    Returns
    -------
    numpy.ndarray
        Phi(omega), shape of `omega`, [(m/s)^2 / (rad/s)], with integral over [0, inf) equal to
        sigma^2. A one-sided PSD per Hz (as `scipy.signal.welch` returns) is 2 pi Phi(2 pi f).
    """
    if component not in ("u", "v", "w"):
        raise ValueError(f"component: must be 'u', 'v' or 'w', got {component!r}")
    w = np.asarray(omega, dtype=np.float64)
    if not np.all(np.isfinite(w) & (w >= 0.0)):
        raise ValueError("omega: must be finite numbers >= 0 [rad/s]")
    s = dryden_scales(altitude, w20)
    v = max(nonnegative("airspeed", airspeed, "[m/s]"), AIRSPEED_FLOOR)
    sigma, length = {
        "u": (s.sigma_u, s.length_u),
        "v": (s.sigma_v, s.length_v),
        "w": (s.sigma_w, s.length_w),
    }[component]
    x2 = (length * w / v) ** 2
    if component == "u":
        return sigma**2 * 2.0 * length / (math.pi * v) / (1.0 + x2)
    return sigma**2 * length / (math.pi * v) * (1.0 + 3.0 * x2) / (1.0 + x2) ** 2


# ----------------------------------------------------------------------------- discretization


def _van_loan(theta: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretization of the unit second-order Dryden filter over theta = dt / tau.

    Returns the transition matrix Phi = expm(theta M) (2, 2) and the discrete noise covariance
    Qd = int_0^theta expm(s M) Q expm(s M)^T ds (2, 2). Van Loan's 4 x 4 block exponential
    is evaluated over theta / 2^k <= `_THETA_VAN_LOAN` (the block holds expm(+theta M^T)-like
    growth that ruins accuracy beyond theta ~ 5), then doubled k times exactly:
    Phi(2h) = Phi(h)^2, Qd(2h) = Phi(h) Qd(h) Phi(h)^T + Qd(h).
    """
    k = max(0, math.ceil(math.log2(theta / _THETA_VAN_LOAN))) if theta > _THETA_VAN_LOAN else 0
    h = theta / 2.0**k
    block = np.zeros((4, 4))
    block[:2, :2] = -_M2 * h
    block[:2, 2:] = _Q2 * h
    block[2:, 2:] = _M2.T * h
    f = scipy.linalg.expm(block)
    phi = f[2:, 2:].T
    qd = phi @ f[:2, 2:]
    for _ in range(k):
        qd = phi @ qd @ phi.T + qd
        phi = phi @ phi
    return phi, 0.5 * (qd + qd.T)


@njit(cache=True)
def _gamma_tail(m, x):
    """P(m, x) = 1 - exp(-x) sum_{k<m} x^k / k!, the regularized lower incomplete gamma."""
    if x <= _SERIES_LIMIT:  # exp(-x) sum_{k>=m} x^k / k!: no cancellation at small x
        term = 1.0
        for k in range(1, m + 1):
            term *= x / k
        total = 0.0
        for k in range(m + 1, m + _SERIES_TERMS):
            total += term
            term *= x / k
        return math.exp(-x) * total
    partial, term = 0.0, 1.0
    for k in range(m):
        partial += term
        term *= x / (k + 1)
    return 1.0 - math.exp(-x) * partial


@njit(cache=True)
def second_order_discretization(theta, phi, lower):
    """Exact discretization of the unit second-order Dryden filter over theta = dt / tau.

    Writes the transition matrix phi (2, 2) = expm(theta M) and the lower Cholesky factor
    lower (2, 2) of the discrete noise covariance Qd (module docstring); theta >= 0 is clamped
    to `_THETA_MAX`.
    """
    th = min(theta, _THETA_MAX)
    e = math.exp(-th)
    phi[0, 0], phi[0, 1] = e * (1.0 + th), e * th
    phi[1, 0], phi[1, 1] = -e * th, e * (1.0 - th)
    x = 2.0 * th
    e0 = 0.5 * _gamma_tail(1, x)  # int_0^theta exp(-2s) ds
    e1 = 0.25 * _gamma_tail(2, x)  # int s exp(-2s) ds
    e2 = 0.25 * _gamma_tail(3, x)  # int s^2 exp(-2s) ds
    q11, q12, q22 = 4.0 * e2, 4.0 * (e1 - e2), 4.0 * (e0 - 2.0 * e1 + e2)
    l11 = math.sqrt(q11)
    l21 = q12 / l11 if l11 > 0.0 else 0.0
    lower[0, 0], lower[0, 1] = l11, 0.0
    lower[1, 0], lower[1, 1] = l21, math.sqrt(max(q22 - l21 * l21, 0.0))


@njit(cache=True)
def gust_coefficients(dt, altitude, airspeed, w20):
    """The filter coefficients of one step: (a_u, b_u, phi_v, low_v, phi_w, low_w, sigma).

    dt [s] > 0, altitude [m] > 0, airspeed [m/s] (floored at AIRSPEED_FLOOR), w20 [m/s].
    """
    v = max(airspeed, AIRSPEED_FLOOR)
    s_u, s_v, s_w, l_u, l_v, l_w = _scale_values(altitude, w20)
    a_u = math.exp(-v * dt / l_u)
    b_u = math.sqrt(-math.expm1(-2.0 * v * dt / l_u))  # sqrt(1 - a_u^2)
    phi_v, low_v = np.empty((2, 2)), np.empty((2, 2))
    phi_w, low_w = np.empty((2, 2)), np.empty((2, 2))
    second_order_discretization(v * dt / l_v, phi_v, low_v)
    second_order_discretization(v * dt / l_w, phi_w, low_w)
    return a_u, b_u, phi_v, low_v, phi_w, low_w, np.array([s_u, s_v, s_w])


@njit(cache=True)
def _filter(z, a_u, b_u, phi_v, low_v, phi_w, low_w, sigma, cos_d, sin_d, noise, out):
    """Advance the unit state z (5,) over the rows of noise (n, 5); write NED gusts out (n, 3).

    sigma: (3,) [m/s] sigma_u, sigma_v, sigma_w; cos_d, sin_d: of the wind direction.
    """
    z0, z1, z2, z3, z4 = z[0], z[1], z[2], z[3], z[4]
    for k in range(noise.shape[0]):
        n0, n1, n2, n3, n4 = noise[k, 0], noise[k, 1], noise[k, 2], noise[k, 3], noise[k, 4]
        z0 = a_u * z0 + b_u * n0
        y1 = phi_v[0, 0] * z1 + phi_v[0, 1] * z2 + low_v[0, 0] * n1 + low_v[0, 1] * n2
        y2 = phi_v[1, 0] * z1 + phi_v[1, 1] * z2 + low_v[1, 0] * n1 + low_v[1, 1] * n2
        z1, z2 = y1, y2
        y3 = phi_w[0, 0] * z3 + phi_w[0, 1] * z4 + low_w[0, 0] * n3 + low_w[0, 1] * n4
        y4 = phi_w[1, 0] * z3 + phi_w[1, 1] * z4 + low_w[1, 0] * n3 + low_w[1, 1] * n4
        z3, z4 = y3, y4
        gu = sigma[0] * z0
        gv = sigma[1] * (_C1 * z1 + _C2 * z2)
        out[k, 0] = cos_d * gu - sin_d * gv
        out[k, 1] = sin_d * gu + cos_d * gv
        out[k, 2] = sigma[2] * (_C1 * z3 + _C2 * z4)
    z[0], z[1], z[2], z[3], z[4] = z0, z1, z2, z3, z4


# ----------------------------------------------------------------------------- generators


class DrydenTurbulence:
    """Discrete-time Dryden gust generator, exact at any time step.

    Parameters
    ----------
    params : WindParams
        Intensity (W20) and the mean-wind direction that orients the u, v axes.
    rng : numpy.random.Generator or int
        The only source of randomness (an int is a seed for `numpy.random.default_rng`).

    Notes
    -----
    The state starts from a draw of the stationary distribution. Every call of `step` or
    `sample` takes 5 standard normals per sample from `rng`, in order, so `sample(n, ...)`
    gives bit for bit what n calls of `step` with the same arguments give.
    """

    def __init__(self, params: WindParams, rng: np.random.Generator | int) -> None:
        if not isinstance(params, WindParams):
            raise ValueError(f"params: must be a WindParams, got {type(params).__name__}")
        self._params = params
        self._w20 = params.w20_effective
        self._cos = math.cos(params.direction)
        self._sin = math.sin(params.direction)
        self._rng = _generator(rng)
        self._z = np.empty(_STATE_SIZE)
        self.reset()

    @property
    def params(self) -> WindParams:
        """The parameters."""
        return self._params

    @property
    def state(self) -> np.ndarray:
        """Copy of the unit-covariance filter state (5,) [-]: u, v1, v2, w1, w2."""
        return self._z.copy()

    def reset(self, rng: np.random.Generator | int | None = None) -> None:
        """Restart from a draw of the stationary distribution (not from zero).

        Parameters
        ----------
        rng : numpy.random.Generator or int, optional
            New random source; None keeps the current one.
        """
        if rng is not None:
            self._rng = _generator(rng)
        self._z[:] = self._rng.standard_normal(_STATE_SIZE)

    def scales(self, altitude: float) -> DrydenScales:
        """Dryden intensities and scale lengths at `altitude` [m] (see `dryden_scales`)."""
        return dryden_scales(altitude, self._w20)

    def _coefficients(self, dt: Any, altitude: Any, airspeed: Any) -> tuple:
        dt = positive("dt", dt, "[s]")
        altitude = positive("altitude", altitude, "[m]")
        airspeed = nonnegative("airspeed", airspeed, "[m/s]")
        return (*gust_coefficients(dt, altitude, airspeed, self._w20), self._cos, self._sin)

    def step(self, dt: float, altitude: float, airspeed: float) -> np.ndarray:
        """Advance one sample.

        Parameters
        ----------
        dt : float
            Time step [s], > 0.
        altitude : float
            h = -z [m], > 0 (clamped to [10 ft, 1000 ft] inside the model).
        airspeed : float
            V [m/s], >= 0 (floored at `AIRSPEED_FLOOR`); e.g. |v_vehicle - wind|.

        Returns
        -------
        numpy.ndarray
            Gust velocity at the end of the step, (3,) NED [m/s].
        """
        coefficients = self._coefficients(dt, altitude, airspeed)
        out = np.empty((1, 3))
        _filter(self._z, *coefficients, self._rng.standard_normal((1, _STATE_SIZE)), out)
        return out[0]

    def sample(self, n: int, dt: float, altitude: float, airspeed: float) -> np.ndarray:
        """Draw n successive samples in one compiled pass (constant dt, altitude, airspeed).

        Parameters
        ----------
        n : int
            Number of samples, >= 1.
        dt, altitude, airspeed : float
            As in `step`.

        Returns
        -------
        numpy.ndarray
            Gust velocities (n, 3) NED [m/s], row k at time (k + 1) dt after the current one.
        """
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise ValueError(f"n: must be an integer >= 1, got {n!r}")
        coefficients = self._coefficients(dt, altitude, airspeed)
        out = np.empty((int(n), 3))
        for start in range(0, int(n), _CHUNK):
            block = out[start : start + _CHUNK]
            noise = self._rng.standard_normal((block.shape[0], _STATE_SIZE))
            _filter(self._z, *coefficients, noise, block)
        return out


class WindField:
    """Total wind: steady + Dryden gust, one vector for the whole vehicle-line-load system.

    Parameters
    ----------
    params : WindParams
        Steady wind and turbulence.
    rng : numpy.random.Generator or int
        Random source of the turbulence.
    """

    def __init__(self, params: WindParams, rng: np.random.Generator | int) -> None:
        self.turbulence = DrydenTurbulence(params, rng)
        self._steady = params.steady_velocity
        self._steady.setflags(write=False)

    @property
    def params(self) -> WindParams:
        """The parameters."""
        return self.turbulence.params

    @property
    def steady(self) -> np.ndarray:
        """Steady wind (3,) NED [m/s], read-only."""
        return self._steady

    def reset(self, rng: np.random.Generator | int | None = None) -> None:
        """Restart the turbulence from its stationary distribution (see DrydenTurbulence)."""
        self.turbulence.reset(rng)

    def velocity(self, dt: float, altitude: float, airspeed: float) -> np.ndarray:
        """Advance the turbulence by dt and return the total wind (3,) NED [m/s].

        Parameters are as in `DrydenTurbulence.step`.
        """
        return self._steady + self.turbulence.step(dt, altitude, airspeed)

    def sample(self, n: int, dt: float, altitude: float, airspeed: float) -> np.ndarray:
        """n successive total-wind samples (n, 3) NED [m/s] (see `DrydenTurbulence.sample`)."""
        return self._steady + self.turbulence.sample(n, dt, altitude, airspeed)
