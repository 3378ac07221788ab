"""Theorem 1''s envelope steps (edsr_repaired's envelope gain and eq24's boundary layer,
docs/REPAIR.md): each certified as stated (positive control), and each with a planted error
that must not be (negative control)."""

from __future__ import annotations

import dataclasses
from fractions import Fraction

import pytest

from verification.certify import certify_claim
from verification.claims import claim_named, repaired_parameters
from verification.poly import var
from verification.status import Status

r, q, g, z, x = var("r", "q", "g", "z", "x")
BL = repaired_parameters()["bl"]

ENVELOPE = ("repaired_envelope_dominance", "repaired_layer_vdot_nonpositive",
            "repaired_layer_strong_dominance", "repaired_rk4_layer_stable",
            "repaired_rk4_layer_monotone")


@pytest.mark.parametrize("name", ENVELOPE)
def test_envelope_step_is_certified(name: str) -> None:
    assert certify_claim(claim_named(name)).status is Status.VERIFIED


def _planted() -> list[object]:
    layer = claim_named("repaired_layer_vdot_nonpositive")
    dom = claim_named("repaired_envelope_dominance")
    mono = claim_named("repaired_rk4_layer_monotone")
    past = dataclasses.replace(mono.hypotheses[1], poly=Fraction(3) - x)
    return [
        # the compensator's sign flipped: e_c' = gamma + gamma_hat
        pytest.param(dataclasses.replace(layer, target=-2 * r**2 * z - 2 * r * q * (r + BL)),
                     id="layer-sign-flipped"),
        # a margin the gain does not have: z >= 3 |gamma| from z >= 2 eta_bar e
        pytest.param(dataclasses.replace(dom, target=z - 3 * g), id="margin-overstated"),
        # RK4's stability bound taken past 2.785
        pytest.param(dataclasses.replace(mono, hypotheses=(mono.hypotheses[0], past)),
                     id="rk4-bound-past-2.785"),
    ]


@pytest.mark.parametrize("claim", _planted())
def test_planted_error_is_not_certified(claim: object) -> None:
    assert certify_claim(claim).status is not Status.VERIFIED  # type: ignore[arg-type]
