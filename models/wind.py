"""Wind: a constant mean plus seeded Dryden-type gusts (pure numpy).

Each gust component is a first-order Gauss-Markov process (the Dryden longitudinal
spectrum shape, ``Phi(w) ~ 1 / (1 + (L w / V)^2)``), applied to all three axes with their
own intensity ``sigma`` [m/s] and length scale ``L`` [m]; the correlation time is
``L / V`` with ``V`` the mean wind speed (frozen turbulence blown past a hovering
vehicle, floored at ``min_airspeed``). The discrete recursion is exact for a
first-order process: ``g[k] = a g[k-1] + sigma sqrt(1 - a^2) n[k]``, ``a = exp(-dt / T)``,
started from the stationary distribution, so the gust variance is ``sigma^2`` at any
time step. Every vehicle gets an independent gust history.

Randomness comes only from the ``numpy.random.Generator`` passed in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

_FT = 0.3048  # metres per foot (MIL-F-8785C formulas are in feet)


@dataclass(frozen=True)
class WindModel:
    """Wind model parameters."""

    #: Constant wind velocity, world ENU [m/s].
    mean: tuple[float, float, float] = (0.0, 0.0, 0.0)
    #: Gust standard deviation along x, y, z [m/s] (0 disables gusts on that axis).
    sigma: tuple[float, float, float] = (0.0, 0.0, 0.0)
    #: Turbulence length scales along x, y, z [m].
    length_scale: tuple[float, float, float] = (200.0, 200.0, 50.0)
    #: Floor on the speed used for the correlation time ``L / V`` [m/s].
    min_airspeed: float = 1.0

    def __post_init__(self) -> None:
        if len(self.mean) != 3 or len(self.sigma) != 3 or len(self.length_scale) != 3:
            raise ValueError("WindModel.mean, sigma and length_scale need 3 components")
        if min(self.sigma) < 0.0:
            raise ValueError("WindModel.sigma must be >= 0")
        if min(self.length_scale) <= 0.0 or self.min_airspeed <= 0.0:
            raise ValueError("WindModel.length_scale and min_airspeed must be > 0")

    @property
    def is_calm(self) -> bool:
        """True when the wind is identically zero."""
        return not any(self.mean) and not any(self.sigma)

    @property
    def correlation_time(self) -> NDArray[np.float64]:
        """Gust correlation times ``L / V`` per axis [s], shape (3,)."""
        speed = max(math.hypot(*self.mean), self.min_airspeed)
        return np.asarray(self.length_scale, dtype=float) / speed


def dryden_low_altitude(
    altitude: float,
    mean: tuple[float, float, float] = (4.0, 0.0, 0.0),
    wind_20ft: float = 7.7,
) -> WindModel:
    """Low-altitude Dryden intensities and length scales (MIL-F-8785C, MIL-HDBK-1797).

    Parameters
    ----------
    altitude : float
        Height above ground [m] (clipped to 10-300 m, the low-altitude band).
    mean : tuple of 3 floats
        Mean wind [m/s].
    wind_20ft : float
        Wind speed at 20 ft [m/s]; 7.7 m/s (15 kt) is "light" turbulence.

    Returns
    -------
    WindModel
        ``sigma_w = 0.1 W20``, ``sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4``,
        ``L_w = h``, ``L_u = L_v = h / (0.177 + 0.000823 h)^1.2`` (h in feet).
    """
    h_ft = min(max(altitude, 10.0), 300.0) / _FT
    k = 0.177 + 0.000823 * h_ft
    sigma_w = 0.1 * wind_20ft
    sigma_uv = sigma_w / k**0.4
    l_uv = h_ft / k**1.2 * _FT
    l_w = h_ft * _FT
    return WindModel(
        mean=mean, sigma=(sigma_uv, sigma_uv, sigma_w), length_scale=(l_uv, l_uv, l_w)
    )


#: The default gusty wind of ``uavsim tune`` (light turbulence at 100 m, 4 m/s mean).
DEFAULT_WIND = dryden_low_altitude(100.0)


class WindField:
    """Stateful wind sampler for ``n`` vehicles.

    Parameters
    ----------
    model : WindModel
        Wind parameters.
    n_vehicles : int
        Number of independent gust histories.
    dt : float
        Sample interval [s] (the physics step).
    rng : numpy.random.Generator
        Source of randomness (seed it for reproducible runs).
    """

    def __init__(
        self, model: WindModel, n_vehicles: int, dt: float, rng: np.random.Generator
    ) -> None:
        if n_vehicles < 1:
            raise ValueError("n_vehicles must be >= 1")
        if dt <= 0.0:
            raise ValueError("dt must be > 0")
        self.model = model
        self.n = n_vehicles
        self.dt = dt
        self._rng = rng
        self._sigma = np.asarray(model.sigma, dtype=float)
        self._a = np.exp(-dt / model.correlation_time)
        # Stationary start: gusts already developed at t = 0.
        self._gust = rng.standard_normal((n_vehicles, 3)) * self._sigma
        # Block length keeps a**-k well inside float range in next_block.
        self._max_block = max(1, int(20.0 * float(model.correlation_time.min()) / dt))

    def next_block(self, n_steps: int) -> NDArray[np.float64]:
        """Wind velocities for the next ``n_steps`` samples.

        Returns
        -------
        numpy.ndarray, shape (n_steps, n_vehicles, 3)
            Mean plus gusts, world frame [m/s].
        """
        out = np.empty((n_steps, self.n, 3))
        done = 0
        while done < n_steps:
            k = min(self._max_block, n_steps - done)
            out[done : done + k] = self._ar1_block(k)
            done += k
        out += np.asarray(self.model.mean, dtype=float)
        return out

    def _ar1_block(self, k: int) -> NDArray[np.float64]:
        # Closed form of the AR(1) recursion over k steps, vectorised:
        # g[i] = a^i (g0 + sum_{j<=i} a^-j b n[j]).
        a = self._a
        b = self._sigma * np.sqrt(1.0 - a**2)
        noise = self._rng.standard_normal((k, self.n, 3))
        powers = a[None, :] ** np.arange(1, k + 1)[:, None]  # (k, 3)
        acc = np.cumsum(noise * (b / powers)[:, None, :], axis=0)
        gust = powers[:, None, :] * (self._gust[None, :, :] + acc)
        self._gust = gust[-1].copy()
        return gust
