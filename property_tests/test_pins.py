"""Every finding pinned by its numbers (:data:`property_tests.pins.PINS`, docs/FINDINGS.md).

A pin fails when its counterexample stops failing *or fails differently*: another property,
barrier or component, another time (beyond a sample), another size (outside the band).
"""

from __future__ import annotations

import dataclasses

import pytest

from edsr.properties import PropertyResult
from property_tests.pins import PINS, Pin, result


@pytest.mark.parametrize("pin", [pytest.param(p, id=p.id) for p in PINS])
def test_finding_is_pinned(pin: Pin) -> None:
    res = result(pin)
    problems = pin.mismatch(res)
    assert not problems, (f"{pin.id}: {'; '.join(problems)}\n  got: {res.detail}\n"
                          f"  reproduce: {pin.subject().command(pin.controller)}")


def test_a_pin_notices_a_different_failure() -> None:
    """Negative control of :meth:`Pin.mismatch`: the F1 pin against results that fail in
    another way (other barrier, other time, other size, or not at all)."""
    pin = PINS[1]   # F1: B-U < 0 at 2.755 s, margin -0.70
    good = PropertyResult(name="forward_invariance", held=False, margin=-0.7,
                          first_violation_t=2.76, detail="B-U < 0 first at t=2.760s")
    assert pin.mismatch(good) == []
    for change in ({"detail": "lane_lo_B < 0 first at t=2.760s"}, {"first_violation_t": 3.5},
                   {"margin": -30.0}, {"margin": -0.01},
                   {"held": True, "margin": 0.1, "first_violation_t": None}):
        assert pin.mismatch(dataclasses.replace(good, **change)), change
