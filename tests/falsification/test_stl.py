"""STL requirements: the built-in objectives equal their STL forms, rtamt agrees, bad input."""

from __future__ import annotations

import glob
import json
import logging
import math
import re
import threading
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner

from edsr.recording import load_run
from edsr.run_margins import safety_margin, uub_margin
from falsification.cli import falsify
from falsification.errors import InvalidCampaign, InvalidSpace
from falsification.objectives import BARRIER_NAMES
from falsification.spaces import space_from_dict
from falsification.stl import SIGNALS, _window, import_rtamt, parse_stl, signals

CORPUS = sorted(glob.glob(str(Path(__file__).parents[2] / "property_tests/corpus/*.mcap")))
DOC = Path(__file__).parents[2] / "docs" / "FALSIFICATION.md"

SAFETY_STL = "always(" + " and ".join(
    f"({'b_' + b.replace('-', '_') if '-' in b else b} >= 0)" for b in BARRIER_NAMES) + ")"


def _uub_stl(bound: float, t_settle: float) -> str:
    return (f"always[{t_settle}:1000]((abs(eps_A) <= {bound}) and (abs(eps_B) <= {bound}))")


@pytest.fixture(scope="module")
def runs() -> list:  # type: ignore[type-arg]
    assert len(CORPUS) >= 10
    return [load_run(p).trajectory for p in CORPUS]


def test_safety_equals_its_stl_form_on_recorded_runs(runs: list) -> None:  # type: ignore[type-arg]
    spec = parse_stl(SAFETY_STL)
    assert len(spec.part_names) == len(BARRIER_NAMES)
    signs = set()
    for traj in runs:
        assert spec.robustness(traj) == safety_margin(traj)
        signs.add(math.copysign(1, safety_margin(traj)))
    assert signs == {-1.0, 1.0}  # the corpus holds safe and unsafe runs


@pytest.mark.parametrize(("bound", "t_settle"), [(5.0, 2.0), (1.0, 0.5), (5.0, 10.0)])
def test_uub_equals_its_stl_form_on_recorded_runs(runs: list, bound: float,  # type: ignore[type-arg]
                                                  t_settle: float) -> None:
    spec = parse_stl(_uub_stl(bound, t_settle))
    for traj in runs:
        ref = uub_margin(traj, bound=bound, t_settle=t_settle)
        # a vacuous uub (+inf: the run ended before t_settle) is +inf in STL too (it was
        # skipped, and hid a run of one grid point read at t = 0)
        assert spec.robustness(traj) == pytest.approx(ref, rel=0, abs=1e-12)


FORMULAS = [
    "always((b_B_H >= 0) and (v_max_A >= 0) and (lane_lo_B >= 0))",
    "always[0.05:0.3](abs(eps_B) <= 5)",
    "eventually[0.01:0.2](y_B >= 0.1)",
    "(v_B > 20) until[0.01:0.05] (y_B > 0.05)",
    "(v_B > 28) until (x_B > 40)",
    "not(always(gamma_A < 0.5)) -> eventually(u_applied_A - u_s_A > 0.1)",
    "always[20:30](v_A >= 0)",
    "eventually(phi_B * 2 + u_H / 3 >= 0.1) or (rho_hat_A == 1)",
    # rtamt gives a <-> b the robustness -|a - b|, never > 0 (two true sides "violated"); the
    # suite's is (a -> b) and (b -> a), which is what rtamt is asked here
    ("always((theta_B <= 0.2) <-> (gamma_hat_B > -1))",
     "always(((theta_B <= 0.2) -> (gamma_hat_B > -1)) and ((gamma_hat_B > -1) -> "
     "(theta_B <= 0.2)))"),
    "always[0.0:0.0995](v_B >= 28)",   # bounds off the grid: rtamt takes multiples only
    "eventually((v_B > 24.5) and (y_B > 0.3))",   # one part: eventually does not distribute
]


@pytest.mark.parametrize("text", FORMULAS)
def test_agrees_with_rtamt_on_a_recorded_run(text: str | tuple[str, str],
                                             runs: list) -> None:  # type: ignore[type-arg]
    """rtamt's own (slow) discrete-time evaluator is the oracle, on a 0.4 s prefix (given the
    formula, or where the suite departs from rtamt, the formula the suite means)."""
    text, oracle = (text, text) if isinstance(text, str) else text
    if oracle.startswith("always[0.0:0.0995]"):
        oracle = "always[0.0:0.099](v_B >= 28)"   # the grid points 0 <= t <= 0.0995 s
    rtamt = import_rtamt()
    traj = runs[4]  # DAQP_NUMERICAL-baseline: a 5 s run
    n = 400
    sig = {k: v[:n] for k, v in signals(traj).items()}
    ref_spec = rtamt.StlDiscreteTimeSpecification()
    for name in SIGNALS:
        ref_spec.declare_var(name, "float")
    ref_spec.spec = oracle
    ref_spec.set_sampling_period(0.001, "s", 0.2)
    ref_spec.parse()
    ref = ref_spec.evaluate({"time": (np.arange(n) * 0.001).tolist(),
                             **{k: v.tolist() for k, v in sig.items()}})[0][1]
    from falsification.stl import _eval, _parse

    ours = min(float(_eval(node, sig, 0.001)[0]) for node, _ in _parse(text))
    assert ours == pytest.approx(ref, rel=1e-12, abs=1e-12)


def test_parts_are_the_top_level_conjuncts(runs: list) -> None:  # type: ignore[type-arg]
    traj = runs[2]
    whole = parse_stl("always((b_B_H >= 0) and (v_min_B >= 0)) and eventually(y_B > 1)")
    assert whole.part_names == ("always((b_B_H >= 0))", "always((v_min_B >= 0))",
                                "eventually((y_B > 1))")
    singles = [parse_stl(t).robustness(traj) for t in
               ("always(b_B_H >= 0)", "always(v_min_B >= 0)", "eventually(y_B > 1)")]
    assert whole.parts(traj) == tuple(singles)
    assert whole.robustness(traj) == min(singles)


