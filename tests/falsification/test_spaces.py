"""Search spaces: built-ins bind to the paper scenario, files load, bad files name the field."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from falsification.errors import InvalidSpace
from falsification.spaces import BUILTIN_SPACES, get_space, load_space_file, space_from_dict


@pytest.mark.parametrize("name", list(BUILTIN_SPACES))
def test_builtin_spaces_give_valid_scenarios_across_the_box(name: str, paper) -> None:
    space = get_space(name).bind(paper, controller="baseline")
    rng = np.random.default_rng(0)
    for u in [np.zeros(space.dim), np.ones(space.dim), *rng.random((5, space.dim))]:
        point = space.from_unit(u)
        assert all(lo <= x <= hi for x, lo, hi in zip(point, space.lows, space.highs, strict=True))
        space.scenario_at(point, paper)  # validates


def test_eq30_point_maps_to_the_attack_fields(paper) -> None:
    space = get_space("eq30").bind(paper)
    point = space.from_unit([0.2] * space.dim)
    sc = space.scenario_at(point, paper)
    assert sc.attack.kind == "sinusoid"
    assert sc.attack.eta == (1.0, 1.0)
    assert sc.attack.kappa == (0.1, 0.1)
    assert sc.attack.phase == (0.4 * math.pi, 0.4 * math.pi)


def test_piecewise_attack_stays_within_assumption_1(paper) -> None:
    space = get_space("piecewise_attack").bind(paper)
    a = paper.attack
    for u in (np.zeros(space.dim), np.ones(space.dim)):
        sc = space.scenario_at(space.from_unit(u), paper)
        assert sc.attack.kind == "piecewise"
        for vals in (sc.attack.eta_values_A, sc.attack.eta_values_B):
            assert max(abs(v) for v in vals) <= a.eta_bar
        for vals in (sc.attack.kappa_values_A, sc.attack.kappa_values_B):
            assert max(abs(v) for v in vals) <= a.kappa_bar


def test_hdv_adversarial_within_the_hdv_ranges(paper) -> None:
    space = get_space("hdv_adversarial").bind(paper)
    sc = space.scenario_at(space.from_unit([1.0] * space.dim), paper)
    assert sc.hdv.policy == "scripted"
    assert max(sc.hdv.script_u) == paper.hdv.u_range[1]
    assert max(sc.hdv.script_phi) == paper.hdv.phi_range[1]


def test_assumption_breaking_spaces(paper) -> None:
    kab = get_space("kappa_above_bar").bind(paper)
    assert kab.lows[2:] == (0.5, 0.5) and kab.highs[2:] == (1.5, 1.5)
    sat = get_space("saturation").bind(paper)
    assert sat.scenario_at(sat.from_unit([0.5] * sat.dim), paper).qp.input_bounds == \
        "saturate_applied"
    lh = get_space("long_horizon").bind(paper)
    sc = lh.scenario_at(lh.from_unit([1.0] * lh.dim), paper)
    assert sc.sim.t_final_s == 60.0 and sc.sim.stop_on_completion is False


@pytest.mark.parametrize("u", [0.0, 0.1234, 0.5, 0.77777, 1.0])
def test_large_ts_keeps_inner_dt_dividing_ts(u: float, paper) -> None:
    space = get_space("large_ts").bind(paper)
    sc = space.scenario_at(space.from_unit([u] * space.dim), paper)
    assert 0.05 <= sc.sim.ts_s <= 0.2
    n = sc.sim.ts_s / sc.sim.inner_dt_s
    assert abs(n - round(n)) < 1e-9


def test_space_file_round_trip(tmp_path: Path, paper) -> None:
    path = tmp_path / "mine.toml"
    path.write_text("""
