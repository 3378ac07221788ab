"""Vehicle dynamics of eq1 (kinematic unicycle with steering) as plain functions of arrays.

A vehicle state is ``[x_m, y_m, theta_rad, v_mps]`` and its input ``xi = [u_mps2, phi_rad]``:

    xdot = f(x) + g(x) xi,  f = [v cos th, v sin th, 0, 0],
    g = [[0, -v sin th], [0, v cos th], [0, v / L_w], [1, 0]].

Example
-------
>>> import numpy as np
>>> f(np.array([0.0, 0.0, 0.0, 10.0]))
array([10.,  0.,  0.,  0.])
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .jit import njit

Array = NDArray[np.float64]

#: Row order of the stacked plant state: the four vehicles.
VEHICLES = ("A", "B", "H", "U")
IX, IY, ITH, IV = 0, 1, 2, 3


def f(x: Array) -> Array:
    """Drift f(x) of eq1 for one vehicle state (or a stack with the state on the last axis)."""
    v, th = x[..., IV], x[..., ITH]
    out = np.zeros_like(x)
    out[..., IX] = v * np.cos(th)
    out[..., IY] = v * np.sin(th)
    return out


def g(x: Array, wheelbase_m: float) -> Array:
    """Input matrix g(x) of eq1, shape ``(..., 4, 2)``."""
    v, th = x[..., IV], x[..., ITH]
    out = np.zeros((*x.shape[:-1], 4, 2), dtype=x.dtype)  # object dtype: interval bounds
    out[..., IX, 1] = -v * np.sin(th)
    out[..., IY, 1] = v * np.cos(th)
    out[..., ITH, 1] = v / wheelbase_m
    out[..., IV, 0] = 1.0
    return out


@njit(inline=True)
def unicycle_rates(v: float, th: float, u: float, phi: float,
                   wheelbase_m: float) -> tuple[float, float, float, float]:
    """eq1's right-hand side for one vehicle: (xdot, ydot, thetadot, vdot).

    The one implementation of eq1 on both kernels (compiled, inlined into the fast kernel's
    right-hand side; :func:`f` and :func:`g` are its matrix form for the CBF terms, which also
    run on interval arrays)."""
    c, s = math.cos(th), math.sin(th)
    return (v * c - v * s * phi, v * s + v * c * phi, v / wheelbase_m * phi, u)
