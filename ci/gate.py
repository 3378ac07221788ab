"""The CI safety regression gate: did a change make safety worse?

Two kinds of checks, both plain functions of runs:

* **Pinned cases** (``[[case]]`` of ``ci/gate.toml``): every (case, seed) is simulated
  (:func:`edsr.simulator.simulate_many`) and its :func:`ci.baselines.outcome` is compared with
  the stored one. ``fail`` when the safety margin dropped by more than the tolerance, a safe
  run became unsafe, a completed run no longer completes, a property of
  :mod:`edsr.properties` that held now fails, or there are more infeasible QPs; ``improved``
  for the reverse (reported, never failing: record it with ``edsr gate --update``).
* **Corpus replays** (``[corpus] dirs``): every MCAP counterexample is re-simulated from its
  own metadata and compared bit for bit, exactly as ``edsr replay`` does
  (:func:`edsr.replay.rerun`). Bit-exact: ``pass``. Otherwise its safety margin
  on the re-run is compared with the recorded one: ``fail`` only if worse (a counterexample that
  still fails is not a regression), ``improved`` if better, ``changed`` if the run moved but its
  safety did not (re-record the file).

Example
-------
>>> from ci.config import load_config
>>> report = run_gate(load_config())          # doctest: +SKIP
>>> report.verdict, report.failed             # doctest: +SKIP
('pass', 0)
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from edsr.errors import EdsrError
from edsr.properties import PROPERTIES
from edsr.simulator import simulate_many
from edsr.trajectory import Termination
from edsr.verdict import MessageEnum, Verdict

from .baselines import outcome, read_baselines, stored, write_baselines
from .config import Case, GateConfig, Tolerances
from .errors import BaselineError


class GateStatus(MessageEnum):
    """The status of one gate check; each member's ``message`` says what to do about it."""

    PASS = "pass", "as in the baseline (within the tolerance)"
    FAIL = "fail", ("a regression: the gate fails; fix the change, or record an intended one "
                    "with `edsr gate --update`")
    IMPROVED = "improved", ("better than the baseline: reported, passes; record it with "
                            "`edsr gate --update`")
    CHANGED = "changed", ("a pinned run or a corpus file no longer reproduces its record but "
                          "its safety is the same: reported, passes (fails with --strict); "
                          "record it with `edsr gate --update` or re-record the file "
                          "(docs/GATE.md)")


STATUSES = GateStatus.values()
#: The order in which the gate's summaries (stderr table, report page) show the statuses.
DISPLAY_ORDER = (GateStatus.PASS, GateStatus.IMPROVED, GateStatus.CHANGED, GateStatus.FAIL)
UPDATE_HINT = ("if the change is intended, record it with `edsr gate --update` and commit "
               "ci/baselines.json (docs/GATE.md)")


