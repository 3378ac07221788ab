"""eq19's margin and eq20's vertex rows (``edsr.safety_qp``), the one implementation both
kernels call, against the formulas written out by hand."""

from __future__ import annotations

import itertools
import math

import pytest

from edsr.safety_qp import eq19_margin, previous_picks, vertex_row

GMIN = (-1.0, 0.5, -2.0, 0.0)
GMAX = (1.0, 1.5, -1.0, 3.0)


def test_eq19_margin_takes_the_worse_coefficient_per_input_sign() -> None:
    xi = (2.0, -1.0, 0.5, 0.0)
    # c + min(-2, 2) + min(-0.5, -1.5) + min(-1, -0.5) + 0
    assert eq19_margin(4.0, GMIN, GMAX, xi) == pytest.approx(4.0 - 2.0 - 1.5 - 1.0)
    assert eq19_margin(4.0, GMIN, GMAX, (0.0, 0.0, 0.0, 0.0)) == 4.0
    # a min taken as a max would give 4 + 2 - 0.5 - 0.5 = 5: not what the margin says
    assert eq19_margin(4.0, GMIN, GMAX, xi) != pytest.approx(5.0)


def test_eq19_margin_is_nan_on_an_undefined_term() -> None:
    assert math.isnan(eq19_margin(1.0, (-math.inf, 0.0, 0.0, 0.0), GMAX, (0.0, 0.0, 0.0, 0.0)))


def test_every_vertex_row_holds_where_the_margin_does() -> None:
    """The vertex rows of eq20 are eq19 exactly: xi satisfies all 16 rows iff its margin >= 0."""
    for xi in itertools.product((-1.0, -0.25, 0.0, 0.5, 2.0), repeat=4):
        rows = [vertex_row(0.3, GMIN, GMAX, picks) for picks in range(16)]
        holds = all(sum(r[k] * xi[k] for k in range(4)) <= r[4] + 1e-12 for r in rows)
        assert holds == (eq19_margin(0.3, GMIN, GMAX, xi) >= -1e-12), xi


def test_previous_picks_gmax_where_the_input_was_negative() -> None:
    assert previous_picks((1.0, -1.0, 0.0, -0.5)) == 0b1010
    assert previous_picks((math.nan, 1.0, 1.0, 1.0)) == 0b0001
    assert vertex_row(2.0, GMIN, GMAX, 0b1010) == (1.0, -1.5, 2.0, -3.0, 2.0)


def test_previous_picks_reads_a_rounding_level_input_as_zero() -> None:
    """An input zero up to the QP's rounding picks as 0 does: the fast kernel's steering of
    -1.7e-18 rad where the reference's was 0.0 took the other vertex, and the kernels' runs
    parted by 1e-4 rad the next sample (property_tests/test_options.py, helper 83)."""
    assert previous_picks((-1.7e-18, -1e-12, 0.0, -0.0)) == previous_picks((0.0,) * 4) == 0
    assert previous_picks((-1e-6, 1e-6, -1.0, 0.0)) == 0b0101
