"""STL requirements over a run's named signals, on the integration grid.

A requirement is written in ``rtamt``'s STL syntax (``always((b_B_H >= 0) and (v_max_A >= 0))``,
``always[10:15](abs(eps_B) <= 5)``, ``eventually[0:3](y_B >= 3.5)``). ``rtamt`` parses it (its
grammar and error messages are the user's reference), as one boolean formula: not a file of
statements, every character in the grammar, a formula wherever a formula is needed and a value
wherever a value is (``_one_formula``, ``_check_types``); the robustness is computed here, in
numpy, over rtamt's syntax tree, with rtamt's discrete-time semantics on the integration grid
(every grid point of ``Trajectory.t``, spacing ``sim.inner_dt_s``, so a violation between QP
samples counts). Why not rtamt's own evaluator: it is pure Python per sample, ~100 ms for a
14-barrier requirement on a 2 s run (the simulation takes ~2 ms) and ~2 s for one bounded
``always[10:20]``; the tests check that this evaluator and rtamt's agree on recorded runs.

The requirement's top-level conjuncts are its *parts*: ``phi1 and phi2`` has two, and
``always(phi1 and phi2)`` is split as ``always(phi1) and always(phi2)`` (the same robustness,
since ``always`` distributes over ``and`` with min semantics). The robustness is the minimum of
the parts; the parts are what a structure-aware optimizer (``falsification.optimizers.bandit``)
sees.

Signals (``SIGNALS`` lists them with units): every barrier under its run-file name
(``b_A_B``, ``lane_lo_A``, ``v_max_B``, ...), ``eps_A``, ``eps_B``, each vehicle's state
(``x_V``, ``y_V``, ``theta_V``, ``v_V`` for V in A, B, H, U), each CAV's inputs (``u_s_C``,
``phi_C``, ``gamma_C``, ``gamma_hat_C``, ``u_applied_C``, ``rho_hat_C``), and the HDV's inputs
(``u_H``, ``phi_H``). Inputs held over a QP sample are held on the grid the same way.

Example
-------
>>> spec = parse_stl("always((b_B_H >= 0) and (v_max_A >= 0))")
>>> spec.part_names
('always((b_B_H >= 0))', 'always((v_max_A >= 0))')
"""

from __future__ import annotations

import functools
import logging
import math
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from edsr.recording import barrier_field
from edsr.trajectory import Trajectory
from edsr.warning_filters import ignoring

from .errors import InvalidCampaign

VEHICLES = ("A", "B", "H", "U")
CAVS = ("A", "B")
_STATE = (("x", "m"), ("y", "m"), ("theta", "rad"), ("v", "m/s"))
_CAV_INPUTS = (("u_s", "m/s^2", "QP acceleration u^s, held over the sample"),
               ("phi", "rad", "QP steering, held over the sample"),
               ("gamma", "m/s^2", "attack on the acceleration channel (eq5)"),
               ("gamma_hat", "m/s^2", "compensation (eq23-eq25)"),
               ("u_applied", "m/s^2", "applied acceleration u = u^s - gamma_hat"),
               ("rho_hat", "-", "adaptive gain of the compensator"))
_BARRIERS = ("A-B", "A-U", "A-H", "B-A", "B-U", "B-H")
_BOUNDS = ("lane_lo", "lane_hi", "v_min", "v_max")


def _signal_table() -> dict[str, tuple[str, str]]:
    table: dict[str, tuple[str, str]] = {}
    for pair in _BARRIERS:
        table[barrier_field(pair)] = ("-", f"eq4 ellipse barrier b_{pair.replace('-', '')}")
    for c in CAVS:
        for b in _BOUNDS:
            unit = "m" if b.startswith("lane") else "m/s"
            table[f"{b}_{c}"] = (unit, f"eq2/eq3 bound of {c} ({b}), >= 0 when kept")
    for c in CAVS:
        table[f"eps_{c}"] = ("m/s", f"speed error v_{c} - v_d (eq22)")
    for v in VEHICLES:
        for s, unit in _STATE:
            table[f"{s}_{v}"] = (unit, f"state {s} of vehicle {v}")
    for c in CAVS:
        for s, unit, what in _CAV_INPUTS:
            table[f"{s}_{c}"] = (unit, f"{what} ({c})")
    table["u_H"] = ("m/s^2", "HDV acceleration input, held over the sample")
    table["phi_H"] = ("rad", "HDV steering input, held over the sample")
    return table


