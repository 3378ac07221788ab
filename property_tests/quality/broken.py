"""Deliberately broken controllers (and scenario switches) for the quality tests.

Each is the paper's controller with one part removed or inverted; the quality tests assert
that at least one property of :mod:`edsr.properties` catches it within the ci budget.

* CBF rows dropped: ``cbf.enabled=["speed"]`` (no lane or ellipse rows; a scenario switch);
* trigger that never fires: ``trigger.mode=never`` (the t0 solve is the only one);
* compensator sign flipped: :class:`SignFlippedEdsr` (u = u^s + gamma_hat);
* robust margin removed: :class:`NominalCbfBaseline` (eq19 evaluated at the centre of R(t_k)
  only). This is what ``cbf.robust=false`` means, but that switch currently crashes in
  ``edsr.robust.corner_matrix(0)`` (reshape of an empty corner array), so the rows are built
  here from :func:`edsr.cbf.constraint_terms` at the centre of the box instead.
"""

from __future__ import annotations

from typing import Any
from unittest import mock

import numpy as np

from edsr import cbf
from edsr.controllers import event_qp
from edsr.controllers.event_qp import BaselineController, EdsrController
from edsr.robust import RobustRow, robust_box
from edsr.scenario import Scenario


class SignFlippedEdsr(EdsrController):
    """EDSR with the compensator's sign flipped: u = u^s + gamma_hat (eq23 inverted)."""

    name = "edsr-sign-flipped"

    def compensation(self, t: float, eps_a: float, eps_b: float, rho_a: float,
                     rho_b: float) -> tuple[float, float, float, float]:
        ga, gb, ra, rb = super().compensation(t, eps_a, eps_b, rho_a, rho_b)
        return -ga, -gb, ra, rb


def nominal_rows(x: np.ndarray, xbar_h: np.ndarray, h: np.ndarray,
                 scenario: Scenario) -> list[RobustRow]:
    """eq19's rows at the centre of R(t_k): the nominal CBF, no robust margin."""
    centre, _ = robust_box(x, xbar_h, scenario)
    rows = []
    for name in cbf.constraint_names(scenario):
        b, lf, lg = cbf.constraint_terms(name, centre[None, :], h, scenario)
        rows.append(RobustRow(name=name, b=float(b[0]), c=float(lf[0]), gmin=lg[0], gmax=lg[0]))
    return rows


class NominalCbfBaseline(BaselineController):
    """The baseline with the robust margin of eq19 removed (nominal CBF rows)."""

    name = "baseline-nominal-cbf"

    def on_sample(self, obs: Any, memory: Any) -> Any:
        with mock.patch.object(event_qp, "robust_rows", nominal_rows):
            return super().on_sample(obs, memory)


class NominalCbfEdsr(EdsrController):
    """EDSR with the robust margin of eq19 removed (nominal CBF rows)."""

    name = "edsr-nominal-cbf"

    def on_sample(self, obs: Any, memory: Any) -> Any:
        with mock.patch.object(event_qp, "robust_rows", nominal_rows):
            return super().on_sample(obs, memory)