@pytest.mark.parametrize(("lo", "hi"), [(0, 0), (0, 4), (3, 9), (2, 40), (45, 60)])
def test_window_matches_brute_force(lo: int, hi: int) -> None:
    a = np.random.default_rng(lo + hi).normal(size=50)
    for op, empty in ((np.minimum, math.inf), (np.maximum, -math.inf)):
        ref = [op.reduce(a[i + lo:i + hi + 1]) if i + lo < 50 else empty for i in range(50)]
        assert np.array_equal(_window(a, lo, hi, op, empty), np.array(ref))


def test_signals_are_documented_and_all_present(runs: list) -> None:  # type: ignore[type-arg]
    table = set(re.findall(r"^\| `([a-z_A-Z]+)` \|", DOC.read_text(), flags=re.M))
    missing = [s for s in SIGNALS if s not in table]
    assert not missing, f"docs/FALSIFICATION.md's signal table lacks {missing}"
    sig = signals(runs[0])
    assert set(sig) == set(SIGNALS)
    assert all(len(v) == len(runs[0].t) and np.isfinite(v).all() for v in sig.values())


@pytest.mark.parametrize(("text", "needle"), [
    ("always(b_B_H >= ", "does not parse"),
    ("always(speed_B >= 0)", "unknown signal 'speed_B'"),
    ("historically(v_B >= 0)", "not supported"),
    ("  ", "non-empty"),
    # each of these was an internal error or a meaningless search (exit 3 OverflowError; every
    # simulation failing on a broadcast; robustness +inf over an empty window; -inf at once)
    ("eventually[0:1e400](v_B >= 0)", "must be finite seconds with 0 <= a <= b"),
    ("always[-1:2](v_B >= 0)", "must be finite seconds with 0 <= a <= b"),
    ("always[2:1](v_B >= 0)", "must be finite seconds with 0 <= a <= b"),
    # the second bound's unit was not looked at: [0s:400ms] ran as [0:400] s (helper 36)
    ("always[0s:400ms](eps_A <= 0)", "write time bounds in seconds"),
    ("always[0:500ms](eps_A <= 0)", "write time bounds in seconds"),
    ("always((v_B >= 1e400) and (x_B >= 0))", "the constant inf is not a finite number"),
    ("always(v_B >= -1e400)", "the constant -inf is not a finite number"),
])
def test_bad_stl_is_rejected_naming_the_spec(text: str, needle: str) -> None:
    with pytest.raises(InvalidCampaign, match=re.escape(needle)) as info:
        parse_stl(text)
    assert repr(text) in str(info.value) or not text.strip()


def test_bad_stl_on_the_cli_exits_2(tmp_path: Path) -> None:
    res = CliRunner().invoke(falsify, ["--controller", "edsr", "--spec", "always(b_B_H >= ",
                                       "--out", str(tmp_path / "x"), "--json"])
    assert res.exit_code == 2
    err = json.loads(res.stdout)["error"] if res.stdout.strip() else {"message": res.stderr}
    assert "always(b_B_H >= " in err["message"] and "does not parse" in err["message"]
    assert "Traceback" not in res.output


@pytest.mark.parametrize("text", ["", "   "])
def test_an_empty_spec_on_the_cli_exits_2(tmp_path: Path, text: str) -> None:
    """``--spec ""`` ran the safety objective, exit 0 (and cleared a space file's spec)."""
    out = tmp_path / "x"
    res = CliRunner().invoke(falsify, ["--controller", "edsr", "--spec", text, "--budget", "2",
                                       "--out", str(out), "--json"])
    assert res.exit_code == 2, res.output
    err = json.loads(res.stdout)["error"]
    assert err["field"] == "--spec" and "is empty" in err["message"]
    assert not out.exists()


def test_stl_bounds_that_are_fine_are_accepted() -> None:
    assert parse_stl("always[1:1](v_B >= 0)").horizon_s == 1.0
    assert parse_stl("eventually[0:2.5](v_B >= -1e300)").horizon_s == 2.5


def test_a_horizon_no_run_can_have_is_bad_input_before_any_run(tmp_path: Path) -> None:
    """``always[0:1e30]`` sets the run's horizon (the requirement is the whole objective), and
    no run may have 1e33 integration steps: every simulation used to fail, exit 3 after the
    campaign started. Now it is exit 2 naming --spec, with nothing written."""
    out = tmp_path / "x"
    res = CliRunner().invoke(falsify, ["--controller", "baseline", "--spec",
                                       "always[0:1e30](v_B >= 0)", "--out", str(out), "--json"])
    assert res.exit_code == 2, res.output
    err = json.loads(res.stdout)["error"]
    assert err["field"] == "--spec" and "a run lasts at most 10000 s" in err["message"]
    assert not out.exists()


def test_space_file_spec_is_checked_and_used(tmp_path: Path) -> None:
    base = {"dims": {"eta_A": [0.0, 1.0]}, "overrides": ["attack.eta=[{eta_A},0.0]"]}
    with pytest.raises(InvalidSpace, match="spec"):
        space_from_dict({**base, "spec": "always(nope >= 0)"}, source="s.toml")
    space = space_from_dict({**base, "spec": "always(v_max_A >= 0)"}, source="s.toml")
    assert space.spec == "always(v_max_A >= 0)"
    assert space.to_dict()["spec"] == space.spec


def test_stl_campaign_on_the_cli(tmp_path: Path) -> None:
    """--spec replaces the default objective; a requirement every run breaks is falsified at
    the first simulation, one no run breaks never is."""
    args = ["paper_drivable", "--controller", "baseline", "--optimizer", "random", "--budget",
            "3", "--json"]
    res = CliRunner().invoke(falsify, [*args, "--spec", "always(v_B <= 0)",
                                       "--out", str(tmp_path / "f")])
    assert res.exit_code == 1, res.output
    data = json.loads(res.stdout)
    assert data["objective"] == "" and data["spec"] == "always(v_B <= 0)"
    assert data["sims_median"] == 1.0
    res = CliRunner().invoke(falsify, [*args, "--spec", "always(v_B >= -1)",
                                       "--out", str(tmp_path / "s")])
    assert res.exit_code == 0, res.output



