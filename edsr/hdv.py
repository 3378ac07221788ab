"""The HDV's true behaviour (Section IV): eq1 plus bounded uniform disturbances and a policy.

The CAVs never see this model; they see the HDV's measured state and its derivative. Random
draws come from one ``numpy.random.Generator`` per stream, made from the run's SeedSequence,
and are drawn for the whole horizon up front so that a run is a pure function of its seed.

Example
-------
>>> import numpy as np
>>> from edsr.scenario import Hdv
>>> drv = HdvDriver(Hdv(), n_samples=3, ts_s=0.05, seed=np.random.SeedSequence(0))
>>> drv.inputs(0, np.array([10.0, 4.0, 0.0, 28.0])).shape
(2,)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from .dynamics import unicycle_rates
from .jit import njit
from .scenario import Hdv


class HdvDriver:
    """The HDV's input u_H, phi_H and disturbance eps_1..4, held constant over each sample k."""

    __slots__ = ("_disturbance", "_draws", "_spec", "_ts")

    def __init__(self, spec: Hdv, *, n_samples: int, ts_s: float,
                 seed: np.random.SeedSequence) -> None:
        self._spec = spec
        self._ts = ts_s
        policy_ss, dist_ss = seed.spawn(2)
        pol = np.random.default_rng(policy_ss)
        dist = np.random.default_rng(dist_ss)
        # Unit uniforms scaled to the ranges: a range change keeps the stream. Row k is the
        # literal draw [u_rand, phi_rand] of sample k, which the drivable policy also uses.
        noise = pol.random((n_samples + 1, 2))
        (ulo, uhi), (plo, phi_hi) = spec.u_range, spec.phi_range
        self._draws = np.empty_like(noise)
        self._draws[:, 0] = ulo + (uhi - ulo) * noise[:, 0]
        self._draws[:, 1] = plo + (phi_hi - plo) * noise[:, 1]
        if spec.accel_script:  # drivable: the scripted acceleration replaces the draw
            self._draws[:, 0] = accel_signal(spec, np.arange(n_samples + 1) * ts_s)
        bound = np.asarray(spec.disturbance_bound)
        raw = dist.random((n_samples + 1, 4))
        if spec.disturbance_hold == "zero":
            raw[:] = 0.5
        self._disturbance = (2.0 * raw - 1.0) * bound

    def disturbance(self, k: int) -> np.ndarray:
        """eps_1..eps_4 of the true HDV model over sample k (uniform in +-disturbance_bound)."""
        return self._disturbance[min(k, len(self._disturbance) - 1)]

    def tables(self) -> tuple[np.ndarray, np.ndarray]:
        """(inputs, disturbances) for every sample, (K + 1, 2) and (K + 1, 4), in one go.

        Row k of ``inputs`` is :meth:`inputs` (k, .) for the open-loop policies; for
        ``drivable``, whose input depends on the state, it is the literal draw
        [u_rand, phi_rand] that the feedback adds to (the fast kernel applies the feedback).
        Both read the same draws, so the values are identical.
        """
        sp = self._spec
        if sp.policy in ("literal", "drivable"):
            table = self._draws.copy()
        elif sp.policy == "constant":
            table = np.zeros_like(self._draws)
        else:  # scripted: the knot held at each sample time, as :meth:`inputs` reads it
            j = held_knot(sp.script_knots_s, np.arange(len(self._draws)) * self._ts)
            table = np.column_stack([np.asarray(sp.script_u, dtype=float)[j],
                                     np.asarray(sp.script_phi, dtype=float)[j]])
        return table, self._disturbance.copy()

    def inputs(self, k: int, x_h: np.ndarray) -> np.ndarray:
        """[u_H, phi_H] over sample k, given the HDV's state at t_k."""
        sp = self._spec
        u_rand, phi_rand = self._draws[min(k, len(self._draws) - 1)]
        plo, phi_hi = sp.phi_range
        if sp.policy == "literal":
            return np.array([u_rand, phi_rand])
        if sp.policy == "constant":
            return np.zeros(2)
        if sp.policy == "drivable":
            return np.array([u_rand, drivable_steer(
                float(x_h[1]), float(x_h[2]), float(phi_rand), sp.drivable_k_y,
                sp.drivable_k_theta, sp.drivable_noise, sp.lane_y_m, plo, phi_hi)])
        j = int(held_knot(sp.script_knots_s, k * self._ts))
        return np.array([sp.script_u[j], sp.script_phi[j]])


def held_knot(knots_s: Sequence[float], t_s: ArrayLike) -> np.ndarray:
    """Index of the last knot at or before each time ``t_s`` (s; a knot counts from 1e-12 s
    before it, so a sample time that rounding put just short of a knot still reaches it),
    0 before the first: a piecewise-constant script's value at ``t_s``."""
    j = np.searchsorted(np.asarray(knots_s, dtype=float), np.asarray(t_s, dtype=float) + 1e-12,
                        side="right") - 1
    return np.clip(j, 0, len(knots_s) - 1)


def accel_signal(spec: Hdv, t_s: np.ndarray) -> np.ndarray:
    """``hdv.accel_script`` at times ``t_s`` (m/s^2): piecewise constant (the value of the last
    knot at or before t) or linear between the knots, held before the first and after the last."""
    knots = np.asarray(spec.accel_script_knots_s, dtype=float)
    values = np.asarray(spec.accel_script, dtype=float)
    if spec.accel_script_interp == "linear":
        return np.interp(t_s, knots, values)
    return values[held_knot(spec.accel_script_knots_s, t_s)]


@njit(inline=True)
def drivable_steer(y_m: float, theta: float, phi_rand: float, k_y: float, k_theta: float,
                   noise: float, lane_y_m: float, phi_lo: float, phi_hi: float) -> float:
    """The drivable policy's steering: lane-keeping feedback plus the scaled literal draw,
    clipped to the literal range (both kernels)."""
    steer = -k_y * (y_m - lane_y_m) - k_theta * theta + noise * phi_rand
    return min(max(steer, phi_lo), phi_hi)


@njit(inline=True)
def hdv_rates_of(v: float, th: float, u: float, phi: float, d0: float, d1: float, d2: float,
                 d3: float, wheelbase_m: float) -> tuple[float, float, float, float]:
    """True HDV derivative: eq1 with the HDV's input plus the disturbance (Section IV)."""
    r0, r1, r2, r3 = unicycle_rates(v, th, u, phi, wheelbase_m)
    return (r0 + d0, r1 + d1, r2 + d2, r3 + d3)


def hdv_rates(x_h: np.ndarray, xi_h: np.ndarray, d: np.ndarray,
              wheelbase_m: float) -> tuple[float, float, float, float]:
    """:func:`hdv_rates_of` on arrays: x_H (4,), [u_H, phi_H], d (4,)."""
    return hdv_rates_of(float(x_h[3]), float(x_h[2]), float(xi_h[0]), float(xi_h[1]),
                        float(d[0]), float(d[1]), float(d[2]), float(d[3]), wheelbase_m)
