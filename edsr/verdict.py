"""One record for "a predicate along a run", and enums whose members carry a message.

:class:`Verdict` is what every check of a run returns: the properties of
:mod:`edsr.properties` (:class:`~edsr.properties.PropertyResult`), the proof conditions of
``verification.conditions`` (``ConditionResult``), the audit's rows (``verification.audit.Check``,
which adds the paper ``source``) and the CI gate's rows (``ci.gate.Check``, which adds a
``status`` against the baseline and derives ``held`` from it). Each consumer reads the same
fields: ``name``, ``held``, ``margin``, ``first_violation_t``, ``vacuous`` and ``detail``.

:class:`MessageEnum` is a :class:`enum.StrEnum` whose members also carry a ``message`` for
human output: a member *is* its string (JSON output and comparisons with the string are
unchanged), and ``member.message`` says what it means and what to do. Run terminations
(:class:`edsr.trajectory.Termination`), gate statuses (``ci.gate.GateStatus``) and audit
verdicts (``verification.audit.AuditVerdict``) are such enums.

Example
-------
>>> v = Verdict(name="forward_invariance", held=True, margin=0.25, detail="min barrier 0.25")
>>> v.held, v.vacuous, v.first_violation_t
(True, False, None)
>>> class Light(MessageEnum):
...     GREEN = "green", "go"
>>> Light.GREEN == "green", Light("green").message
(True, 'go')
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Any


class MessageEnum(enum.StrEnum):
    """A string enum whose members are declared as ``NAME = "value", "message"``.

    The member compares, hashes, formats and serialises as ``"value"``; ``message`` is the
    sentence a human reads beside it.
    """

    message: str

    def __new__(cls, value: str, message: str = "") -> Any:
        member = str.__new__(cls, value)
        member._value_ = value
        member.message = message
        return member

    @classmethod
    def values(cls) -> tuple[str, ...]:
        """The members' string values, in declaration order."""
        return tuple(m.value for m in cls)


@dataclass(frozen=True, slots=True, kw_only=True)
class Verdict:
    """The outcome of one predicate along one run.

    Attributes
    ----------
    name
        Stable identifier of the predicate (a property, a condition, an audit row, a gate
        check).
    held
        True when the predicate holds on the whole run (vacuously or not).
    margin
        Signed quantitative margin in the predicate's own unit: >= 0 when held, < 0 when
        violated, ``inf`` when vacuous; None when the predicate has no quantitative form.
    first_violation_t
        Earliest time (s) at which it fails, or None (always None when held).
    vacuous
        True when it holds only because nothing could be checked (e.g. the run ended before
        the settling time). A vacuous verdict holds.
    detail
        One line for a human: which constraint or component, and by how much.
    """

    name: str
    held: bool
    margin: float | None = None
    first_violation_t: float | None = None
    vacuous: bool = False
    detail: str = ""

    def __post_init__(self) -> None:
        if self.held and self.margin is not None and not self.margin >= 0:  # NaN too
            raise ValueError(f"{self.name}: a held verdict must have margin >= 0, got "
                             f"margin={self.margin!r}")
        if self.held and self.first_violation_t is not None:
            raise ValueError(f"{self.name}: a held verdict has no violation time, got "
                             f"first_violation_t={self.first_violation_t!r}")
        if self.vacuous and not self.held:
            raise ValueError(f"{self.name}: a vacuous verdict holds, got held={self.held!r}")
        if self.margin is not None and (self.margin == math.inf) != self.vacuous:
            raise ValueError(f"{self.name}: the margin is inf exactly when the verdict is "
                             f"vacuous, got margin={self.margin!r}, vacuous={self.vacuous!r}")