def test_the_counterexample_file_is_the_run_the_requirement_judged(tmp_path: Path) -> None:
    from edsr.replay_cli import replay

    res = CliRunner().invoke(falsify, [
        "safe", "--controller", "edsr", "--optimizer", "random", "--budget", "2", "--json",
        "--spec", "always[0:2.6](y_B <= 1)", "--out", str(tmp_path / "d")])
    assert res.exit_code == 1, res.output
    (path,) = json.loads(res.stdout)["counterexamples"]
    run = load_run(path)
    assert run.trajectory.t_end == pytest.approx(2.6) and run.trajectory.completed is False
    assert run.extra["robustness"] == parse_stl("always[0:2.6](y_B <= 1)").robustness(
        run.trajectory)
    assert CliRunner().invoke(replay, [path, "--json"]).exit_code == 0


@pytest.mark.parametrize(("text", "horizon"), [
    ("always[0:2](v_B >= 0)", 2.0),
    ("eventually[1:3](always[0:1](y_B > 1)) and always[0:0.5](x_B > 0)", 4.0),
    ("(v_B > 1) until[0.5:1.5] (y_B > 1)", 1.5),
    ("always(v_B >= 0)", math.inf),
    ("always[0:2](eventually(y_B > 1))", math.inf),
    ("v_B >= 0", 0.0),
])
def test_horizon(text: str, horizon: float) -> None:
    assert parse_stl(text).horizon_s == horizon


def test_a_deadline_requirement_sets_the_horizon_it_needs() -> None:
    """On `safe` the lane change completes at ~2 s and the run stops there, so a requirement on
    [2.5, 3] s would be vacuous (+inf); the objective runs to 3 s instead, no --set needed."""
    from edsr.scenario import load_scenario
    from falsification.objectives import make_objective
    from falsification.spaces import get_space

    safe = load_scenario("safe")
    space = get_space("eq30").bind(safe)
    point = space.from_unit([0.0] * space.dim)  # no attack
    spec = "always[2.5:3](y_B >= 3)"
    own = make_objective("", space=space, scenario=safe, controller="edsr", stl=spec)
    sc = own.scenario_for(point)
    assert sc.sim.t_final_s == 3.0 and sc.sim.stop_on_completion is False
    assert math.isfinite(own(point, seed=0))
    # the control: with another term beside it, the scenario's own horizon stays
    both = make_objective("feasible", space=space, scenario=safe, controller="edsr", stl=spec)
    assert both.scenario_for(point) == space.scenario_at(point, safe)
    assert both.parts(point, seed=0)[-1] == math.inf


def test_a_run_of_one_grid_point_has_no_samples_in_a_later_window() -> None:
    """A run that ends at t = 0 (the baseline on `unsafe`) has one grid point, for which the
    grid step was taken as 1 s: always[0.2:1.5] read the t = 0 sample (-0.83, a false
    counterexample, exit 1) where the window holds nothing (+inf), and uub's STL form gave
    -4 where uub is vacuous (+inf)."""
    from edsr.scenario import load_scenario
    from edsr.simulator import simulate

    traj = simulate(load_scenario("unsafe"), "baseline", seed=0)
    assert len(traj.t) == 1
    assert parse_stl("always[0.2:1.5](b_B_H >= 0)").robustness(traj) == math.inf
    assert parse_stl("eventually[0.3:1](v_A >= 100)").robustness(traj) == -math.inf
    uub = parse_stl("always[0.3:1000]((abs(eps_A) <= 1) and (abs(eps_B) <= 1))")
    assert uub.robustness(traj) == uub_margin(traj, bound=1.0, t_settle=0.3) == math.inf


