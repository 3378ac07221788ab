"""The four plants issue 13 names are caught by the property suite on both kernels, the
strict gate catches a plant that moves no safety margin, the gate catches each of
:data:`property_tests.mutants.GATE_PLANTS` (A/B swaps and option branches it missed until
2026-12-24), and each of :data:`property_tests.mutants.SHARED_PLANTS` (model code both
kernels share) fails the unit test named in its ``extra``.

Marker ``mutation``: deselected by default (each mutant costs a fresh numba compile, ~1-4 min
on 2 shared cores), run by CI as its own step, ``python -m pytest -m mutation
property_tests/test_mutants.py``. The full table is ``python -m property_tests.mutants --json``
(docs/FINDINGS.md, "Quality"). The plants' old texts are checked on every run (unmarked).
"""

from __future__ import annotations

import functools
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from property_tests.mutants import (
    BY_NAME,
    GATE_PLANTS,
    KERNELS,
    MUTANTS,
    NAMED,
    OPTION_PLANTS,
    ROOT,
    SHARED_PLANTS,
    SHARED_TESTS,
    Mutant,
    Outcome,
    run_mutant,
)


@pytest.mark.parametrize("mutant", [pytest.param(m, id=m.name)
                                    for m in (*MUTANTS, *GATE_PLANTS, *OPTION_PLANTS,
                                              *SHARED_PLANTS)])
def test_every_plant_still_applies(mutant: Mutant, tmp_path: Path) -> None:
    """Each plant's old text occurs exactly once in today's source (else the table is stale)."""
    target = tmp_path / mutant.path
    target.parent.mkdir(parents=True)
    target.write_text((ROOT / mutant.path).read_text())
    mutant.apply(tmp_path)
    assert mutant.new in target.read_text()


@functools.lru_cache(maxsize=1)
def _table() -> dict[tuple[str, str], Outcome]:
    jobs = [(None, "fast")] + [(BY_NAME[n], k) for n in NAMED for k in KERNELS]
    with ThreadPoolExecutor(max_workers=2) as pool:
        rows = list(pool.map(lambda j: run_mutant(j[0], j[1], gate=False), jobs))
    return {(r.mutant, r.kernel): r for r in rows}


@pytest.mark.mutation
def test_the_unmutated_tree_is_not_caught() -> None:
    """Positive control of the harness: the copy of today's tree passes the subset."""
    row = _table()[("none (control)", "fast")]
    assert row.caught_by_properties is False, row.first_failure


@pytest.mark.mutation
@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("name", NAMED)
def test_named_plant_is_caught(name: str, kernel: str) -> None:
    row = _table()[(name, kernel)]
    assert row.caught_by_properties, f"{name} on the {kernel} kernel slipped through"


@functools.lru_cache(maxsize=1)
def _gate_rows() -> dict[str, Outcome]:
    jobs = [None, BY_NAME["eq14-heading-row"]]
    with ThreadPoolExecutor(max_workers=2) as pool:
        rows = list(pool.map(lambda m: run_mutant(m, "fast", properties=False), jobs))
    return {r.mutant: r for r in rows}


@pytest.mark.mutation
def test_the_strict_gate_catches_a_plant_that_moves_no_safety_margin() -> None:
    """eq14's heading row dropped moves the recorded runs but fails no safety check: measured,
    ``edsr gate --no-strict`` exits 0 with 126 checks changed and 4 improved; ``ci/gate.toml``'s
    strict gate fails those 130 (``reproduces``, corpus replays, trigger_promise margins). The
    unmutated copy's gate passes (the positive control)."""
    rows = _gate_rows()
    assert rows["none (control)"].caught_by_gate is False, rows["none (control)"].first_failure
    row = rows["eq14-heading-row"]
    assert row.caught_by_gate, "eq14-heading-row slipped through the gate"
    assert "reproduces" in row.first_failure


@functools.lru_cache(maxsize=1)
def _gate_plant_rows() -> dict[str, Outcome]:
    with ThreadPoolExecutor(max_workers=2) as pool:
        rows = list(pool.map(lambda m: run_mutant(m, "fast", properties=False), GATE_PLANTS))
    return {r.mutant: r for r in rows}


@pytest.mark.mutation
@pytest.mark.parametrize("name", [m.name for m in GATE_PLANTS])
def test_the_gate_catches_the_plants_it_used_to_miss(name: str) -> None:
    """Each moved no run the gate pinned: every case gave A and B the same compensator, QP
    weights and trigger boxes, or took no run through the option. ci/gate.toml's asymmetric
    and option cases move each (the gate's *-reference cases cover the reference kernel's
    code); the unmutated tree's gate passes (test_the_strict_gate_catches_...)."""
    row = _gate_plant_rows()[name]
    assert row.caught_by_gate, f"{name} slipped through the gate"


@pytest.mark.parametrize("mutant", [pytest.param(m, id=m.name) for m in SHARED_PLANTS])
def test_every_shared_plant_names_a_test_that_exists(mutant: Mutant) -> None:
    """A shared plant runs its ``extra`` alone (no ``SUITES`` subset), so an empty one would
    run the whole test suite and a renamed test would fail only in the mutation step: each
    names a test function of an existing file."""
    assert mutant.extra, f"{mutant.name} names no test"
    for node in mutant.extra:
        file, _, func = node.partition("::")
        assert func, f"{mutant.name}: {node!r} is a whole file, name its test function"
        assert f"def {func.partition('[')[0]}(" in (ROOT / file).read_text(), node


@pytest.mark.mutation
@pytest.mark.parametrize("mutant", [pytest.param(None, id="control"),
                                    *(pytest.param(m, id=m.name) for m in SHARED_PLANTS)])
def test_shared_plants_are_caught(mutant: Mutant | None) -> None:
    """Each plant in code both kernels share (kernel parity cannot see it; of the nine
    measured, the fast property subset misses four and catches the others by one pin at run
    level; the gate misses ``eq19-margin-nan-upper-unchecked`` and the tenth,
    ``backup-level-1-softens-every-pair``: docs/FINDINGS.md, "Quality") fails its own unit
    test, run alone in the planted copy (4-13 s each, measured); the unmutated copy passes all
    of them (the positive control)."""
    if mutant is None:
        row = run_mutant(None, "fast", gate=False, suite=SHARED_TESTS)
    else:
        row = run_mutant(mutant, "fast", gate=False, suite=())
    assert row.caught_by_properties == (mutant is not None), (
        row.first_failure or f"{row.mutant} slipped through {mutant and mutant.extra}")
