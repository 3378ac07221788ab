"""Exact polynomial arithmetic and rational linear algebra used by the checker."""

from fractions import Fraction as F

import pytest

from verification.exact import is_psd, project_affine, solve_consistent
from verification.poly import Poly, monomials_up_to, var


def test_poly_arithmetic_is_exact():
    r, s = var("r", "s")
    p = (r + s) ** 2 - r * r - 2 * r * s
    assert p == s**2
    assert (r * F(1, 3)).evaluate({"r": 3}) == 1
    assert ((r + s) * (r - s)).diff("r") == 2 * r


def test_poly_refuses_floats():
    with pytest.raises(TypeError, match="Fraction"):
        Poly.var("r") * 0.5


def test_monomials_up_to_counts():
    assert len(monomials_up_to(["a", "b"], 2)) == 6


def test_is_psd_exact_semidefinite_and_indefinite():
    assert is_psd([[F(1), F(1)], [F(1), F(1)]])
    assert not is_psd([[F(1), F(2)], [F(2), F(1)]])
    assert not is_psd([[F(0), F(1, 10**9)], [F(1, 10**9), F(1)]])
    assert not is_psd([[F(1), F(0)], [F(1), F(1)]])  # not symmetric


def test_solve_and_project():
    assert solve_consistent([[F(1), F(1)], [F(2), F(2)]], [F(1), F(3)]) is None
    x = project_affine([[F(1), F(1)]], [F(1)], [F(0), F(0)])
    assert x == [F(1, 2), F(1, 2)]