def test_held_inputs_belong_to_the_sample_whose_rows_they_are() -> None:
    """Grid row n holds sample n // M's input. Found by comparing float times, rows 150, 300,
    600, ... (where k * 0.05 rounds above n * 0.001) got the previous sample's: on this run
    always[0:0.15](u_s_A >= 0.33) passed (0.0197) where u_s_A[3] falsifies it (-0.0251)."""
    from edsr.scenario import load_scenario
    from edsr.simulator import simulate

    traj = simulate(load_scenario("paper_drivable"), "baseline", seed=1)
    m = traj.scenario.sim.inner_steps
    sig = signals(traj)
    k = np.minimum(np.arange(len(traj.t)) // m, len(traj.sample_t) - 1)
    assert (sig["u_s_A"] == traj.u_s[k, 0]).all() and (sig["phi_H"] == traj.xi_h[k, 1]).all()
    got = parse_stl("always[0:0.15](u_s_A >= 0.33)").robustness(traj)
    assert got == pytest.approx(float(traj.u_s[:4, 0].min()) - 0.33)


def test_a_nan_in_a_timed_window_is_nan_as_in_the_untimed_operators() -> None:
    """scipy's window filters skipped or kept a NaN by its position, and ``until``'s Python
    min/max skipped it: always[0:10] of [1, 2, nan, 3] was 1.0 where always is NaN."""
    import math

    from falsification.stl import _until, _window

    a = np.array([1.0, 2.0, np.nan, 3.0, 4.0])
    assert np.isnan(_window(a, 0, 10, np.minimum, math.inf)[0])
    assert np.isnan(_window(a, 0, 10, np.maximum, -math.inf)[0])
    assert _window(a, 0, 1, np.minimum, math.inf)[0] == 1.0  # a window without it
    assert np.isnan(_until(np.array([1.0, np.nan, 1.0]), np.array([-1.0, -1.0, 2.0]))[0])


def _one(text: str, sig: dict, dt: float = 0.001) -> float:  # type: ignore[type-arg]
    from falsification.stl import _eval, _parse

    return min(float(_eval(node, sig, dt)[0]) for node, _ in _parse(text))


def test_iff_has_the_sign_of_its_truth(runs: list) -> None:  # type: ignore[type-arg]
    """x_A >= 50 and x_B >= 20 over the run: both sides of the iff are true at every point,
    and -|a - b| (rtamt's) said -33.6, a false counterexample end to end (helper 36)."""
    traj = runs[4]
    both_true = parse_stl("always((x_A >= 0) <-> (x_B >= 0))").robustness(traj)
    assert both_true == pytest.approx(min(signals(traj)["x_B"].min(),
                                          signals(traj)["x_A"].min()))
    assert both_true > 0
    assert parse_stl("always((x_A >= 0) <-> (x_B < 0))").robustness(traj) < 0
    sig = {k: np.zeros(3) for k in SIGNALS}
    sig["x_A"], sig["x_B"] = np.array([-1.0, 2.0, -3.0]), np.array([-4.0, 5.0, -6.0])
    assert _one("(x_A >= 0) <-> (x_B >= 0)", sig) == 1.0   # both false: true by 1


def test_a_nan_spoils_only_the_windows_that_hold_it() -> None:
    """scipy's filters are not NaN-safe: [nan, 1, nan, -1, 1] gave +1 for the window
    [-1, 1] (nested, the sign flipped against the equivalent flat formula)."""
    a = np.array([math.nan, 1.0, math.nan, -1.0, 1.0])
    out = _window(a, 0, 3, np.minimum, math.inf)
    assert np.isnan(out[:3]).all() and out[3] == -1.0 and out[4] == 1.0
    sig = {k: np.zeros(5) for k in SIGNALS}
    sig["x_A"] = a
    nested = _one("always[0.003:0.003](always[0:0.003](x_A >= 0))", sig)
    assert nested == _one("always[0.003:0.006](x_A >= 0)", sig) == -1.0
    rng = np.random.default_rng(5)
    for _ in range(300):   # against brute force, NaN and +-inf included
        b = rng.choice([math.nan, math.inf, -math.inf, 0.5, -0.5, 2.0], size=12)
        lo, hi = sorted(rng.integers(0, 14, size=2))
        for op, empty in ((np.minimum, math.inf), (np.maximum, -math.inf)):
            ref = [op.reduce(b[i + lo:i + hi + 1]) if i + lo < 12 else empty
                   for i in range(12)]
            np.testing.assert_array_equal(_window(b, lo, hi, op, empty), np.array(ref))


def test_a_window_holds_the_grid_points_between_its_bounds() -> None:
    """Bounds were rounded to the nearest grid point: always[0:0.4475] read t = 0.448."""
    sig = {k: np.zeros(600) for k in SIGNALS}
    sig["eps_A"] = np.where(np.arange(600) >= 448, 1.0, -1.0)
    for b in (0.4475, 0.4479, 0.447):
        assert _one(f"always[0:{b}](eps_A <= 0)", sig) == 1.0
        assert _one(f"eventually[0:{b}](eps_A > 0)", sig) == -1.0
    assert _one("always[0:0.448](eps_A <= 0)", sig) == -1.0
    assert _one("always[0.3:0.448](eps_A <= 0)", sig) == -1.0   # 0.3 / 0.001 = 299.99...
    assert _one("always[0.4481:0.4489](eps_A <= 0)", sig) == math.inf   # no grid point
    assert _one("eventually[0.4481:0.4489](eps_A > 0)", sig) == -math.inf


def test_robustness_is_nan_whatever_the_order_of_the_parts(runs: list) -> None:  # type: ignore[type-arg]
    traj = runs[4]
    for text in ("always(x_A <= 0) and always(sqrt(eps_A) >= 0)",
                 "always(sqrt(eps_A) >= 0) and always(x_A <= 0)"):
        assert math.isnan(parse_stl(text).robustness(traj))


# -- one boolean formula, every character read (a probe by helper 53) ---------------------------
NOT_ONE_FORMULA = [
    # rtamt reads each of these as a file of statements and kept the last formula only: the
    # first requirement was dropped without a word (exit 0 where it alone gives exit 1)
    ("always(v_B <= 0) always(v_B >= -1)", "holds 2 formulas; join them with `and`"),
    ("always(v_B <= 0)\nalways(v_B >= -1)", "holds 2 formulas; join them with `and`"),
    ("out = always(v_B >= 0)", "`out = always(v_B >= 0)` is an assignment"),
    ("input float v_B\nalways(v_B >= 0)", "`input float v_B` is a declaration"),
    ("const float c = 5\nalways(v_B >= c)", "`const float c = 5` is a declaration"),
]
NOT_BOOLEAN = [
    # a raw signal was scored as robustness: x_A "passes" by x_A metres
    ("v_B", "`v_B` is a value, not a requirement"),
    ("v_B + 1", "`(v_B + 1)` is a value, not a requirement"),
    ("always(v_B)", "the operand `v_B` of always is a value, not a formula"),
    ("not v_B", "the operand `v_B` of not is a value, not a formula"),
    ("x_A >= 0 and y_B", "the operand `y_B` of and is a value, not a formula"),
    ("(v_B > 0) until y_B", "the operand `y_B` of until is a value, not a formula"),
    # parsed as ((0 <= v_B) <= 40): the robustness of a number against a robustness
    ("always(0 <= v_B <= 40)", "comparisons do not chain: write `(a <= x) and (x <= b)`"),
    ("(v_B >= 0) + 1 >= 0", "the operand `(v_B >= 0)` of + is a formula, not a value"),
    ("abs(v_B >= 0) <= 1", "the operand `(v_B >= 0)` of abs is a formula, not a value"),
]


@pytest.mark.parametrize(("text", "needle"), NOT_ONE_FORMULA + NOT_BOOLEAN)
def test_a_spec_is_one_boolean_formula_over_arithmetic_values(text: str, needle: str) -> None:
    with pytest.raises(InvalidCampaign, match=re.escape(needle)) as info:
        parse_stl(text)
    assert repr(text) in str(info.value)


def test_a_chained_comparison_gave_a_false_pass(runs: list) -> None:  # type: ignore[type-arg]
    """``always(40 <= v_B <= 50)`` scored +60 on this run, where the range it means is broken
    (-15.7): the chain is refused now, and the conjunction is what it means."""
    traj = next(r for p, r in zip(CORPUS, runs, strict=True) if p.endswith("MINIMAL-edsr.mcap"))
    assert parse_stl("always((40 <= v_B) and (v_B <= 50))").robustness(traj) < 0
    with pytest.raises(InvalidCampaign, match="do not chain"):
        parse_stl("always(40 <= v_B <= 50)")


@pytest.mark.parametrize(("text", "char"), [
    ("always(v_B >= \u2212100)", "'\u2212' (U+2212)"),   # a typographic minus, from a PDF
    ("always(v_B >= 0 ?)", "'?' (U+003F)"),
])
def test_a_character_outside_the_grammar_is_refused_in_silence(
        text: str, char: str, capsys: pytest.CaptureFixture[str]) -> None:
    """antlr's lexer dropped it with a "token recognition error" on stderr: v_B >= -100 was
    judged as v_B >= 100 (a false counterexample, exit 1)."""
    with pytest.raises(InvalidCampaign, match=re.escape(char)) as info:
        parse_stl(text)
    assert repr(text) in str(info.value) and "does not parse" in str(info.value)
    out, err = capsys.readouterr()
    assert "token recognition" not in out + err and not err.strip()


def test_two_formulas_or_a_foreign_character_on_the_cli_exit_2(tmp_path: Path) -> None:
    args = ["paper_drivable", "--controller", "baseline", "--optimizer", "random", "--budget",
            "2", "--json"]
    for text, needle in (("always(v_B <= 0) always(v_B >= -1)", "holds 2 formulas"),
                         ("always(v_B >= \u2212100)", "U+2212")):
        out = tmp_path / "o"
        res = CliRunner().invoke(falsify, [*args, "--spec", text, "--out", str(out)])
        assert res.exit_code == 2, res.output
        err = json.loads(res.stdout)["error"]
        assert err["field"] == "--spec" and needle in err["message"]
        assert "token recognition" not in res.stderr and not out.exists()


def _space_file_spec_error(tmp_path: Path, spec_line: str, budget: int) -> dict[str, str]:
    """``edsr falsify --space`` of a one-dimension space file whose first line is
    ``spec_line``: its exit must be 2; returns the JSON error."""
    path = tmp_path / "sp.toml"
    path.write_text(spec_line + 'overrides = ["attack.eta=[{eta_A},0.0]"]\n[dims.eta_A]\n'
                    "low = 0.0\nhigh = 1.0\n")
    res = CliRunner().invoke(falsify, ["paper_drivable", "--controller", "baseline", "--space",
                                       str(path), "--budget", str(budget), "--json",
                                       "--out", str(tmp_path / "o")])
    assert res.exit_code == 2, res.output
    return dict(json.loads(res.stdout)["error"])


def test_a_space_file_spec_of_two_formulas_names_spec(tmp_path: Path) -> None:
    """A TOML multi-line string holds two formulas naturally; the first was dropped."""
    err = _space_file_spec_error(
        tmp_path, 'spec = """\nalways(v_B <= 0)\nalways(v_B >= -1)\n"""\n', budget=2)
    assert err["field"] == "spec" and "holds 2 formulas" in err["message"]


@pytest.mark.parametrize(("text", "needle"), [
    # the JSON error's field was the file's name (sp.toml), not its key
    ("spec = 'always(v_B >= 0'\n", "does not parse"),
    # spec = "" meant "no spec" (the safety objective, exit 0) where --spec "" is refused
    ("spec = ''\n", "is empty"),
    ("spec = '  '\n", "is empty"),
])
def test_a_bad_space_file_spec_is_exit_2_naming_spec(tmp_path: Path, text: str,
                                                      needle: str) -> None:
    path = tmp_path / "sp.toml"
    path.write_text(text + 'overrides = ["attack.eta=[{eta_A},0.0]"]\n[dims.eta_A]\n'
                    'low = 0.0\nhigh = 1.0\n')
    out = tmp_path / "o"
    res = CliRunner().invoke(falsify, ["paper_drivable", "--controller", "baseline", "--space",
                                       str(path), "--budget", "2", "--json", "--out", str(out)])
    assert res.exit_code == 2, res.output
    err = json.loads(res.stdout)["error"]
    assert err["field"] == "spec" and needle in err["message"] and "sp.toml" in err["message"]
    assert not out.exists()


# -- windows longer than the run ------------------------------------------------------------------
def test_a_window_longer_than_the_run_costs_the_run() -> None:
    """np.full(hi - lo + 1): always[0:1e300] beside --objective feasible failed every
    simulation (exit 3, "Maximum allowed dimension exceeded"); always[0:5000] took 166 MB."""
    a = np.array([3.0, -1.0, 2.0, math.nan, 5.0])
    for hi in (10**303, 5_000_000, 4):
        got = _window(a, 0, hi, np.minimum, math.inf)
        assert np.isnan(got[:4]).all() and got[4] == 5.0
        assert _window(a[:3], 1, hi, np.maximum, -math.inf).tolist() == [2.0, 2.0, -math.inf]
    assert _window(a, 10**303, 10**304, np.minimum, math.inf).tolist() == [math.inf] * 5


def test_a_huge_window_beside_another_term_is_judged_on_the_run(tmp_path: Path) -> None:
    res = CliRunner().invoke(falsify, [
        "paper_drivable", "--controller", "baseline", "--optimizer", "random", "--budget", "2",
        "--json", "--objective", "feasible", "--spec", "always[0:1e300](v_B >= 0)",
        "--out", str(tmp_path / "o")])
    assert res.exit_code in (0, 1), res.output   # judged (the baseline's QP fails: -1)
    data = json.loads(res.stdout)
    assert data["failed_sims"] == 0 and data["first_error"] is None
    assert data["best_robustness"] == -1.0


# -- until at the last sample ---------------------------------------------------------------------
def test_a_nan_left_of_until_at_the_last_sample_is_outside_every_window() -> None:
    """At the last sample a U b is b: a NaN in a there is in no window (it was NaN)."""
    from falsification.stl import _until

    assert _until(np.array([1.0, np.nan]), np.array([-1.0, 2.0])).tolist() == [1.0, 2.0]
    assert _until(np.array([np.nan]), np.array([-3.0])).tolist() == [-3.0]
    got = _until(np.array([np.nan, 1.0]), np.array([-1.0, 2.0]))
    assert np.isnan(got[0]) and got[1] == 2.0


# -- signals and their sources (plants no test caught) ---------------------------------------------
def test_every_signal_is_its_source_on_an_attacked_run() -> None:
    """Each signal against the trajectory field it names, on a run where A and B differ and
    the compensation differs from the attack (A's and B's columns swapped, or gamma read for
    gamma_hat, passed every test)."""
    from edsr.scenario import load_scenario
    from edsr.simulator import simulate

    traj = simulate(load_scenario("paper_drivable", ["attack.eta=[0.8,0.0]",
                                                     "sim.t_final_s=1.0"]), "edsr", seed=0)
    sig = signals(traj)
    m = traj.scenario.sim.inner_steps
    k = np.minimum(np.arange(len(traj.t)) // m, len(traj.sample_t) - 1)
    want: dict[str, np.ndarray] = {}
    for i, c in enumerate("AB"):
        want[f"eps_{c}"] = traj.x[:, i, 3] - traj.scenario.cav.v_desired_mps
        want[f"u_s_{c}"], want[f"phi_{c}"] = traj.u_s[k, i], traj.phi[k, i]
        for name in ("gamma", "gamma_hat", "u_applied", "rho_hat"):
            want[f"{name}_{c}"] = getattr(traj, name)[:, i]
    for i, v in enumerate("ABHU"):
        for j, s in enumerate(("x", "y", "theta", "v")):
            want[f"{s}_{v}"] = traj.x[:, i, j]
    want["u_H"], want["phi_H"] = traj.xi_h[k, 0], traj.xi_h[k, 1]
    for b, arr in traj.barriers().items():
        from edsr.recording import barrier_field

        want[barrier_field(b)] = arr
    assert set(want) == set(SIGNALS)
    for name, ref in want.items():
        np.testing.assert_array_equal(sig[name], ref, err_msg=name)
    # the run tells the columns apart, and the compensation from the attack
    for name in ("eps", "gamma", "gamma_hat", "u_applied", "rho_hat", "u_s", "phi"):
        assert not np.array_equal(sig[f"{name}_A"], sig[f"{name}_B"]), name
    assert not np.array_equal(traj.gamma_hat[:, 0], traj.gamma[:, 0])


def test_eventually_of_a_conjunction_is_one_part(runs: list) -> None:  # type: ignore[type-arg]
    """``eventually`` does not distribute over ``and``: split, eventually(p and q) read as
    eventually(p) and eventually(q), a false pass where p and q never hold together."""
    text = "eventually((v_B > 24.5) and (y_B > 0.3))"
    spec = parse_stl(text)
    assert spec.part_names == ("eventually(((v_B > 24.5) and (y_B > 0.3)))",)
    traj = runs[4]   # B is fast early and far up late: never both
    sig = signals(traj)
    ref = float(np.max(np.minimum(sig["v_B"] - 24.5, sig["y_B"] - 0.3)))
    assert spec.robustness(traj) == ref < 0
    split = min(float(np.max(sig["v_B"] - 24.5)), float(np.max(sig["y_B"] - 0.3)))
    assert split > 0   # split, it passed


def test_a_nan_barrier_is_minus_infinity_in_stl() -> None:
    """A 0/0 ellipse barrier is violated, as the safety objective says (NaN read +inf)."""
    from edsr.scenario import load_scenario
    from edsr.simulator import simulate

    traj = simulate(load_scenario("paper", ["vehicles.A=[10.0, 4.0, 0.0, 1e-200]",
                                            "cav.v_min=1e-300"]), "edsr", seed=0)
    assert math.isnan(traj.barriers()["A-H"][0]) and not traj.diverged
    assert signals(traj)["b_A_H"][0] == -math.inf
    assert parse_stl(SAFETY_STL).robustness(traj) == -math.inf == safety_margin(traj)


def test_a_horizon_between_samples_is_rounded_up_to_a_sample() -> None:
    """always[0:0.0995] needs the run to reach 0.0995 s: 0.1 s with 0.05 s samples (rounded
    down, 0.05 s, the window's last grid points were never simulated)."""
    from edsr.scenario import load_scenario
    from falsification.objectives import make_objective
    from falsification.spaces import get_space

    sc = load_scenario("paper_drivable")
    space = get_space("eq30").bind(sc)
    point = space.from_unit([0.0] * space.dim)
    assert sc.sim.ts_s == 0.05
    own = make_objective("", space=space, scenario=sc, controller="edsr",
                         stl="always[0:0.0995](v_B >= 0)")
    assert own.scenario_for(point).sim.t_final_s == pytest.approx(0.1)


def test_a_nan_left_of_a_timed_until_past_the_run_is_outside_every_window() -> None:
    """A candidate m past the run's end is no candidate: min(-inf, NaN) made it NaN when
    a[N-1] is NaN, though no window a[n .. m-1] with m < N holds it (found by the probe's
    brute-force checker, beside item 6)."""
    from falsification.stl import _timed_until

    got = _timed_until(np.array([1.0, 1.0, np.nan]), np.array([-1.0, 2.0, -1.0]), 1, 5)
    assert got.tolist() == [1.0, -1.0, -math.inf]
    assert np.isnan(_timed_until(np.array([np.nan, 1.0]), np.array([0.0, 2.0]), 1, 1)[0])


def test_robustness_zero_is_a_pass_and_is_documented(runs: list) -> None:  # type: ignore[type-arg]
    """Strict comparisons score as non-strict ones and ``!==`` is never negative; the docs say
    so (a requirement of ``!==`` can never be falsified)."""
    sig = {k: np.zeros(3) for k in SIGNALS}
    assert _one("always(v_B > 0)", sig) == _one("always(v_B >= 0)", sig) == 0.0
    assert parse_stl("always(v_B !== 25)").robustness(runs[4]) >= 0
    section = DOC.read_text().split("## STL requirements", 1)[1].split("\n## ", 1)[0]
    assert "**Robustness 0 is a pass.**" in section and "`a !== b`" in section


# -- rtamt's doubled operands (a probe by helper 81) -----------------------------------------------
@pytest.mark.parametrize(("text", "nodes", "value"), [
    ("v_B" + " + v_B" * 12 + " >= 0", 27, 13.0),        # 13 signals, 12 sums, 0, >=
    ("not " * 12 + "(v_B >= 0)", 15, 1.0),                # 12 nots, v_B, 0, >=
    ("always(" + " + ".join(f"abs(eps_A - {i})" for i in range(12)) + " <= 100)", 62,
     100.0 - sum(abs(1 - i) for i in range(12))),
])
def test_parsing_visits_each_operand_once(text: str, nodes: int, value: float,
                                          monkeypatch: pytest.MonkeyPatch) -> None:
    """rtamt 0.4's ``Addition`` and ``Neg`` list their operands twice in ``children``; the
    checks and labels walked ``children``, so each ``+`` or ``not`` doubled the walk: 16 of
    them took 23 s to parse, 18 52 s (2^N visits; a requirement with 24 terms would parse for
    hours, before any simulation). Counted, not timed: the type check visits each node once."""
    import falsification.stl as stl

    calls = 0
    real = stl._check_types

    def counting(*a: Any, **k: Any) -> None:
        nonlocal calls
        calls += 1
        real(*a, **k)

    monkeypatch.setattr(stl, "_check_types", counting)
    stl._parse.cache_clear()
    parse_stl(text)
    assert calls == nodes
    sig = {k: np.full(2, 1.0) for k in SIGNALS}   # v_B = eps_A = 1
    assert _one(text, sig) == value


# -- windows that read no grid point of any run (a probe by helper 81) ----------------------------
@pytest.mark.parametrize(("objective", "spec", "needle"), [
    # a 15 s run (paper_drivable) beside another term: eventually over nothing is -inf, every
    # run was a counterexample at the first simulation (exit 1; v_A is ~30 m/s throughout)
    ("feasible", "eventually[20:30](v_A >= 0)", "eventually[20:30] reads t >= 20 s"),
    ("safety", "always[1:2](always[14.5:16](v_A <= 0))", "always[14.5:16] reads t >= 15.5 s"),
    ("feasible", "(v_A >= 0) until[16:17] (v_A >= 0)", "until[16:17] reads t >= 16 s"),
    # between two grid points of the 1 ms grid: the same, whatever the horizon
    ("", "eventually[0.0001:0.0002](v_A >= 0)", "the window of eventually[0.0001:0.0002] "
                                                "holds no grid point"),
    ("safety", "always[0:2](always[1.0004:1.0009](v_A <= 0))", "holds no grid point"),
])
def test_a_window_no_run_reaches_is_bad_input(tmp_path: Path, objective: str, spec: str,
                                              needle: str) -> None:
    out = tmp_path / "o"
    res = CliRunner().invoke(falsify, ["paper_drivable", "--controller", "edsr", "--optimizer",
                                       "random", "--budget", "1", "--objective", objective,
                                       "--spec", spec, "--out", str(out), "--json"])
    assert res.exit_code == 2, res.output
    err = json.loads(res.stdout)["error"]
    assert err["field"] == "--spec" and needle in err["message"] and repr(spec) in err["message"]
    assert not out.exists()


def test_a_window_some_run_reaches_is_accepted() -> None:
    """The controls: a late window the requirement's own horizon covers, one a space's longer
    runs reach (long_horizon: up to 4 x 15 s), and a window of one grid point."""
    from edsr.scenario import load_scenario
    from falsification.objectives import make_objective
    from falsification.spaces import get_space

    sc = load_scenario("paper_drivable")
    for objective, space, spec in (("", "eq30", "eventually[20:30](v_A >= 0)"),
                                   ("safety", "long_horizon", "always[20:30](v_A >= 0)"),
                                   ("safety", "eq30", "always[0:15](v_A >= 0)"),
                                   ("safety", "eq30", "eventually[0.0004:0.001](v_A >= 0)")):
        make_objective(objective, space=get_space(space).bind(sc), scenario=sc,
                       controller="edsr", stl=spec)


def test_a_space_file_spec_no_run_reaches_names_spec(tmp_path: Path) -> None:
    """A space file's spec refused when the objective is made named --spec (the flag the
    user did not give); it names the file's key, as its parse errors do."""
    err = _space_file_spec_error(
        tmp_path, "spec = 'always[0.0002:0.0005](v_B >= 0)'\n", budget=1)
    assert err["field"] == "spec" and "holds no grid point" in err["message"]
    assert "sp.toml" in err["message"]


# -- operators against hand computations and rtamt on a 4-point signal (helper 81) -----------------
# planted and escaped every test before: exp read as the identity, / as *, and untimed until
# requiring its left side at the instant the right one holds (min(a, max(b, next)))
HAND = [
    # x_A = [1, -1, 0, 2], x_B = [-2, 3, -5, 4], v_B = [4, 1, 9, 16]
    ("exp(x_A) >= 1", math.e - 1),
    ("x_B / v_B >= -1", 0.5),                            # -2 / 4 + 1 (as * it is -7)
    ("sqrt(v_B) <= 3", 1.0),
    ("(x_A >= 0) until (x_B >= 0)", 1.0),                # m = 1: min(x_B[1] 3, x_A[0] 1)
    ("(x_A >= 0) until[1:2] (x_B >= 0)", 1.0),
    ("(x_A >= 0) until[2:3] (x_B >= 0)", -1.0),          # m = 2: min(-5, 1, -1); m = 3: -1
    ("eventually[1:2](x_B >= 0)", 3.0),
    ("always[1:3](x_A <= 1)", -1.0),
    ("not(always(x_A >= -1)) -> (v_B / 2 == 2)", 0.0),
]


@pytest.mark.parametrize(("text", "value"), HAND)
def test_each_operator_against_a_hand_computation_and_rtamt(text: str, value: float) -> None:
    sig = {k: np.zeros(4) for k in SIGNALS}
    sig["x_A"] = np.array([1.0, -1.0, 0.0, 2.0])
    sig["x_B"] = np.array([-2.0, 3.0, -5.0, 4.0])
    sig["v_B"] = np.array([4.0, 1.0, 9.0, 16.0])
    assert _one(text, sig, dt=1.0) == pytest.approx(value, abs=1e-12)
    rtamt = import_rtamt()
    ref = rtamt.StlDiscreteTimeSpecification()
    for name in SIGNALS:
        ref.declare_var(name, "float")
    ref.spec = text
    ref.set_sampling_period(1, "s", 0.1)
    ref.parse()
    got = ref.evaluate({"time": [0, 1, 2, 3], **{k: v.tolist() for k, v in sig.items()}})
    assert got[0][1] == pytest.approx(value, abs=1e-12)


def test_window_bounds_are_read_on_the_runs_own_grid_step() -> None:
    """Windows are converted with the run's sim.inner_dt_s: every other test used the 1 ms
    grid, so a step fixed at 1 ms passed them all (planted by helper 81)."""
    from edsr.scenario import load_scenario
    from edsr.simulator import simulate

    traj = simulate(load_scenario("paper_drivable", ["sim.inner_dt_s=0.005",
                                                     "sim.t_final_s=0.3"]), "baseline", seed=0)
    t, y = traj.t, signals(traj)["y_B"]
    inside = (t >= 0.1 - 1e-9) & (t <= 0.2 + 1e-9)
    assert np.diff(t).min() == pytest.approx(0.005) and inside.sum() == 21
    assert parse_stl("always[0.1:0.2](y_B <= 100)").robustness(traj) == float(
        np.min(100 - y[inside]))
    assert parse_stl("eventually[0.1:0.2](y_B >= 0)").robustness(traj) == float(
        np.max(y[inside]))


# -- parsing from several threads (a dask worker of several threads; helper 100) ---------------
_FIRST_PARSE_IN_THREADS = """
import logging, sys, threading, warnings
from concurrent.futures import ThreadPoolExecutor
from falsification.stl import parse_stl
logging.disable(logging.DEBUG)   # the process's own setting, which a parse must keep
before = list(warnings.filters)
start = threading.Barrier(2)
def parse(_):
    start.wait()
    return parse_stl("always(b_A_B >= 0) and eventually[0:1](v_A > 1)").part_names
with ThreadPoolExecutor(2) as pool:
    names = set(pool.map(parse, range(2)))
print(len(names), list(warnings.filters) == before, logging.root.manager.disable)
"""


def test_first_parses_in_two_threads_leave_warning_filters_and_logging_as_they_were() -> None:
    """A fresh worker process whose first two simulations start together parses the spec in
    both threads at once (``StlSpec`` pickles as its text). Until 2026-12-25 each parse
    silenced antlr4's import-time DeprecationWarning with ``warnings.catch_warnings()``: the
    two threads restored each other's filter lists, and "ignore DeprecationWarning" stayed at
    the head of the process's filters (8 of 8 runs under ``-W error::DeprecationWarning``);
    and each parse ended with ``logging.disable(NOTSET)``, undoing the process's own level."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-W", "error::DeprecationWarning", "-c",
                          _FIRST_PARSE_IN_THREADS], capture_output=True, text=True,
                         cwd=Path(__file__).resolve().parents[2], timeout=120, check=False)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["1", "True", str(logging.DEBUG)], out.stdout


def test_parsing_in_one_thread_drops_no_log_record_of_another() -> None:
    """Until 2026-12-25 a parse silenced rtamt's log lines with ``logging.disable(WARNING)``,
    which is process-wide: while one thread parsed, every other thread's warnings (a dask
    worker's own) were dropped."""
    other = logging.getLogger("tests.falsification.other_thread")
    handled = 0

    class Count(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            nonlocal handled
            handled += 1

    handler = Count()
    other.addHandler(handler)
    other.propagate = False
    emitted = 0
    done = threading.Event()
    errors: list[BaseException] = []

    def parse_many() -> None:
        try:
            for i in range(60):   # each a new text: a cache miss, a parse by rtamt
                parse_stl(f"always(v_A >= {i}.5) and eventually[0:1](b_A_B > 0.{i})")
        except BaseException as exc:
            errors.append(exc)
        finally:
            done.set()

    try:
        parser = threading.Thread(target=parse_many)
        parser.start()
        while not done.is_set():
            other.warning("a record of another thread")
            emitted += 1
        parser.join()
    finally:
        other.removeHandler(handler)
        other.propagate = True
    assert not errors, repr(errors[0])
    assert emitted > 0 and handled == emitted, f"{emitted - handled} of {emitted} lost"