#: name -> (unit, meaning) of every signal a requirement may use.
SIGNALS: dict[str, tuple[str, str]] = _signal_table()


def signals(traj: Trajectory) -> dict[str, np.ndarray]:
    """Every signal of :data:`SIGNALS` on the integration grid ``traj.t`` (name -> (N,))."""
    # a barrier that is NaN (a 0/0 ellipse) is violated there, as the safety objective and
    # edsr simulate say: -inf, so that always(b >= 0) is its STL form here too (it was NaN,
    # and the campaign "every simulation failed")
    out = {barrier_field(k): np.where(np.isnan(v), -np.inf, v)
           for k, v in traj.barriers().items()}
    eps = traj.eps
    for i, c in enumerate(CAVS):
        out[f"eps_{c}"] = eps[:, i]
    for i, v in enumerate(VEHICLES):
        for j, (s, _) in enumerate(_STATE):
            out[f"{s}_{v}"] = traj.x[:, i, j]
    K = len(traj.sample_t)
    # grid row n lies in sample n // M (M integration steps per sample): by index, not by
    # comparing float times, which put rows 150, 300, 600, ... in the previous sample
    # (sample_t[3] = 0.15000000000000002 > t[150] = 0.15)
    rows = np.arange(len(traj.t))
    k_of_n = np.clip(rows // traj.scenario.sim.inner_steps, 0, max(K - 1, 0))

    def held(a: np.ndarray, i: int) -> np.ndarray:
        return a[k_of_n, i] if K else np.zeros_like(traj.t)

    for i, c in enumerate(CAVS):
        out[f"u_s_{c}"] = held(traj.u_s, i)
        out[f"phi_{c}"] = held(traj.phi, i)
        out[f"gamma_{c}"] = traj.gamma[:, i]
        out[f"gamma_hat_{c}"] = traj.gamma_hat[:, i]
        out[f"u_applied_{c}"] = traj.u_applied[:, i]
        out[f"rho_hat_{c}"] = traj.rho_hat[:, i]
    out["u_H"] = held(traj.xi_h, 0)
    out["phi_H"] = held(traj.xi_h, 1)
    assert set(out) == set(SIGNALS), "SIGNALS and signals() drifted"
    return out


# -- parsing -------------------------------------------------------------------------------------
def import_rtamt() -> Any:
    """rtamt, imported without its antlr4 runtime's ``typing.io`` DeprecationWarning (that
    warning only: not with ``warnings.catch_warnings()``, which two threads importing at once
    corrupt, leaving "ignore DeprecationWarning" in the process's filters)."""
    with ignoring(DeprecationWarning, message=r"typing\.io is deprecated"):
        try:
            import rtamt
        except ImportError as exc:  # pragma: no cover - rtamt is a runtime dependency
            raise InvalidCampaign(f"--spec needs the rtamt package ({exc}); pip install rtamt"
                                  ) from None
        import rtamt.syntax.ast.parser.stl.specification_parser  # the antlr4 import
    return rtamt


class _ThisThreadOnly(logging.Filter):
    """Drops the records logged by the thread that made it, passes every other thread's."""

    def __init__(self) -> None:
        super().__init__()
        self._thread = threading.get_ident()

    def filter(self, record: logging.LogRecord) -> bool:
        return threading.get_ident() != self._thread


@functools.lru_cache(maxsize=64)
def _parse(text: str) -> tuple[tuple[Any, str], ...]:
    """rtamt's syntax tree of ``text``, split into top-level conjuncts ``(node, label)``."""
    rtamt = import_rtamt()
    spec = rtamt.StlDiscreteTimeSpecification()
    for name in SIGNALS:
        spec.declare_var(name, "float")
    _one_formula(text, spec.ast)  # rtamt's parse drops an unknown character (stderr)
    spec.spec = text
    # rtamt logs each undeclared name on the root logger: drop this thread's root records
    # only (logging.disable is process-wide: it dropped other threads' records meanwhile, and
    # logging.disable(NOTSET) after it undid the process's own level)
    quiet = _ThisThreadOnly()
    logging.root.addFilter(quiet)
    try:
        spec.parse()
    except KeyError as exc:  # an undeclared name
        raise _refuse(text, f": unknown signal {exc.args[0]!r}; signals are "
                      f"{', '.join(SIGNALS)}") from None
    except Exception as exc:  # rtamt raises RTAMTException (a bare Exception subclass)
        msg = " ".join(str(exc).replace("RTAMT Exception:", "").split())
        msg = msg.split(" expecting {")[0]  # the token list names grammar rules, not help
        raise _refuse(text, f" does not parse: {msg}. {_EXAMPLE}") from None
    finally:
        logging.root.removeFilter(quiet)
    (root,) = spec.ast.specs  # _one_formula saw one statement, a formula
    _check_nodes(root, text)
    _check_types(root, text)
    return tuple((node, _label(node)) for node in _conjuncts(root))


def _one_formula(text: str, ast: Any) -> None:
    """Lex and parse ``text`` with the lexer and parser of rtamt's ``ast``, every error fatal,
    and refuse anything but a single formula.

    rtamt reads a *file* of statements: two formulas side by side (or on two lines of a TOML
    string) parsed and only the last was judged; ``out = phi``, ``input float v_B`` and
    ``const float c = 5`` were accepted. antlr's lexer skips a character it does not know and
    prints "token recognition error" on stderr, so ``v_B >= \u2212100`` (a typographic minus)
    was judged as ``v_B >= 100``.

    Raises
    ------
    InvalidCampaign
        Naming ``--spec``, the character or the statement.
    """
    from antlr4 import CommonTokenStream, InputStream, Lexer
    from antlr4.error.ErrorListener import ErrorListener

    class Fatal(ErrorListener):
        def syntaxError(self, recognizer: Any, offendingSymbol: Any, line: int, column: int,
                        msg: str, e: Any) -> None:
            if isinstance(recognizer, Lexer):
                rows = text.split("\n")
                ch = rows[line - 1][column:column + 1] if 0 < line <= len(rows) else ""
                what = f"the character {ch!r} (U+{ord(ch):04X})" if ch else msg
                raise _refuse(text, f" does not parse: {what} at {line}:{column} is not in "
                              "rtamt's STL grammar; write it in ASCII (- for a minus sign)")
            msg = " ".join(msg.split()).split(" expecting {")[0]  # rule names, not help
            raise _refuse(text, f" does not parse: {line}:{column}: Syntax ERROR, {msg}. "
                          f"{_EXAMPLE}")

    lexer = ast.antrlLexerType(InputStream(text))
    lexer.removeErrorListeners()
    lexer.addErrorListener(Fatal())
    parser = ast.antrlParserType(CommonTokenStream(lexer))
    parser.removeErrorListeners()
    parser.addErrorListener(Fatal())
    spec = parser.specification_file().specification()

    def source(ctx: Any) -> str:
        return " ".join(text[ctx.start.start:ctx.stop.stop + 1].split())

    for what, ctxs in (("a specification header", [spec.spec()] if spec.spec() else []),
                       ("an import", spec.modimport()), ("a declaration", spec.declaration()),
                       ("an annotation", spec.annotation())):
        for ctx in ctxs:
            raise _refuse(text, f": `{source(ctx)}` is {what}; a requirement is one formula "
                          "over the signals, which are declared already")
    formulas = spec.assertion()
    for ctx in formulas:
        if ctx.Identifier() is not None:
            raise _refuse(text, f": `{source(ctx)}` is an assignment; a requirement is one "
                          "formula, write it without a name")
    if len(formulas) != 1:
        raise _refuse(text, f" holds {len(formulas) or 'no'} formula"
                      f"{'' if len(formulas) == 1 else 's'}; join them with `and` into "
                      "one requirement (its conjuncts are its parts)")


_EXAMPLE = ("Write rtamt STL over the signals listed in docs/FALSIFICATION.md, e.g. "
            "\"always((b_B_H >= 0) and (v_max_A >= 0))\"")


def _refuse(text: str, why: str) -> InvalidCampaign:
    """The error for the requirement ``text``, ``why`` following its quoted text."""
    return InvalidCampaign(f"--spec {text!r}{why}", field="--spec")


def _kind(node: Any) -> str:
    return type(node).__name__


#: Operands of each kind of node with fewer than two (the rest have two).
_ARITY = {"Variable": 0, "Constant": 0, "Abs": 1, "Sqrt": 1, "Exp": 1, "Neg": 1, "Always": 1,
          "Eventually": 1, "TimedAlways": 1, "TimedEventually": 1}


def _operands(node: Any) -> list[Any]:
    """The operands of ``node``. rtamt 0.4's ``Addition`` and ``Neg`` add their operands to
    ``children`` twice (once in the base class, once in their own constructor), so a walk
    over ``children`` doubled at each of them: 16 chained ``+`` or nested ``not`` took
    minutes to parse (2^16 visits), 24 hours."""
    return list(node.children[:_ARITY.get(_kind(node), 2)])


def _conjuncts(node: Any) -> list[Any]:
    if _kind(node) == "Conjunction":
        return _conjuncts(node.children[0]) + _conjuncts(node.children[1])
    if _kind(node) in ("Always", "TimedAlways") and _kind(node.children[0]) == "Conjunction":
        return [_with_child(node, c) for c in _conjuncts(node.children[0])]
    return [node]


def _with_child(node: Any, child: Any) -> Any:
    import copy

    out = copy.copy(node)
    out.children = [child]
    return out


def _label(node: Any) -> str:
    k = _kind(node)
    kids = [_label(c) for c in _operands(node)]
    if k == "Variable":
        return str(node.var)
    if k == "Constant":
        return repr(float(node.val)).removesuffix(".0")
    if k == "Predicate":
        return f"({kids[0]} {_CMP_TEXT[node.operator.name]} {kids[1]})"
    if k in _BINARY_TEXT:
        return f"({kids[0]} {_BINARY_TEXT[k]} {kids[1]})"
    if k in ("Abs", "Sqrt", "Exp"):
        return f"{k.lower()}({kids[0]})"
    if k == "Neg":
        return f"not({kids[0]})"
    if k in _TEMPORAL:
        name = _TEMPORAL[k]
        bounds = f"[{_fmt(node.begin)}:{_fmt(node.end)}]" if k.startswith("Timed") else ""
        if k.endswith("Until"):
            return f"({kids[0]} until{bounds} {kids[1]})"
        return f"{name}{bounds}({kids[0]})"
    raise AssertionError(k)  # _check_nodes rejected it


def _finite(v: Any) -> float:
    """``v`` (rtamt's Fraction or float) as a float; +inf where it is too large for one
    (``1e400`` is parsed exactly)."""
    try:
        return float(v)
    except OverflowError:
        return math.inf


def _fmt(v: Fraction) -> str:
    return str(float(v)).removesuffix(".0")


_CMP_TEXT = {"LESS": "<", "LEQ": "<=", "GEQ": ">=", "GREATER": ">", "EQUAL": "==",
             "NEQ": "!=="}
_BINARY_TEXT = {"Addition": "+", "Subtraction": "-", "Multiplication": "*", "Division": "/",
                "Conjunction": "and", "Disjunction": "or", "Implies": "->", "Iff": "<->"}
_TEMPORAL = {"Always": "always", "Eventually": "eventually", "TimedAlways": "always",
             "TimedEventually": "eventually", "Until": "until", "TimedUntil": "until"}
_SUPPORTED = {"Variable", "Constant", "Predicate", "Abs", "Sqrt", "Exp", "Neg",
              *_BINARY_TEXT, *_TEMPORAL}


#: Node kinds whose value is a number (a signal's value), not a robustness; every other
#: supported kind is a formula.
_VALUES = frozenset({"Variable", "Constant", "Abs", "Sqrt", "Exp", "Addition", "Subtraction",
                     "Multiplication", "Division"})


def _operator(node: Any) -> str:
    k = _kind(node)
    if k == "Predicate":
        return _CMP_TEXT[node.operator.name]
    if k == "Neg":
        return "not"
    return _BINARY_TEXT.get(k) or _TEMPORAL.get(k) or k.lower()


def _check_types(node: Any, text: str, parent: Any = None) -> None:
    """A formula where a formula is needed (the root, the operands of the logical and
    temporal operators), a value where a value is (the operands of a comparison and of the
    arithmetic): ``always(v_B)`` scored the signal as robustness, and the chain
    ``40 <= v_B <= 50``, parsed as ``(40 <= v_B) <= 50``, compared a robustness with 50."""
    value = _kind(node) in _VALUES
    wants_value = parent is not None and (_kind(parent) == "Predicate"
                                          or _kind(parent) in _VALUES)
    if parent is None and value:
        raise _refuse(text, f": `{_label(node)}` is a value, not a requirement; compare it, "
                      f"e.g. `{_label(node)} >= 0`")
    if parent is not None and value and not wants_value:
        label = _label(node)
        raise _refuse(text, f": the operand `{label}` of {_operator(parent)} is a value, not a "
                      f"formula; compare it, e.g. `({label} >= 0)`")
    if wants_value and not value:
        label = _label(node)
        if _kind(parent) == _kind(node) == "Predicate":
            raise _refuse(text, f": comparisons do not chain: write `(a <= x) and (x <= b)` for "
                          f"a range (`{_label(parent)}` compares the robustness `{label}` "
                          "with a number)")
        raise _refuse(text, f": the operand `{label}` of {_operator(parent)} is a formula, not "
                      "a value; arithmetic and comparisons take signals and constants")
    for c in _operands(node):
        _check_types(c, text, node)


def _check_nodes(node: Any, text: str) -> None:
    k = _kind(node)
    if k not in _SUPPORTED:
        raise InvalidCampaign(
            f"--spec {text!r}: the operator {k} is not supported by the suite's STL evaluator; "
            "use always, eventually, until (optionally timed [a:b] in s, future time), and, "
            "or, not, ->, <->, comparisons, + - * /, abs, sqrt, exp")
    if k == "Variable" and node.var not in SIGNALS:
        raise _refuse(text, f": unknown signal {node.var!r}; signals are "
                      f"{', '.join(SIGNALS)}")
    if k.startswith("Timed"):
        # each bound's own unit: [0s:400ms] was read as [0:400] s (only the first was
        # looked at), a false counterexample and a 400 s run
        if node.begin_unit not in ("", "s") or node.end_unit not in ("", "s"):
            raise _refuse(text, ": write time bounds in seconds, without a unit")
        lo, hi = _finite(node.begin), _finite(node.end)
        if not (0 <= lo <= hi < math.inf):
            raise InvalidCampaign(
                f"--spec {text!r}: the time bounds [{lo:g}:{hi:g}] of "
                f"{_TEMPORAL[k]} must be finite seconds with 0 <= a <= b (future time: [a:b] "
                "is from a s to b s ahead); drop the bounds for an unbounded operator")
    if k == "Constant" and not math.isfinite(_finite(node.val)):
        raise _refuse(text, f": the constant {_finite(node.val):g} is not a "
                      "finite number; write a finite one")
    for c in _operands(node):
        _check_nodes(c, text)


@dataclass(frozen=True, slots=True)
class StlSpec:
    """A parsed STL requirement (holds only its text, so it pickles to workers).

    Raises
    ------
    InvalidCampaign
        The text does not parse, names an unknown signal or uses an unsupported operator.
    """

    text: str

    def __post_init__(self) -> None:
        _parse(self.text)

    @property
    def part_names(self) -> tuple[str, ...]:
        """Labels of the top-level conjuncts, in order."""
        return tuple(label for _, label in _parse(self.text))

    @property
    def horizon_s(self) -> float:
        """How far past t = 0 the requirement looks (s): ``always[0:2](p)`` needs 2 s of run,
        ``eventually[1:3](always[0:1](p))`` 4 s; +inf when an operator is unbounded."""
        return max(_horizon(node) for node, _ in _parse(self.text))

    def parts(self, traj: Trajectory) -> tuple[float, ...]:
        """Robustness at t = 0 of each top-level conjunct on ``traj``'s grid."""
        sig = signals(traj)
        dt = traj.scenario.sim.inner_dt_s  # the grid's step, also for a run of one point
        with np.errstate(all="ignore"):   # sqrt(-1), 0/0: NaN by the semantics, not a warning
            return tuple(float(_eval(node, sig, dt)[0]) for node, _ in _parse(self.text))

    def check_grid(self, dt_s: float, t_final_s: float) -> None:
        """Refuse a timed operator that reads no grid point of a run on ``[0, t_final_s]``
        with step ``dt_s``, at any time it is evaluated: its window ``[a:b]`` lies between
        two grid points, or starts after the run's end (the sum of the lower bounds of the
        operators around it, plus its own). Over no point ``always`` is +inf and
        ``eventually`` -inf whatever the run, so the requirement could never be falsified,
        or every run was a counterexample (``eventually[20:30](v_A >= 0)`` beside another
        objective term, on a 15 s run: exit 1 at the first simulation).

        Raises
        ------
        InvalidCampaign
            Naming ``--spec``, the operator and its bounds.
        """
        last = _last_step(t_final_s, dt_s)
        for node, _ in _parse(self.text):
            _check_reach(node, 0, dt_s, t_final_s, last, self.text)

    def robustness(self, traj: Trajectory) -> float:
        """Robustness of the whole requirement at t = 0: the minimum of :meth:`parts`, NaN if
        one is (Python's ``min`` kept or dropped a NaN part by its position)."""
        parts = self.parts(traj)
        return math.nan if any(math.isnan(p) for p in parts) else min(parts)


def _check_reach(node: Any, start: int, dt: float, t_final: float, last: int,
                 text: str) -> None:
    """:meth:`StlSpec.check_grid` below ``node``, which is first evaluated at grid step
    ``start``."""
    k = _kind(node)
    kids = _operands(node)
    if not k.startswith("Timed"):
        for c in kids:
            _check_reach(c, start, dt, t_final, last, text)
        return
    lo, hi = _first_step(node.begin, dt), _last_step(node.end, dt)
    op = f"{_TEMPORAL[k]}[{_fmt(node.begin)}:{_fmt(node.end)}]"
    empty = "+inf (never falsified)" if k == "TimedAlways" else "-inf (falsified by every run)"
    if hi < lo:
        raise _refuse(text, f": the window of {op} holds no grid point (the grid's step is "
                      f"sim.inner_dt_s = {dt:g} s), so it is {empty}; widen it to hold one, "
                      f"e.g. [{_fmt(node.begin)}:{lo * dt:g}]")
    if start + lo > last:
        raise _refuse(text, f": {op} reads t >= {(start + lo) * dt:g} s at the earliest, "
                      f"after the runs end (sim.t_final_s = {t_final:g} s: an objective term "
                      f"beside the requirement keeps the scenario's horizon), so it is {empty}; "
                      "shorten its bounds, give the requirement alone (it then sets the "
                      "horizon), or --set sim.t_final_s")
    if k == "TimedUntil":
        _check_reach(kids[0], start, dt, t_final, last, text)
        _check_reach(kids[1], start + lo, dt, t_final, last, text)
    else:
        _check_reach(kids[0], start + lo, dt, t_final, last, text)


def _horizon(node: Any) -> float:
    k = _kind(node)
    inner = max((_horizon(c) for c in _operands(node)), default=0.0)
    if k in ("Always", "Eventually", "Until"):
        return math.inf
    if k.startswith("Timed"):
        return float(node.end) + inner
    return inner


def parse_stl(text: str) -> StlSpec:
    """Parse ``text``; see :class:`StlSpec`."""
    if not isinstance(text, str) or not text.strip():
        raise InvalidCampaign("--spec must be a non-empty STL formula, e.g. "
                              "\"always(b_B_H >= 0)\"")
    return StlSpec(text)


# -- evaluation (rtamt's discrete-time semantics, vectorised) -----------------------------------
def _eval(node: Any, sig: Mapping[str, np.ndarray], dt: float) -> np.ndarray:
    k = _kind(node)
    kids: Callable[[int], np.ndarray] = lambda i: _eval(node.children[i], sig, dt)  # noqa: E731
    n = len(next(iter(sig.values())))
    if k == "Variable":
        return np.asarray(sig[node.var], dtype=float)
    if k == "Constant":
        return np.full(n, float(node.val))
    if k == "Predicate":
        a, b = kids(0), kids(1)
        op = node.operator.name
        if op in ("LESS", "LEQ"):
            return b - a
        if op in ("GREATER", "GEQ"):
            return a - b
        if op == "EQUAL":
            return -np.abs(a - b)
        return np.abs(a - b)  # NEQ
    if k == "Abs":
        return np.abs(kids(0))
    if k == "Sqrt":
        return np.sqrt(kids(0))
    if k == "Exp":
        return np.exp(kids(0))
    if k == "Neg":
        return -kids(0)
    if k in ("Addition", "Subtraction", "Multiplication", "Division"):
        a, b = kids(0), kids(1)
        return {"Addition": np.add, "Subtraction": np.subtract, "Multiplication": np.multiply,
                "Division": np.divide}[k](a, b)
    if k == "Conjunction":
        return np.minimum(kids(0), kids(1))
    if k == "Disjunction":
        return np.maximum(kids(0), kids(1))
    if k == "Implies":
        return np.maximum(-kids(0), kids(1))
    if k == "Iff":
        # (a -> b) and (b -> a), whose sign is the truth of a <-> b; rtamt's -|a - b| is never
        # > 0, so two true sides read as violated (a false counterexample, until 2026-12-24)
        a, b = kids(0), kids(1)
        return np.minimum(np.maximum(-a, b), np.maximum(a, -b))
    if k == "Always":
        return np.minimum.accumulate(kids(0)[::-1])[::-1]
    if k == "Eventually":
        return np.maximum.accumulate(kids(0)[::-1])[::-1]
    if k == "Until":
        return _until(kids(0), kids(1))
    lo, hi = _first_step(node.begin, dt), _last_step(node.end, dt)
    if k == "TimedAlways":
        return _window(kids(0), lo, hi, np.minimum, math.inf)
    if k == "TimedEventually":
        return _window(kids(0), lo, hi, np.maximum, -math.inf)
    return _timed_until(kids(0), kids(1), lo, hi)


#: Grid steps by which a bound may miss a grid point and still count as on it (float noise:
#: 0.3 / 0.001 = 299.99999999999994).
STEP_SLACK = 1e-6


def _first_step(v: Fraction | float, dt: float) -> int:
    """The first grid step at or after ``v`` s: a window [a:b] holds the grid points t with
    a <= t <= b (rounding to the nearest, until 2026-12-24, put t = 0.448 in [0:0.4475])."""
    return math.ceil(float(v) / dt - STEP_SLACK)


def _last_step(v: Fraction | float, dt: float) -> int:
    """The last grid step at or before ``v`` s."""
    return math.floor(float(v) / dt + STEP_SLACK)


def _window(a: np.ndarray, lo: int, hi: int, op: Any, empty: float) -> np.ndarray:
    """out[n] = op over a[n+lo .. n+hi] (indices past the end ignored; none: ``empty``)."""
    n = len(a)
    out = np.full(n, empty)
    if lo >= n or hi < lo:   # hi < lo: a window between two grid points holds none of them
        return out
    # no window reaches past the run's last point: the padding was hi - lo + 1 long whatever
    # the run (always[0:1e300] failed every simulation, always[0:5000] took 166 MB)
    hi = min(hi, n - 1)
    from scipy.ndimage import maximum_filter1d, minimum_filter1d

    w = hi - lo + 1
    padded = np.concatenate([a[lo:], np.full(w, empty)])
    isnan = np.isnan(padded)
    f = minimum_filter1d if op is np.minimum else maximum_filter1d
    # the filters are not NaN-safe (a NaN broke the running extremum of windows that do not
    # hold it: [nan, 1, nan, -1, 1] gave 1 for min over [-1, 1]), so a NaN enters as the
    # neutral value and the windows that hold one are made NaN after
    filt = f(np.where(isnan, empty, padded), size=w, origin=-(w // 2), mode="nearest")
    # a NaN in the window makes it NaN, as in the untimed operators (the filters skipped or
    # kept it by position: [1, 2, nan, 3] gave 1.0 under always[0:10], NaN under always)
    nan = maximum_filter1d(isnan.astype(float), size=w, origin=-(w // 2),
                           mode="nearest") > 0
    out[: n - lo] = np.where(nan, np.nan, filt)[: n - lo]
    return out


def _until(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """rho(a U b)[n] = max_{m>=n} min(b[m], min_{n<=j<m} a[j]), by its backward recursion."""
    n = len(a)
    out = np.empty(n)
    nxt = -math.inf
    for i in range(n - 1, -1, -1):  # numpy's min and max keep a NaN; Python's skip it
        # at the last sample a U b is b[i]: a[i] is in no window there (min(a, -inf) kept a
        # NaN of a[i], so the last point read NaN)
        nxt = float(np.maximum(b[i], np.minimum(a[i], nxt))) if i < n - 1 else float(b[i])
        out[i] = nxt
    return out


def _timed_until(a: np.ndarray, b: np.ndarray, lo: int, hi: int) -> np.ndarray:
    """rho(a U[lo,hi] b)[n] = max_{n+lo<=m<=n+hi} min(b[m], min_{n<=j<m} a[j])."""
    n = len(a)
    out = np.full(n, -math.inf)
    run = np.full(n, math.inf)  # min of a[n .. n+d-1]
    for d in range(min(hi, n - 1) + 1):
        if d >= lo:
            # rows n < N - d only: past the end there is no m (min(-inf, run) was NaN where
            # run held a NaN, a window no m reaches)
            out[: n - d] = np.maximum(out[: n - d], np.minimum(b[d:], run[: n - d]))
        ad = np.full(n, math.inf)
        ad[: n - d] = a[d:]
        run = np.minimum(run, ad)
    return out
