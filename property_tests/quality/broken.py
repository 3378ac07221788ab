"""Deliberately broken controllers (and scenario switches) for the quality tests.

Each is the paper's controller with one part removed or inverted; the quality tests assert
that at least one property of :mod:`edsr.properties` catches it within the ci budget.

* CBF rows dropped: ``cbf.enabled=["speed"]`` (no lane or ellipse rows; a scenario switch);
* trigger that never fires: ``trigger.mode=never`` (the t0 solve is the only one);
* compensator sign flipped: :class:`SignFlippedEdsr` (u = u^s + gamma_hat);
* QP solver that ignores the CBF/CLF rows but reports ``optimal``: :class:`RowBlindBackend`
  (``qp.backend="row-blind"``, registered on import);
* robust margin removed: ``cbf.robust=false`` (eq19 evaluated at the centre of R(t_k) only:
  the nominal CBF of eq15; a scenario switch).

Against ``edsr_repaired`` as the unbroken reference (docs/REPAIR.md): one of its options
undone (``edsr`` with :data:`edsr.controllers.repaired.REPAIR` and the option reverted) or its
compensator's sign flipped (:class:`SignFlippedRepaired`).
"""

from __future__ import annotations

import numpy as np

from edsr.controllers.event_qp import EdsrController
from edsr.controllers.repaired import EdsrRepairedController
from edsr.qp.problem import BACKENDS, QpProblem, QpResult, get_backend


class SignFlippedEdsr(EdsrController):
    """EDSR with the compensator's sign flipped: u = u^s + gamma_hat (eq23 inverted)."""

    name = "edsr-sign-flipped"

    def compensation(self, t: float, eps_a: float, eps_b: float, rho_a: float,
                     rho_b: float) -> tuple[float, float, float, float]:
        ga, gb, ra, rb = super().compensation(t, eps_a, eps_b, rho_a, rho_b)
        return -ga, -gb, ra, rb


class SignFlippedRepaired(EdsrRepairedController):
    """edsr_repaired with the compensator's sign flipped: u = u^s + gamma_hat (runs on the
    reference kernel: only the registered classes have a compiled form)."""

    name = "edsr_repaired-sign-flipped"

    def compensation(self, t: float, eps_a: float, eps_b: float, rho_a: float,
                     rho_b: float) -> tuple[float, float, float, float]:
        ga, gb, ra, rb = super().compensation(t, eps_a, eps_b, rho_a, rho_b)
        return -ga, -gb, ra, rb


class RowBlindBackend:
    """A QP backend that drops every inequality row (keeps only eq2's box) and still reports
    ``optimal``: a solver or status map that calls a bad answer optimal."""

    name = "row-blind"

    def solve(self, problem: QpProblem) -> QpResult:
        inner = get_backend("quadprog")
        blind = QpProblem(P=problem.P, q=problem.q, G=np.zeros((0, problem.n)),
                          h=np.zeros(0), lb=problem.lb, ub=problem.ub)
        return inner.solve(blind)


BACKENDS.setdefault("row-blind", "property_tests.quality.broken:RowBlindBackend")