@dataclass(frozen=True, slots=True, kw_only=True)
class Check(Verdict):
    """One line of the gate's report: an :class:`edsr.verdict.Verdict` with a status against
    the baseline.

    Attributes
    ----------
    name
        ``<case>[seed=<s>].<metric>`` for a pinned run, ``<case>.definition`` for a case's
        definition, the file's path (relative to the gate's root) for a replayed MCAP file.
    status
        A :class:`GateStatus`: ``pass``, ``fail`` (a regression: the gate fails), ``improved``
        (better than the baseline: reported, passes) or ``changed`` (a pinned run's record or a
        corpus file no longer reproduces but its safety margin is the same: reported,
        passes). With ``strict`` (:func:`run_gate`) neither of the last two passes.
    held
        Derived from the status: False only for ``fail`` (not an argument).
    old, new
        The baseline (or recorded) value and the value now.
    detail
        One line for a human: what changed and by how much.
    kind
        ``"case"`` or ``"corpus"``.
    case, seed, metric
        Which pinned run and metric (None for corpus checks).
    """

    held: bool = field(default=True, init=False)
    status: GateStatus
    old: Any = None
    new: Any = None
    kind: str = "case"
    case: str | None = None
    seed: int | None = None
    metric: str | None = None

    def __post_init__(self) -> None:
        if self.status not in STATUSES:   # GateStatus() would raise too, less helpfully
            raise ValueError(f"status must be one of {STATUSES}, got status={self.status!r}")
        object.__setattr__(self, "status", GateStatus(self.status))
        object.__setattr__(self, "held", self.status != GateStatus.FAIL)
        Verdict.__post_init__(self)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict for ``--json``."""
        return {"name": self.name, "status": self.status.value, "old": self.old, "new": self.new,
                "detail": self.detail, "kind": self.kind, "case": self.case,
                "seed": self.seed, "metric": self.metric, "vacuous": self.vacuous}


@dataclass(frozen=True, slots=True, kw_only=True)
class GateReport:
    """Every check of one gate run and its verdict.

    Attributes
    ----------
    checks
        In order: pinned cases (config order, seeds ascending), then corpus files.
    wall_s
        Wall time of the whole gate.
    config, baselines
        The files used.
    updated
        True when ``--update`` rewrote the baselines.
    stale
        Case names in the baselines that the config no longer lists (reported, not failing).
    runs
        Closed-loop runs simulated (pinned runs plus corpus replays).
    """

    checks: tuple[Check, ...]
    wall_s: float
    config: str
    baselines: str
    updated: bool = False
    stale: tuple[str, ...] = ()
    runs: int = 0

    def count(self, status: GateStatus) -> int:
        """Number of checks with this status."""
        return sum(1 for c in self.checks if c.status == status)

    def summary(self) -> list[tuple[str, list[int]]]:
        """Per pinned case (config order), then ``"corpus replays"`` if there are any: the
        number of checks of each status in :data:`DISPLAY_ORDER` (the summary table's rows)."""
        cases: dict[str, Counter[GateStatus]] = {}
        corpus: Counter[GateStatus] = Counter()
        for c in self.checks:
            if c.kind == "case":
                cases.setdefault(str(c.case), Counter())[c.status] += 1
            else:
                corpus[c.status] += 1
        rows = [(name, [cnt[s] for s in DISPLAY_ORDER]) for name, cnt in cases.items()]
        if corpus:
            rows.append(("corpus replays", [corpus[s] for s in DISPLAY_ORDER]))
        return rows

    @property
    def failed(self) -> int:
        return self.count(GateStatus.FAIL)

    @property
    def improved(self) -> int:
        return self.count(GateStatus.IMPROVED)

    @property
    def verdict(self) -> GateStatus:
        """``"fail"`` when any check failed, else ``"pass"``."""
        return GateStatus.FAIL if self.failed else GateStatus.PASS

    def hint(self) -> str | None:
        """What to do next (None when everything simply passed)."""
        failed = [c for c in self.checks if c.status == GateStatus.FAIL]
        if failed and all(c.metric == "kernel_parity" for c in failed):
            return ("the two kernels disagree: a bug in code only one of them runs; fix it "
                    "(`edsr gate --update` refuses to store two kernels apart), or, where the "
                    "run amplifies rounding, set kernel_parity_rel with the reason (docs/GATE.md)")
        if failed:
            return ("a regression: fix the change, or, if the new behaviour is intended and "
                    "reviewed, " + UPDATE_HINT.removeprefix("if the change is intended, ")
                    + (" (a kernel_parity failure is never recorded: fix the kernel)"
                       if any(c.metric == "kernel_parity" for c in failed) else ""))
        if self.improved or self.count(GateStatus.CHANGED):
            moved = self.improved + self.count(GateStatus.CHANGED)
            return f"{moved} check(s) moved without failing: " + UPDATE_HINT
        return None

    def to_dict(self) -> dict[str, Any]:
        """The ``edsr gate --json`` object."""
        return {"verdict": self.verdict.value, "checks": [c.to_dict() for c in self.checks],
                "improved": self.improved, "failed": self.failed,
                "changed": self.count(GateStatus.CHANGED), "passed": self.count(GateStatus.PASS),
                "runs": self.runs, "wall_s": self.wall_s, "config": self.config,
                "baselines": self.baselines, "updated": self.updated,
                "stale_baselines": list(self.stale), "hint": self.hint()}


@dataclass(frozen=True, slots=True, kw_only=True)
class RunFailure:
    """A pinned run that raised instead of returning a trajectory (a regression)."""

    message: str


# --------------------------------------------------------------------------- running the cases


def _one(case: Case, seed: int) -> dict[str, Any] | RunFailure:
    try:
        return simulate_many([(case.resolved, seed)], controller=case.controller,
                             reduce=outcome)[0]
    except Exception as exc:  # a controller that crashes is a finding, not a gate error
        return RunFailure(message=f"{type(exc).__name__}: {exc}")


def run_cases(cases: Sequence[Case], *, workers: int = 1
              ) -> dict[str, dict[int, dict[str, Any] | RunFailure]]:
    """Simulate every (case, seed) and reduce each run to its :func:`ci.baselines.outcome`.

    Cases that share a controller go through one :func:`edsr.simulator.simulate_many` call (one
    process pool when ``workers > 1``). If that call raises, the group is re-run one run at a
    time so that only the runs that fail become :class:`RunFailure` entries.

    Returns
    -------
    dict
        ``{case name: {seed: outcome dict or RunFailure}}``.
    """
    out: dict[str, dict[int, dict[str, Any] | RunFailure]] = {c.name: {} for c in cases}
    groups: dict[str, list[Case]] = {}
    for c in cases:
        groups.setdefault(c.controller, []).append(c)
    for controller, group in groups.items():
        jobs = [(c, s) for c in group for s in c.seeds]
        try:
            results: list[Any] = simulate_many([(c.resolved, s) for c, s in jobs],
                                               controller=controller, workers=workers,
                                               reduce=outcome)
        except Exception:
            results = [_one(c, s) for c, s in jobs]
        for (c, s), res in zip(jobs, results, strict=True):
            out[c.name][s] = res
    return out


# --------------------------------------------------------------------------- comparing outcomes


def _worst(m: dict[str, Any]) -> tuple[str, float]:
    mins = {f"b_{k}": v for k, v in m["min_barrier_by_pair"].items()}
    mins |= m["min_barrier_other"]
    name = min(mins, key=lambda k: mins[k] if not math.isnan(mins[k]) else -math.inf)
    return name, mins[name]


def _moved(old: dict[str, Any], new: dict[str, Any], tol: Tolerances, *,
           down: bool) -> list[str]:
    """Constraints whose minimum dropped (``down``) or rose by more than the tolerance."""
    def flat(m: dict[str, Any]) -> dict[str, float]:
        return {f"b_{k}": v for k, v in m["min_barrier_by_pair"].items()} | \
            dict(m["min_barrier_other"])

    o, n = flat(old), flat(new)
    rows = []
    for k in o:
        if k not in n:
            continue
        d = n[k] - o[k]
        if math.isnan(d) or (d < -tol.allowed(o[k]) if down else d > tol.allowed(o[k])):
            rows.append((d if not math.isnan(d) else -math.inf, k))
    rows.sort(reverse=not down)
    return [f"{k} {o[k]:.5g}->{n[k]:.5g}" for _, k in rows[:4]]


def _fmt(v: float) -> str:
    return f"{v:.6g}"


def compare_outcome(case: str, seed: int, old: dict[str, Any], new: dict[str, Any],
                    tol: Tolerances) -> list[Check]:
    """The checks of one pinned run against its baseline.

    Parameters
    ----------
    case, seed
        Which run (for the check names).
    old, new
        The stored and the current :func:`ci.baselines.outcome`.
    tol
        Tolerances on the safety margin.

    Returns
    -------
    list of Check
        ``safety_robustness``, ``safe``, ``completed``, ``qp_infeasible``, ``qp_failures``
        (when both records have it), one ``property:<name>`` per property, and
        ``reproduces`` (every stored value, within :data:`REPRODUCE_REL`).
    """
    label = f"{case}[seed={seed}]"

    def check(metric: str, status: GateStatus, o: Any, n: Any, detail: str,
              vacuous: bool = False) -> Check:
        return Check(name=f"{label}.{metric}", status=status, old=o, new=n, detail=detail,
                     case=case, seed=seed, metric=metric, vacuous=vacuous)

    checks: list[Check] = []
    r0, r1 = old["safety_robustness"], new["safety_robustness"]
    allowed = tol.allowed(r0)
    (w0, v0), (w1, v1) = _worst(old), _worst(new)
    down, up = _moved(old, new, tol, down=True), _moved(old, new, tol, down=False)
    if math.isnan(r1) or r1 < r0 - allowed:
        checks.append(check("safety_robustness", GateStatus.FAIL, r0, r1,
                            f"decreased by {r0 - r1:.4g} (tolerance {allowed:.2g}): worst "
                            f"{w1}={v1:.4g}, was {w0}={v0:.4g}"
                            + (f"; lower: {', '.join(down)}" if down else "")))
    elif r1 > r0 + allowed:
        checks.append(check("safety_robustness", GateStatus.IMPROVED, r0, r1,
                            f"increased by {r1 - r0:.4g}: worst {w1}={v1:.4g}, was "
                            f"{w0}={v0:.4g}" + (f"; higher: {', '.join(up)}" if up else "")))
    else:
        checks.append(check("safety_robustness", GateStatus.PASS, r0, r1,
                            f"{_fmt(r1)} within {allowed:.2g} of the baseline (worst {w1})"
                            + (f"; other constraints lower: {', '.join(down)}" if down else "")))

    safe0, safe1 = r0 >= 0, r1 >= 0
    fi = new["properties"].get("forward_invariance", {}).get("detail", "")
    if safe0 and not safe1:
        checks.append(check("safe", GateStatus.FAIL, True, False,
                            f"was safe (min barrier {r0:.4g}), now unsafe: {fi}"))
    elif safe1 and not safe0:
        checks.append(check("safe", GateStatus.IMPROVED, False, True,
                            f"was unsafe (min barrier {r0:.4g}), now safe ({r1:.4g})"))
    else:
        checks.append(check("safe", GateStatus.PASS, safe0, safe1,
                            "safe" if safe1 else f"still unsafe, as in the baseline ({w1})"))

    c0, c1 = old["completed"], new["completed"]
    how = (f"was {old['termination']} at t={old['t_end']:.3f}s, now {new['termination']} at "
           f"t={new['t_end']:.3f}s")
    if c0 and not c1:
        checks.append(check("completed", GateStatus.FAIL, True, False,
                            f"no longer completes: {how}"))
    elif c1 and not c0:
        checks.append(check("completed", GateStatus.IMPROVED, False, True,
                            f"now completes: {how}"))
    else:
        checks.append(check("completed", GateStatus.PASS, c0, c1,
                            f"{new['termination']} (as before)"
                            if old["termination"] == new["termination"] else how))

    q0, q1 = old["qp_infeasible"], new["qp_infeasible"]
    # unusable solves of any kind (a solver failure, a misreported verdict): a record without
    # them (hand-written) is judged on qp_infeasible alone
    f0, f1 = old.get("qp_failures"), new.get("qp_failures")
    if q1 > q0:
        checks.append(check("qp_infeasible", GateStatus.FAIL, q0, q1,
                            f"{q1} infeasible QPs, baseline {q0} ({new['qp_solves']} solves)"))
    elif q1 < q0 and f0 is not None and f1 is not None and f1 >= f0:
        # not an improvement: as many solves are unusable, under another status
        # (misreported_infeasible, max_iter, ...); the qp_failures row judges them
        checks.append(check("qp_infeasible", GateStatus.PASS, q0, q1,
                            f"{q1} infeasible QPs, baseline {q0}, but as many unusable solves "
                            f"or more ({f1}, baseline {f0}): their status moved"))
    elif q1 < q0:
        checks.append(check("qp_infeasible", GateStatus.IMPROVED, q0, q1,
                            f"{q1} infeasible QPs, baseline {q0} ({new['qp_solves']} solves)"))
    else:
        checks.append(check("qp_infeasible", GateStatus.PASS, q0, q1, f"{q1} infeasible QPs"))
    if f0 is not None and f1 is not None:
        how = (f"{f1} unusable solves, baseline {f0} ({new['qp_solves']} solves; infeasible, "
               "a solver failure, or a verdict edsr.qp.checks contradicted)")
        checks.append(check("qp_failures", GateStatus.FAIL if f1 > f0 else
                            GateStatus.IMPROVED if f1 < f0 else GateStatus.PASS, f0, f1,
                            how if f1 != f0 else f"{f1} unusable solves"))

    for name in (*PROPERTIES, *(k for k in new["properties"] if k not in PROPERTIES)):
        if name not in new["properties"]:
            continue
        p1 = new["properties"][name]
        p0 = old["properties"].get(name)
        metric = f"property:{name}"
        # a property's margin is inf exactly when it held vacuously (edsr.verdict.Verdict)
        vac1 = p1["margin"] == math.inf
        if p0 is None:
            checks.append(check(metric, GateStatus.PASS, None, p1["held"],
                                "not in the baseline (pin it with `edsr gate --update`)",
                                vacuous=vac1))
        elif p0["held"] and not p1["held"]:
            checks.append(check(metric, GateStatus.FAIL, True, False, f"held, now violated: "
                                                             f"{p1['detail']}"))
        elif vac1 and p0["margin"] != math.inf:
            # judged in the baseline (held or violated), no longer judged: a check that cannot
            # fail is neither a pass nor an improvement
            was = "held" if p0["held"] else "violated"
            checks.append(check(metric, GateStatus.FAIL, p0["margin"], p1["margin"],
                                f"{was} (margin {p0['margin']:.4g}), now only vacuously: "
                                f"{p1['detail']}"))
        elif p1["held"] and not p0["held"]:
            checks.append(check(metric, GateStatus.IMPROVED, False, True,
                                f"was violated, now holds: {p1['detail']}"))
        elif p1["held"] and p0["margin"] == math.inf and not vac1:
            checks.append(check(metric, GateStatus.IMPROVED, p0["margin"], p1["margin"],
                                f"held vacuously, now judged and holds: {p1['detail']}"))
        else:
            checks.append(check(metric, GateStatus.PASS, p0["held"], p1["held"],
                                ("holds" if p1["held"] else "violated, as in the baseline")
                                + f" (margin {p1['margin']:.4g})", vacuous=vac1))
    # reproduces: every stored value given back. The checks above judge safety and pass a run
    # whose behaviour moved without losing any (the event count, the trigger, a margin going
    # up); this row reports such a move as changed, naming the first values that moved, so a
    # refactor that claims bit-exactness is held to it (--strict fails it). old / new: how
    # many stored values differ from the baseline.
    moved = _differences(old, stored(new))
    detail = (f"{len(moved)} stored value(s) moved: " + "; ".join(moved[:4]) if moved
              else "every stored value reproduced")
    checks.append(check("reproduces", GateStatus.CHANGED if moved else GateStatus.PASS, 0,
                        len(moved), detail))
    return checks


#: Relative difference up to which two stored floats of a pinned run are the same value. Runs
#: are bit-exact on one machine; this only forgives a last-bit difference of another libm.
REPRODUCE_REL = 1e-9
#: Absolute difference (the stored value's units: m, m/s, s, or none) up to which two stored
#: floats are the same value: a margin that is a cancellation near 0 (``1 - |gamma_hat| /
#: exp(rho_hat)`` with the two nearly equal) carries the last bit of its operands, which a
#: relative test cannot forgive. numpy's vectorised ``exp`` differs in the last bit between
#: CPUs: on an AMD EPYC with AVX-512 (2026-12-24) it differed from the C library's ``exp`` at
#: 492 of the 11 902 values of one pinned run, and that run's margin came out 4.44e-16, where
#: the baseline (another machine; and this one with ``math.exp``) has 5.55e-16. No value a bug
#: moves is this small.
REPRODUCE_ABS = 1e-12


def _differences(old: Any, new: Any, where: str = "", *,
                 rel: float = REPRODUCE_REL) -> list[str]:
    """``where: old -> new`` for every value of ``old`` (a stored baseline record: termination,
    steps, QP counts, every barrier's minimum, eps range, each property's margin) that ``new``
    does not reproduce; floats within ``rel`` (relative, default :data:`REPRODUCE_REL`) or
    :data:`REPRODUCE_ABS` (absolute) are the same value."""
    if isinstance(old, dict):
        if not isinstance(new, dict):
            return [f"{where}: {old!r} -> {new!r}"]
        out: list[str] = []
        for k, v in old.items():
            key = f"{where}.{k}" if where else str(k)
            out += (_differences(v, new[k], key, rel=rel) if k in new
                    else [f"{key}: missing now"])
        return out
    if isinstance(old, list | tuple):
        if not isinstance(new, list | tuple) or len(new) != len(old):
            return [f"{where}: {old!r} -> {new!r}"]
        return [d for i, (a, b) in enumerate(zip(old, new, strict=True))
                for d in _differences(a, b, f"{where}[{i}]", rel=rel)]
    if isinstance(old, float) and isinstance(new, int | float) and not isinstance(new, bool):
        same = (old == new or (math.isnan(old) and math.isnan(new))
                or abs(old - new) <= max(rel * max(abs(old), abs(new)), REPRODUCE_ABS))
        return [] if same else [f"{where}: {old:.10g} -> {new:.10g}"]
    same_type = isinstance(old, bool) == isinstance(new, bool)
    return [] if same_type and old == new else [f"{where}: {old!r} -> {new!r}"]


def compare_case(case: Case, baseline: dict[str, Any] | None,
                 results: dict[int, dict[str, Any] | RunFailure],
                 tol: Tolerances) -> list[Check]:
    """Every check of one pinned case: its definition, then each seed's run."""
    if baseline is None:
        return [Check(name=f"{case.name}.baseline", status=GateStatus.FAIL, case=case.name,
                      metric="baseline",
                      detail=f"no baseline for case {case.name!r}; a new case needs "
                             "`edsr gate --update` (then commit ci/baselines.json)")]
    checks: list[Check] = []
    spec = case.spec()
    if baseline["spec"] != spec:
        checks.append(Check(name=f"{case.name}.definition", status=GateStatus.FAIL,
                            old=baseline["spec"], new=spec, case=case.name,
                            metric="definition",
                            detail="the case's scenario/controller/overrides differ from the "
                                   "ones its baselines were written for; "
                                   + UPDATE_HINT))
    for seed in case.seeds:
        res = results[seed]
        base = baseline["seeds"].get(seed)
        if isinstance(res, RunFailure):
            checks.append(Check(name=f"{case.name}[seed={seed}].run", status=GateStatus.FAIL,
                                case=case.name, seed=seed, metric="run",
                                detail=f"the run raised: {res.message}"))
        elif base is None:
            checks.append(Check(name=f"{case.name}[seed={seed}].baseline", status=GateStatus.FAIL,
                                case=case.name, seed=seed, metric="baseline",
                                new=res["safety_robustness"],
                                detail="no baseline for this seed; " + UPDATE_HINT))
        else:
            checks.extend(compare_outcome(case.name, seed, base, res, tol))
    return checks


def kernel_parity_checks(config: GateConfig,
                         results: dict[str, dict[int, dict[str, Any] | RunFailure]]
                         ) -> list[Check]:
    """One ``kernel_parity`` check per seed of each reference-kernel case: this run's outcome
    must be the same record as the same seed's on a fast twin (:meth:`ci.config.GateConfig.
    kernel_twins`; :func:`_differences`, at the case's ``kernel_parity_rel`` or
    :data:`REPRODUCE_REL`; termination, counts and verdicts exactly). The baselines check each
    kernel against itself only; this is what catches a bug in code one kernel runs and the
    other does not, even on the ``--update`` that would have stored it. A seed no fast case
    runs fails (there is nothing to compare it with); a seed on which either run raised is
    left to its ``run`` check."""
    checks: list[Check] = []
    for case in config.cases:
        if case.resolved.sim.kernel != "reference":
            continue
        twins = config.kernel_twins(case)
        rel = REPRODUCE_REL if case.kernel_parity_rel is None else case.kernel_parity_rel
        for seed in case.seeds:
            name = f"{case.name}[seed={seed}].kernel_parity"
            ref = results[case.name][seed]
            twin = twins.get(seed)
            if twin is None:
                checks.append(Check(
                    name=name, status=GateStatus.FAIL, case=case.name, seed=seed,
                    metric="kernel_parity",
                    detail=f"no fast-kernel case runs seed {seed} of this scenario and "
                           "controller, so the kernels cannot be compared; add the same case "
                           "without sim.kernel=reference (or this seed to it)"))
                continue
            fast = results[twin.name][seed]
            if isinstance(fast, RunFailure) or isinstance(ref, RunFailure):
                continue
            diffs = _differences(stored(fast), stored(ref), rel=rel)
            detail = (f"the same outcome as {twin.name!r} on the fast kernel (floats within "
                      f"{rel:g} relative)" if not diffs else
                      f"differs from {twin.name!r} on the fast kernel ({twin.name} -> "
                      f"reference): {'; '.join(diffs[:4])}"
                      + (f"; and {len(diffs) - 4} more" if len(diffs) > 4 else "")
                      + "; a bug in code only one kernel runs, or a run that amplifies "
                        "rounding (then set kernel_parity_rel, with the reason)")
            checks.append(Check(name=name, status=GateStatus.FAIL if diffs else GateStatus.PASS,
                                old=fast["safety_robustness"], new=ref["safety_robustness"],
                                case=case.name, seed=seed, metric="kernel_parity",
                                detail=detail))
    return checks


# --------------------------------------------------------------------------- corpus replays


def _safety_margin_upto(traj: Any, n: int | None) -> float:
    """Safety margin over the first ``n`` grid points (all when None), NaN as -inf; -inf
    for a whole run that diverged (never safe, as :func:`edsr.run_margins.safety_margin`)."""
    if n is None and traj.diverged:
        return -math.inf
    vals = [float(b[:n].min()) if b[:n].size else math.inf for b in traj.barriers().values()]
    r = min(vals)
    return -math.inf if any(math.isnan(v) for v in vals) else r


def replay_check(path: Path, tol: Tolerances, *, name: str | None = None) -> Check:
    """Replay one corpus MCAP file (as ``edsr replay``) and judge it.

    The scenario, controller and seed come from the file's ``edsr.run`` metadata; the re-run is
    compared bit for bit by :func:`edsr.replay.rerun` (a salvaged or stopped file
    is compared as a prefix). When it does not reproduce, the safety margin of the re-run
    (over the recorded horizon) is compared with the recorded one.

    Parameters
    ----------
    path
        The MCAP file.
    tol
        Tolerances on the safety margin.
    name
        The check's name (default: the path).

    Before the robustness comparison, the HDV disturbance samples of the two runs are compared:
    they are a pure function of the seed and the ``[hdv]`` section (drawn up front by
    :class:`edsr.hdv.HdvDriver`), so a difference there means the metadata does not describe the
    records (edited metadata, or changed random streams) and the file fails as inconsistent.

    Returns
    -------
    Check
        ``pass`` (bit-exact), ``fail`` (unreadable, inconsistent, safety worse than recorded,
        or recorded safe and now unsafe, by any amount),
        ``improved`` (safer than recorded) or ``changed`` (moved, as safe as recorded).
    """
    from edsr.recording import load_run
    from edsr.replay import rerun

    label = name or str(path)

    def check(status: GateStatus, old: Any, new: Any, detail: str) -> Check:
        return Check(name=label, status=status, old=old, new=new, detail=detail,
                     kind="corpus", metric="replay")

    try:
        rf = load_run(path, allow_partial=True)
    except EdsrError as exc:
        return check(GateStatus.FAIL, None, None, f"cannot be read: {exc}")
    rec = rf.trajectory
    r_rec = _safety_margin_upto(rec, None)
    what = f"{rec.controller} seed {rec.seed}"
    if "example" in rf.extra:
        what = f"{rf.extra['example']}, {what}"
    if not rf.intact or rec.termination == Termination.STOPPED:
        # a prefix says nothing of the rest of the run: a counterexample cut before its unsafe
        # instant passed as "reproduced, safe as recorded" until 2026-12-24
        kind = "a salvaged prefix" if not rf.intact else "a stopped run"
        return check(GateStatus.FAIL, r_rec, None,
                     f"{what}: {kind} ({rec.t.shape[0]} grid points to t={rec.t[-1]:.3f}s), "
                     "not a whole run; the corpus replays whole runs: re-record it with "
                     "`edsr simulate --mcap` or remove it (docs/GATE.md)")
    try:
        new, cmp, _ = rerun(rf)
    except Exception as exc:  # an unknown controller or a crash is a regression of the corpus
        return check(GateStatus.FAIL, r_rec, None, f"{what}: re-simulation raised "
                                          f"{type(exc).__name__}: {exc}")
    verdict = "unsafe" if r_rec < 0 else "safe"
    if cmp["reproduced"]:
        return check(GateStatus.PASS, r_rec, r_rec,
                     f"{what}: reproduced bit-exactly ({cmp['compared_points']} grid points); "
                     f"safety robustness {_fmt(r_rec)} ({verdict}, as recorded)")
    k = min(rec.steps, new.steps)
    drawn = np.flatnonzero((rec.disturbance[:k] != new.disturbance[:k]).any(axis=1))
    if drawn.size:  # a pure function of (seed, [hdv]): the dynamics cannot explain it
        return check(GateStatus.FAIL, r_rec, None,
                     f"{what}: the file's metadata does not match its records: the HDV "
                     f"disturbance drawn for seed {rec.seed} differs from the recorded one from "
                     f"sample k={int(drawn[0])} (the seed or [hdv] section was edited, or the "
                     "random streams changed); re-record or remove the file (docs/GATE.md)")
    r_new = _safety_margin_upto(new, None)
    allowed = tol.allowed(r_rec)
    where = (f"differs in {', '.join(cmp['mismatched']) or 'length'}"
             + (f", first state difference at t={cmp['first_diff_t']:.3f}s"
                if cmp["first_diff_t"] is not None else "")
             + f", max |state diff| {cmp['max_abs_state_diff']:.3g}")
    head = f"{what}: no longer reproduces ({where}); safety robustness {_fmt(r_rec)} -> " \
           f"{_fmt(r_new)}"
    if math.isnan(r_new) or r_new < r_rec - allowed:
        return check(GateStatus.FAIL, r_rec, r_new, f"{head}: worse than recorded (tolerance "
                                           f"{allowed:.2g})")
    if r_rec >= 0 > r_new:  # as the pinned runs' `safe` row: crossing 0 is never noise
        return check(GateStatus.FAIL, r_rec, r_new, f"{head}: was safe as recorded, now unsafe "
                                           f"(a drop inside the tolerance {allowed:.2g})")
    if r_new > r_rec + allowed or r_rec < 0 <= r_new:  # crossing 0 upwards too: safe now
        fixed = " - the counterexample no longer fails" if r_rec < 0 <= r_new else ""
        return check(GateStatus.IMPROVED, r_rec, r_new,
                     f"{head}: safer than recorded{fixed}; re-record or retire the file "
                     "(docs/GATE.md)")
    return check(GateStatus.CHANGED, r_rec, r_new,
                 f"{head}: as safe as recorded; re-record the file (docs/GATE.md)")


# --------------------------------------------------------------------------- the gate


def _update_checks(cases: Iterable[Case], old: dict[str, Any],
                   results: dict[str, dict[int, Any]], tol: Tolerances) -> list[Check]:
    checks = []
    for case in cases:
        prev = old.get(case.name)
        for seed in case.seeds:
            res = results[case.name][seed]
            base = None if prev is None else prev["seeds"].get(seed)
            if base is None:
                note = "new baseline"
            else:
                moved = [c for c in compare_outcome(case.name, seed, base, res, tol)
                         if c.status != GateStatus.PASS]
                note = ("unchanged" if not moved else "replaces the previous baseline: "
                        + ", ".join(f"{c.metric} {c.status}" for c in moved))
            checks.append(Check(name=f"{case.name}[seed={seed}].baseline", status=GateStatus.PASS,
                                old=None if base is None else base["safety_robustness"],
                                new=res["safety_robustness"], case=case.name, seed=seed,
                                metric="baseline", detail=f"written: {note}"))
    return checks


def _strictly(c: Check) -> Check:
    """A check that moved without failing, failed (``--strict``); others as they are."""
    if c.status not in (GateStatus.IMPROVED, GateStatus.CHANGED):
        return c
    return replace(c, status=GateStatus.FAIL,
                   detail=f"strict: {c.status.value}, not reproduced: {c.detail}")


def run_gate(config: GateConfig, *, update: bool = False,
             progress: Callable[[str], None] | None = None,
             strict: bool | None = None) -> GateReport:
    """Run the whole gate: pinned cases against their baselines, then the corpus replays.

    Parameters
    ----------
    config
        From :func:`ci.config.load_config`.
    update
        Rewrite ``config.baselines`` from this run instead of comparing (refused, with failing
        checks, if a pinned run raised). Corpus files are replayed and judged either way,
        ``strict`` included.
    progress
        Called with a one-line status as the gate moves on (for ``edsr gate``'s log lines).
    strict
        Fail every check that moved without failing (``improved``, ``changed``): each pinned
        run and corpus file must reproduce its record. Default: ``config.strict``.

    Returns
    -------
    GateReport

    Raises
    ------
    BaselineError
        ``update`` is False and the baselines file is missing or unreadable.
    """
    wall0 = time.perf_counter()
    if update:
        try:
            old = read_baselines(config.baselines)
        except BaselineError:
            old = {}
    else:
        old = read_baselines(config.baselines)
    runs = sum(len(c.seeds) for c in config.cases)
    say = progress or (lambda status: None)
    say(f"simulating {runs} pinned runs of {len(config.cases)} cases")
    results = run_cases(config.cases, workers=config.workers)
    checks: list[Check] = []
    crashed = [Check(name=f"{c.name}[seed={s}].run", status=GateStatus.FAIL, case=c.name, seed=s,
                     metric="run", detail=f"the run raised: {r.message}")
               for c in config.cases for s, r in results[c.name].items()
               if isinstance(r, RunFailure)]
    written = False
    parity = kernel_parity_checks(config, results)
    apart = [c for c in parity if c.status == GateStatus.FAIL]
    if update and (crashed or apart):
        checks.extend(crashed + apart)   # nothing is written: a baseline must be one model
    elif update:
        write_baselines(config.baselines,
                        {c.name: {"spec": c.spec(), "seeds": results[c.name]}
                         for c in config.cases})
        written = True
        checks.extend(_update_checks(config.cases, old, results, config.tolerances))
    else:
        for c in config.cases:
            checks.extend(compare_case(c, old.get(c.name), results[c.name], config.tolerances))
    if written or not update:
        checks.extend(parity)
    corpus = config.corpus_files()
    for i, path in enumerate(corpus):
        say(f"{runs} pinned runs done; replaying corpus file {i + 1}/{len(corpus)}")
        checks.append(replay_check(path, config.tolerances, name=config.relative(path)))
    runs += len(corpus)  # GateReport.runs: the pinned runs and the corpus replays
    if config.strict if strict is None else strict:
        # once --update wrote the baselines, the pinned rows are the record just written; the
        # corpus is judged as without --update (strict skipped it there until 2026-12-25)
        checks = [_strictly(c) if not written or c.kind == "corpus" else c for c in checks]
    names = {c.name for c in config.cases}
    stale = () if written else tuple(n for n in old if n not in names)
    return GateReport(checks=tuple(checks), wall_s=time.perf_counter() - wall0,
                      config=str(config.path), baselines=str(config.baselines),
                      updated=written, stale=stale, runs=runs)
