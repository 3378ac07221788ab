"""The claims: well-formed, and every polynomialization is a sound relaxation."""

import math

import numpy as np
import pytest

from verification.claims import CLAIMS, P, claim_named, gamma_hat_original
from verification.conditions import CONDITIONS
from verification.expected import EXPECTED
from verification.precision import FLOAT


def test_every_claim_is_pinned_and_named_once():
    names = [c.name for c in CLAIMS]
    assert len(names) == len(set(names))
    assert set(names) == set(EXPECTED)


def test_trajectory_claims_name_a_condition():
    for c in CLAIMS:
        if c.trajectory:
            assert c.condition in CONDITIONS


def test_the_proof_is_covered_from_eq27_to_uub():
    assert CLAIMS[0].equation.startswith("eq27")
    theorem1 = [c for c in CLAIMS if not c.name.startswith("repaired_")]
    assert theorem1[-1].name == "uub_conclusion"
    assert CLAIMS[-1].name == "repaired_uub_conclusion"   # Theorem 1' follows


def _to_poly(x):
    """The polynomialization map of the eq29-style claims (sign trick)."""
    sign = 1.0 if x["eps"] >= 0 else -1.0
    return {"r": abs(x["eps"]), "w": sign * x.get("u_s", 0.0), "q": sign * x["gamma"],
            "g": abs(x["gamma"]), "s": math.exp(-float(P["c"]) * x["t"] ** 2),
            "z": math.exp(x["rho_hat"]),
            "delta": x["delta"]}


@pytest.mark.parametrize("name", ["eq29_compensator_and_attack", "eq29_drop_clf_terms",
                                  "vdot_nonpositive_outside_upsilon"])
def test_polynomialization_is_a_relaxation(name):
    """Original hypotheses => polynomial hypotheses, and the target keeps its sign."""
    claim = claim_named(name)
    rng = np.random.default_rng(np.random.SeedSequence(7))
    checked = 0
    for _ in range(3000):
        x = {v.name: float(v.lower) + float(v.upper - v.lower) * rng.random()
             for v in claim.original_variables}
        x.setdefault("u_s", 0.0)
        if not all(h.margin(x, FLOAT) > 1e-9 for h in claim.original_hypotheses):
            continue
        y = _to_poly(x)
        for h in claim.hypotheses:
            assert h.poly.evaluate_float(y) >= -1e-9, h.name
        orig = claim.original_target.margin(x, FLOAT)
        poly = claim.target.evaluate_float(y) / (y["r"] + y["s"])  # undo the r + s multiplier
        assert poly == pytest.approx(orig, rel=1e-9, abs=1e-9)
        checked += 1
    assert checked > 50


def test_gamma_hat_matches_eq24():
    x = {"eps": -2.0, "t": 1.0, "rho_hat": 0.5}
    assert gamma_hat_original(x, FLOAT) == pytest.approx(-2.0 / (2.0 + math.exp(-1.0))
                                                         * math.exp(0.5))
