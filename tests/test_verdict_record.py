"""One verdict record for a predicate along a run, and the enums with a message (issue 12, 4)."""

from __future__ import annotations

import dataclasses
import enum
import json
import math
from pathlib import Path

import numpy as np
import pytest

from ci.gate import Check as GateCheck
from ci.gate import GateStatus
from edsr.properties import PROPERTIES, PropertyResult, speed_error_uub, trigger_promise
from edsr.scenario import load_scenario
from edsr.simulator import simulate
from edsr.trajectory import TERMINATIONS, Termination
from edsr.verdict import MessageEnum, Verdict
from verification.audit import AuditVerdict, audit_trajectory
from verification.audit import Check as AuditCheck
from verification.conditions import ConditionResult, uub

SCHEMAS = Path(__file__).resolve().parents[1] / "docs" / "schemas"
ENUMS = (Termination, GateStatus, AuditVerdict)


@pytest.fixture(scope="module")
def short_run():
    return simulate(load_scenario("paper", ["sim.t_final_s=0.2", "hdv.policy=constant"]), "edsr")


# --------------------------------------------------------------------------- the record


def test_the_four_records_are_one_verdict(short_run) -> None:
    import numpy as np

    prop = speed_error_uub(short_run)
    cond = uub(np.linspace(0, 1, 3), np.zeros(3), np.zeros(3), np.zeros(3), bound=1.0,
               t_settle_s=0.0)
    row = AuditCheck(name="x", held=True, source="eq1")
    gate = GateCheck(name="c[seed=0].safe", status="fail")
    for v in (prop, cond, row, gate):
        assert isinstance(v, Verdict)
        assert {f.name for f in dataclasses.fields(Verdict)} <= \
            {f.name for f in dataclasses.fields(v)}
    assert isinstance(prop, PropertyResult) and isinstance(cond, ConditionResult)
    assert (gate.held, gate.status) == (False, GateStatus.FAIL)  # held follows the status
    assert GateCheck(name="n", status="changed").held


def test_vacuous_is_an_explicit_field(short_run) -> None:
    # the run ends (0.2 s) before the UUB settling time: the property holds vacuously
    prop = speed_error_uub(short_run)
    assert prop.held and prop.vacuous and prop.margin == math.inf
    report = audit_trajectory(short_run)
    assert report.check("uub").vacuous
    assert not report.check("forward_invariance").vacuous
    out = json.loads(json.dumps(report.to_json()))
    assert {r["name"]: r["vacuous"] for r in out["conclusions"]}["uub"] is True


def test_every_vacuous_path_says_so(short_run) -> None:
    """Each property's "nothing to check" path sets ``vacuous`` (with margin inf): the gate
    fails a property that was judged and is now only vacuous, so a path that forgot the flag
    would hide that. trigger_promise's did until 2026-12-20."""
    late = trigger_promise(short_run, t_from_s=10.0)  # nothing at t >= 10 s in a 0.2 s run
    assert late.held and late.vacuous and late.margin == math.inf
    assert late.detail.startswith("vacuous:")
    for name, check in PROPERTIES.items():
        res = check(short_run)
        assert res.vacuous == res.detail.startswith("vacuous:"), (name, res.detail)


def test_the_audit_takes_vacuous_from_the_record_not_the_wording(monkeypatch) -> None:
    # a vacuous property whose detail does not start with "vacuous" is still vacuous
    from verification import audit

    p = PropertyResult(name="speed_error_uub", held=True, margin=math.inf, vacuous=True,
                       detail="nothing to check after the run's end")
    assert audit._from_property(p, name="uub", source="s").vacuous
    q = dataclasses.replace(p, vacuous=False, margin=1.0, detail="vacuous-looking text")
    assert not audit._from_property(q, name="uub", source="s").vacuous