name = "mine"
overrides = ['attack.kind="sinusoid"', "attack.eta=[{a},{b}]"]
[dims]
a = [0.0, "attack.eta_bar"]
b = {low = "-attack.eta_bar", high = 1.0, step = 0.5}
""")
    space = load_space_file(path).bind(paper)
    assert space.names == ("a", "b") and space.lows == (0.0, -5.0) and space.highs == (5.0, 1.0)
    assert space.from_unit([0.5, 0.55]) == (2.5, -1.5)
    assert space_from_dict(space.to_dict()).bind(paper) == space


def test_the_docs_space_file_example_loads(tmp_path: Path, paper) -> None:
    """docs/FALSIFICATION.md's example is a valid space file, its ``spec`` the campaign's (a
    top-level key written after ``[dims]`` would be a dimension named ``spec``)."""
    doc = (Path(__file__).parents[2] / "docs" / "FALSIFICATION.md").read_text()
    text = doc.split("### Space file format (TOML)", 1)[1].split("```toml\n", 1)[1]
    path = tmp_path / "example.toml"
    path.write_text(text.split("```", 1)[0])
    space = load_space_file(path).bind(paper, controller="edsr")
    assert space.names == ("eta_A", "eta_B", "kappa", "ts", "phase", "onset")
    assert space.spec == "always(v_max_A >= 0)"
    scenario = space.scenario_at(space.from_unit([0.5] * 6), paper)
    assert scenario.attack.kind == "sinusoid"


BAD_FILES = [
    ("colour = 1\n[dims.a]\nlow = 0\nhigh = 1\n", "colour"),
    ("[dims.a]\nlow = 0\n", "high"),
    ("[dims.a]\nlow = 0\nhigh = 1\nwidth = 3\n", "width"),
    ("[dims.a]\nlow = 0\nhigh = 'attack.no_such_field'\n", "no_such_field"),
    ("[dims.a]\nlow = 0\nhigh = 'not a reference'\n", "[dims.a] high"),
    ("overrides = ['attack.eta=[{a},{zz}]']\n[dims.a]\nlow = 0\nhigh = 1\n", "{zz}"),
    ("overrides = ['attack.eta=[{a},{a}]']\n[dims.a]\nlow = 0\nhigh = 1\n[dims.b]\nlow = 0\n"
     "high = 1\n", "'b'"),
    ("[dims.a]\nlow = 2\nhigh = 1\n", "low must be < high"),
    ("overrides = ['attack.eta={a}', 'attack.nope=1']\n[dims.a]\nlow = 0\nhigh = 1\n", "nope"),
    ("overrides = ['sim.ts_s={a}']\n[dims.a]\nlow = -9\nhigh = 1\n", "ts_s"),
    ("dims = 3\n", "dims"),
    # the file's spec is its key, not the --spec flag (which the user did not give)
    ("spec = 'always(b_B_H >= '\noverrides = ['attack.eta={a}']\n[dims.a]\nlow = 0\n"
     "high = 1\n", "spec (in bad.toml): 'always(b_B_H >= ' does not parse"),
    ("[dims.a\n", "not valid TOML"),
    # a denormal step: (high - low) / step overflows (found by tests/test_fuzz_cli.py)
    ("overrides = ['attack.eta={a}']\n[dims.a]\nlow = 0\nhigh = 2.5\nstep = 5e-324\n",
     "[dims.a] step=5e-324 puts more than"),
    # the box's width overflows: its centre was inf (an invalid-scenario error naming it)
    ("overrides = ['attack.eta={a}']\n[dims.a]\nlow = -1e308\nhigh = 1e308\n",
     "[dims.a] high - low overflows a float"),
    # a step wider than the interval: every point snapped to low, one simulation per run
    ("overrides = ['attack.eta={a}']\n[dims.a]\nlow = 0\nhigh = 1\nstep = 5\n",
     "[dims.a] step=5.0 is wider than the interval"),
    # a format in a placeholder formatted the value's text: exit 3 at the first point
    ("overrides = ['attack.eta=[{a:.2f},{a}]']\n[dims.a]\nlow = 0\nhigh = 1\n",
     "{a:.2f} has a format; a value is written exactly, so write {a}"),
    ("overrides = ['attack.eta=[{a!r},{a}]']\n[dims.a]\nlow = 0\nhigh = 1\n", "{a!r} has a"),
    # a TOML date as an option's value: exit 3 (ast.literal_eval of its repr), ledger left
    ("overrides = ['attack.eta={a}']\n[dims.a]\nlow = 0\nhigh = 1\n[optimizer]\n"
     "name = 'random'\nbatch = 1979-05-27\n", "[optimizer] batch = datetime.date(1979, 5, 27)"),
    # a key set twice: the second won at every point, and {a} counted as used searched nothing
    ("overrides = ['attack.eta={a}', ' attack.eta = 1.0']\n[dims.a]\nlow = 0\nhigh = 1\n",
     "overrides entries 'attack.eta={a}' and ' attack.eta = 1.0' both set attack.eta"),
]


@pytest.mark.parametrize(("text", "field"), BAD_FILES)
def test_malformed_space_file_names_the_field(tmp_path: Path, text: str, field: str,
                                              paper) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(InvalidSpace) as info:
        load_space_file(path).bind(paper)
    assert field in str(info.value)


def test_unknown_space_lists_the_builtins() -> None:
    with pytest.raises(InvalidSpace, match="eq30"):
        get_space("no_such_space")


def test_onset_relative_to_the_nominal_run(paper) -> None:
    """eq30_run's onsets range over the run that happens (one nominal simulation), not 10 s."""
    from edsr.scenario import load_scenario
    from edsr.simulator import simulate

    safe = load_scenario("safe")
    space = get_space("eq30_run").bind(safe, controller="edsr")
    t_end = simulate(safe, "edsr", seed=0).t_end
    i = space.names.index("onset_A")
    assert space.highs[i] == t_end < 10.0
    assert get_space("eq30").bind(safe).highs[i] == 10.0
    with pytest.raises(InvalidSpace, match="needs the controller"):
        get_space("eq30_run").bind(safe)
    with pytest.raises(InvalidSpace, match="no field 'length'"):
        space_from_dict({"dims": {"o": {"low": 0.0, "high": "run.length"}},
                         "overrides": ["attack.onset_s=[{o},0.0]"]}).bind(safe, controller="edsr")


