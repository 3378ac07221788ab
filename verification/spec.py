"""The data model of a formal claim: variables, polynomial hypotheses and target, original form.

A :class:`Claim` says: on the set where every hypothesis polynomial is >= 0, the target
polynomial is >= 0 (``relation=">="``), or the target is identically zero (``relation="=="``,
an algebraic identity). Alongside the polynomial form it keeps the ORIGINAL, non-polynomial
form of the same step (exp, |.|, sqrt, divisions) so that a refuting point can be re-checked in
the paper's own expressions, and a written argument why the polynomialization is sound.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any, Literal

from .errors import MalformedClaim
from .poly import Poly
from .precision import Num

#: An original-form margin: a function of the point (name -> number) and an arithmetic backend.
Margin = Callable[[Mapping[str, Any], Num], Any]


@dataclass(frozen=True, slots=True, kw_only=True)
class Variable:
    """A variable of a claim, its meaning, its domain, and (originals) a search box.

    Parameters
    ----------
    name : str
        Identifier used in the polynomials or the original expressions.
    meaning : str
        What the variable is, with units and the equation it comes from.
    domain : str
        Its domain in words, e.g. ``"r = |eps| >= 0"``.
    lower, upper : Fraction or None
        Search box for counterexample search (original variables only).
    """

    name: str
    meaning: str
    domain: str
    lower: Fraction | None = None
    upper: Fraction | None = None

    def __post_init__(self) -> None:
        for b in (self.lower, self.upper):
            if b is not None and not isinstance(b, Fraction):
                raise MalformedClaim(f"variable {self.name}: bounds must be Fractions, got {b!r}")
        if self.lower is not None and self.upper is not None and self.lower > self.upper:
            raise MalformedClaim(f"variable {self.name}: lower={self.lower} > upper={self.upper}")


@dataclass(frozen=True, slots=True, kw_only=True)
class Hypothesis:
    """A polynomial hypothesis ``poly >= 0`` (``> 0`` in the original when ``strict``)."""

    name: str
    poly: Poly
    source: str
    strict: bool = False


@dataclass(frozen=True, slots=True, kw_only=True)
class OriginalCondition:
    """A hypothesis or target in the paper's original expressions: holds iff margin >= 0 (> 0)."""

    name: str
    margin: Margin
    strict: bool = False


@dataclass(frozen=True, slots=True, kw_only=True)
class Claim:
    """One step of the proof of Theorem 1 as a formal, checkable statement.

    Parameters
    ----------
    name, equation, statement : str
        Identifier, the paper's equation or paragraph, and the step in words.
    variables : tuple of Variable
        Polynomial variables (after polynomialization).
    hypotheses : tuple of Hypothesis
        Each ``poly >= 0``; strict ones are relaxed to their closure (which can only make
        a certificate harder to find, never a false claim provable).
    target : Poly
        ``target >= 0`` to prove, or ``target == 0`` when ``relation == "=="``.
    polynomialization : str
        The substitutions and multiplications by positive denominators, and why they are sound.
    parameters : tuple of (str, Fraction)
        Exact rational parameters the polynomials were built with.
    original_variables, original_hypotheses, original_target
        The same step in the original variables (eps, t, rho_hat, gamma, ...) for refutations.
    trajectory : bool
        The step is about a whole trajectory (existence of t1, UUB), not a point.
    condition : str or None
        Name of the :mod:`verification.conditions` predicate the audit checks along runs.
    refuter : str or None
        Name of a trajectory-level refutation builder (``"pulse_train"``), if there is one.
    cells : str or None
        The claim is proved cell by cell over a box of states with exact intervals
        (:mod:`verification.cells`; ``"backup_level2"``): no polynomial form.
    sides : (Poly, Poly) or None
        Identity claims only: the two sides (lhs, rhs) as the paper writes them. The target of an
        identity is the zero polynomial once expanded, so only the sides can be compared with
        the paper's expressions (tests/verification/test_claim_translations.py, which also
        checks ``target == lhs - rhs`` for every claim). Not used by any verdict: the checker
        decides the target, so a planted ``replace(claim, target=...)`` keeps its meaning.
    note : str
        What is wrong with the step as stated, if anything, and what would repair it.
    """

    name: str
    equation: str
    statement: str
    variables: tuple[Variable, ...] = ()
    hypotheses: tuple[Hypothesis, ...] = ()
    target: Poly = field(default_factory=Poly)
    relation: Literal[">=", "=="] = ">="
    polynomialization: str = ""
    parameters: tuple[tuple[str, Fraction], ...] = ()
    original_variables: tuple[Variable, ...] = ()
    original_hypotheses: tuple[OriginalCondition, ...] = ()
    original_target: OriginalCondition | None = None
    trajectory: bool = False
    condition: str | None = None
    refuter: str | None = None
    cells: str | None = None
    sides: tuple[Poly, Poly] | None = None
    note: str = ""

    def __post_init__(self) -> None:
        if self.relation not in (">=", "=="):
            raise MalformedClaim(f"claim {self.name}: relation must be '>=' or '==', "
                                 f"got relation={self.relation!r}")
        for pname, value in self.parameters:
            if not isinstance(value, Fraction):
                raise MalformedClaim(f"claim {self.name}: parameter {pname}={value!r} must be a "
                                     "Fraction (exact), e.g. Fraction(1, 2)")
        if self.sides is not None and self.relation != "==":
            raise MalformedClaim(f"claim {self.name}: sides= is for identities "
                                 "(relation='==') only")
        declared = {v.name for v in self.variables}
        used = set(self.target.variables())
        for h in self.hypotheses:
            used |= h.poly.variables()
        if not used <= declared:
            raise MalformedClaim(f"claim {self.name}: polynomials use undeclared variables "
                                 f"{sorted(used - declared)}; declare them in variables=")
        if (not self.trajectory and self.cells is None and self.relation == ">="
                and not self.polynomialization):
            raise MalformedClaim(f"claim {self.name}: say why the polynomialization is sound "
                                 "(polynomialization=...)")

    @property
    def params(self) -> dict[str, Fraction]:
        """Parameters as a dict."""
        return dict(self.parameters)

    @property
    def is_polynomial(self) -> bool:
        """True when the claim is a pointwise polynomial statement (LP/SOS/point refutation)."""
        return not self.trajectory and self.cells is None