@pytest.mark.parametrize("kwargs, message", [
    ({"held": True, "margin": -0.1}, "margin >= 0"),
    ({"held": True, "first_violation_t": 1.0}, "no violation time"),
    ({"held": False, "vacuous": True}, "a vacuous verdict holds"),
    # a vacuous verdict's margin is inf, and inf only a vacuous one's: the gate and the
    # audit read vacuity from either
    ({"held": True, "margin": math.inf}, "inf exactly when"),
    ({"held": True, "margin": 0.5, "vacuous": True}, "inf exactly when"),
    # a NaN margin compares False with everything, so "held" with it would say nothing
    ({"held": True, "margin": math.nan}, "margin >= 0"),
])
def test_a_contradictory_verdict_is_refused(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        Verdict(name="p", **kwargs)
    Verdict(name="p", held=False, margin=-0.1, first_violation_t=1.0)  # positive control


# --------------------------------------------------------------------------- the enums


def _without_message(cls: type[MessageEnum]) -> list[str]:
    return [m.value for m in cls if not m.message.strip()]


@pytest.mark.parametrize("cls", ENUMS)
def test_members_are_their_strings_and_carry_a_message(cls: type[MessageEnum]) -> None:
    assert issubclass(cls, enum.StrEnum)
    assert _without_message(cls) == []
    for m in cls:
        assert m == m.value and f"{m}" == m.value and str(m) == m.value
        assert json.dumps({"k": m}) == json.dumps({"k": m.value})
        assert cls(m.value) is m and hash(m) == hash(m.value)


def test_a_member_without_a_message_is_caught() -> None:
    class Planted(MessageEnum):
        GOOD = "good", "says what it means"
        BARE = "bare"

    assert _without_message(Planted) == ["bare"]


def test_the_enums_keep_the_old_values() -> None:
    assert TERMINATIONS == ("completed", "horizon", "qp_infeasible", "diverged", "stopped")
    assert GateStatus.values() == ("pass", "fail", "improved", "changed")
    assert AuditVerdict.values() == ("consistent", "theorem_counterexample",
                                     "assumption_violated", "inconclusive")


def _schema_enum(name: str, *path: str) -> set[str]:
    node = json.loads((SCHEMAS / f"{name}.schema.json").read_text())
    for key in path:
        node = node[key]
    return set(node["enum"])


def test_the_schemas_list_the_enum_values() -> None:
    assert _schema_enum("gate", "properties", "checks", "items", "properties", "status") == \
        set(GateStatus.values())
    assert _schema_enum("audit", "properties", "verdict") == set(AuditVerdict.values())


def test_a_trajectory_holds_a_termination_member(short_run) -> None:
    assert short_run.termination is Termination.HORIZON
    moved = dataclasses.replace(short_run, termination="stopped")  # plain strings convert
    assert moved.termination is Termination.STOPPED
    with pytest.raises(ValueError, match="bogus"):
        dataclasses.replace(short_run, termination="bogus")


@pytest.mark.parametrize("override", ["trigger.nu=[1.5, 3.0, 0.0, 4.8]",
                                      "trigger.w=[0.0, 0.2, 0.1, 1.0]"])
def test_a_zero_trigger_bound_promises_zero(override: str) -> None:
    """A component whose bound w_j or nu_j is 0 was divided by 1 instead, so the check was
    |e_j| <= 1 and passed (|e_dot_theta| reached 1.6e-3 against nu_theta = 0); eq21 fires at
    every sample there, treating 0 as a bound. Now |e_j| > 0 against 0 is a violation."""
    from edsr.controllers.repaired import REPAIR
    from edsr.scenario import load_scenario
    from edsr.simulator import simulate

    traj = simulate(load_scenario("paper_drivable", [*REPAIR, override]), "edsr", seed=0)
    res = trigger_promise(traj)
    assert not res.held and res.margin == -math.inf
    ok = simulate(load_scenario("paper_drivable", list(REPAIR)), "edsr", seed=0)
    assert trigger_promise(ok).held  # the control: the repair's own bounds hold


def test_eq18_holds_up_to_each_event_not_one_step_before_it(tmp_path) -> None:
    """The grid's last point before an event is one step (1 ms) before it; e's left limit at the
    event, ``e_pre``, ends the interval between the events. An HDV whose acceleration alternates
    +-1 m/s^2 each Ts makes |e_v| reach 0.05 m/s at each event and 0.049 on the grid: against
    w_v = 0.0495 the check passed at 0.99 x the bound (e_pre of event samples was left out)."""
    from edsr.scenario import load_scenario
    from edsr.simulator import simulate

    knots = [0.0] + [round(0.04 + 0.05 * k, 2) for k in range(79)]
    u = [1.0 if k % 2 == 0 else -1.0 for k in range(80)]
    path = tmp_path / "alternating.toml"
    path.write_text(
        f'[hdv]\npolicy = "scripted"\ndisturbance_hold = "zero"\nscript_knots_s = {knots}\n'
        f'script_u = {u}\nscript_phi = {[0.0] * 80}\n[estimator]\nheading_model = "zero"\n'
        '[attack]\nkind = "none"\n[sim]\nt_final_s = 4.0\nstop_on_completion = false\n'
        '[vehicles]\nA = [50.0, 4.0, 0.0, 30.0]\nB = [20.0, 0.0, 0.0, 30.0]\n'
        'H = [-40.0, 4.0, 0.0, 30.0]\nU = [200.0, 0.0, 0.0, 30.0]\n'
        '[trigger]\nw = [0.2, 0.1, 0.1, 0.0495]\nnu = [0.5, 0.2, 0.1, 2.5]\n')
    traj = simulate(load_scenario(str(path)), "edsr", seed=0)
    on_grid = np.abs(traj.e[:, 3]).max()
    at_events = np.abs(traj.e_pre[traj.triggered, 3]).max()
    assert on_grid < 0.0495 < at_events  # the case: only the left limits exceed w_v
    res = trigger_promise(traj)
    assert not res.held and res.margin < 0 and "e_v" in res.detail
    wide = load_scenario(str(path), ["trigger.w=[0.2, 0.1, 0.1, 0.06]"])
    assert trigger_promise(simulate(wide, "edsr", seed=0)).held  # the control
