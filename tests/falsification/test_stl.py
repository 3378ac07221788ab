"""STL requirements: the built-in objectives equal their STL forms, rtamt agrees, bad input."""

from __future__ import annotations

import glob
import json
import math
import re
from pathlib import Path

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