def test_override_values_relative_to_the_nominal_run() -> None:
    """``{K*run.t_end_s}`` in an overrides entry is written as K times the nominal run's length
    at bind time: hdv_adversarial_run's 6 knots are k t_end / 6, where hdv_adversarial's are
    0, 2.5, ..., 12.5 s (past this run's end from 5 s on). Unbound, the space is not usable;
    an unknown run field is named."""
    from edsr.scenario import load_scenario
    from edsr.simulator import simulate

    drivable = load_scenario("paper_drivable")
    t_end = simulate(drivable, "baseline", seed=0).t_end
    raw = get_space("hdv_adversarial_run")
    assert not raw.is_bound
    space = raw.bind(drivable, controller="baseline")
    assert space.is_bound and "run." not in " ".join(space.overrides)
    knots = space.scenario_at(space.from_unit([0.5] * space.dim), drivable).hdv.script_knots_s
    assert knots == tuple([0.0] + [k / 6 * t_end for k in range(1, 6)])
    assert knots[-1] < t_end < 5.0
    with pytest.raises(InvalidSpace, match="needs the controller"):
        raw.bind(drivable)
    with pytest.raises(InvalidSpace, match="no field 'length'"):
        space_from_dict({"dims": {"o": {"low": 0.0, "high": 1.0}},
                         "overrides": ["attack.onset_s=[{o},{run.length}]"]})


def test_periodic_dimensions_wrap(paper) -> None:
    space = get_space("eq30").bind(paper)
    i = space.names.index("phase_A")
    assert space.periodic[i] and not space.periodic[0]
    u = np.full(space.dim, 0.25)
    for shifted in (1.25, -0.75):
        v = u.copy()
        v[i] = shifted
        assert space.from_unit(v) == space.from_unit(u)  # wrapped, not clipped to a bound
    v = u.copy()
    v[0] = 1.25
    assert space.from_unit(v)[0] == space.highs[0]  # a bounded dimension is clipped
    assert space_from_dict(space.to_dict()).bind(paper) == space
    with pytest.raises(InvalidSpace, match="periodic must be true or false"):
        space_from_dict({"dims": {"p": {"low": 0.0, "high": 1.0, "periodic": "yes"}},
                         "overrides": ["attack.phase=[{p},0.0]"]})


def test_hdv_accel_script_scripts_the_drivable_acceleration(paper) -> None:
    space = get_space("hdv_accel_script").bind(paper)
    sc = space.scenario_at(space.from_unit([1.0] * space.dim), paper)
    assert sc.hdv.policy == "drivable" and sc.hdv.accel_script_interp == "linear"
    assert sc.hdv.accel_script == (paper.hdv.u_range[1],) * space.dim
    assert len(sc.hdv.accel_script_knots_s) == space.dim


def test_a_run_relative_space_on_a_run_that_ends_at_once_says_why() -> None:
    """On `unsafe` the nominal run ends at t = 0: eq30_run's onset range was refused as
    "low must be < high ... widen the interval", which a built-in's user cannot do."""
    from edsr.scenario import load_scenario

    with pytest.raises(InvalidSpace, match=r"nominal run of this scenario ends at t = 0 s"):
        get_space("eq30_run").bind(load_scenario("unsafe"), controller="edsr")
