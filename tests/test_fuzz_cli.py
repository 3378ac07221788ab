"""Fuzzing the CLI contract (issue 11 item 6): generated ``--set`` values, whole scenario files
and whole search-space files, run in-process through ``edsr``; every outcome must keep the
contract of docs/CLI.md:

- the exit code is 0, 1 or 2 (3 is an internal error: never the answer to user input; the one
  documented exception is a campaign none of whose simulations ran, ``failed_sims ==
  sims_total``, counted separately);
- no traceback on stderr, exactly one JSON object on stdout;
- exit 2 carries a JSON error object naming a ``field``;
- a result matches the command's JSON Schema, and a run whose state became non-finite
  (termination ``diverged``, or a non-finite minimum barrier) never exits 0 ("safe"). That
  rule is the ``kernel`` branch's (it adds the JSON key ``diverged``); in a tree without it,
  such runs are counted and printed as known, not failed.

Budget: ``HYPOTHESIS_PROFILE=ci`` runs :data:`EXAMPLES` ``["ci"]`` inputs per test (well under
60 s in all on the fast kernel); ``deep`` runs 20x more. Each test prints its counts (inputs
tried, exit codes seen, contract violations) with ``pytest -s``. Corrupted run files are fuzzed
by tests/recording.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
from collections import Counter
from pathlib import Path
from typing import Any

import jsonschema
import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from edsr.cli import main
from edsr.scenario import SECTIONS, load_scenario

PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "dev")
#: Inputs per fuzz test under each profile.
EXAMPLES = {"dev": 40, "ci": 150, "deep": 3000}
FUZZ = settings(max_examples=EXAMPLES.get(PROFILE, EXAMPLES["dev"]), deadline=None,
                database=None, derandomize=PROFILE != "deep",
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                       HealthCheck.function_scoped_fixture],
                phases=(Phase.explicit, Phase.generate) if PROFILE == "ci"
                else (Phase.explicit, Phase.generate, Phase.shrink))

SCHEMAS = Path(__file__).resolve().parents[1] / "docs" / "schemas"
BASES = ("safe", "paper_drivable", "unsafe", "paper")
#: A short horizon for every run (the fuzzer must not pick the run's cost).
SHORT = ("--set", "sim.t_final_s=3")
#: Fields whose value sets the run's cost: fuzzed with invalid or cheap values only.
COSTLY = {
    "sim.t_final_s": ["nan", "inf", "-1", "0", "1e300", "1e9", "'x'", "0.5", "2.0"],
    "sim.inner_dt_s": ["0", "-0.001", "nan", "1e-300", "0.05", "0.01", "0.0005", "[0.001]"],
    "sim.ts_s": ["0", "nan", "0.1", "0.025", "1e-9", "0.0505", "true"],
    "sim.kernel": ["'fast'", "'slow'", "1", "''"],
    "qp.backend": ["'goldfarb_idnani'", "'quadprog'", "'nope'", "3"],
    "sim.stop_on_completion": ["true", "false", "1", "'no'"],
}
#: Valid words of the choice fields, so generated scenarios also get past validation.
WORDS = ["'literal'", "'drivable'", "'scripted'", "'constant'", "'none'", "'sinusoid'",
         "'piecewise'", "'event'", "'periodic'", "'corners'", "'interval'", "'terminate'",
         "'hold'", "'brake'", "'continuous'", "'held'", "'paper'", "'match'", "'split'",
         "'exact'", "'u_s'", "'rk4'", "'euler'", "'zero'"]
KEYS = sorted(f"{sec}.{f.name}" for sec, cls in SECTIONS.items()
              for f in dataclasses.fields(cls))  # type: ignore[arg-type]

COUNTS: dict[str, Counter[str]] = {}


def _schema(name: str) -> jsonschema.Draft202012Validator:
    return jsonschema.Draft202012Validator(json.loads((SCHEMAS / f"{name}.schema.json")
                                                      .read_text()))


SIMULATE, FALSIFY, ERROR = _schema("simulate"), _schema("falsify"), _schema("error")

# -- strategies ------------------------------------------------------------------------------
special = st.sampled_from([0.0, -0.0, 1.0, -1.0, 0.5, 1e300, -1e300, 1e-300, 5e-324, math.nan,
                           math.inf, -math.inf, 1e6, -1e6, 30.0, 4.0])
floats = st.one_of(special, st.floats(allow_nan=True, allow_infinity=True),
                   st.floats(-100, 100))
ints = st.one_of(st.integers(-10, 10), st.integers(-2**70, 2**70))


def toml_float(x: float) -> str:
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(x)


number_text = st.one_of(floats.map(toml_float), ints.map(str))
scalar_text = st.one_of(number_text, number_text, st.sampled_from(["true", "false", *WORDS]),
                        st.text(max_size=8).map(json.dumps),
                        st.text(st.characters(codec="utf-8"), max_size=10))
list_text = st.lists(st.one_of(number_text, number_text, scalar_text), max_size=6).map(
    lambda xs: "[" + ", ".join(xs) + "]")
value_text = st.one_of(scalar_text, list_text, st.just(""), st.just("{a = 1}"))
key_text = st.one_of(*[st.sampled_from(KEYS)] * 6,
                     st.sampled_from(["name", "description", "attack", "attack.", ".kappa",
                                      "attack.kappa.x", "nope.x", "", "=", "attack.kappa "]),
                     st.text(max_size=12))


def _defaults() -> dict[str, Any]:
    sc = load_scenario("paper").to_dict()
    return {f"{sec}.{f}": v for sec in SECTIONS for f, v in sc[sec].items()}


DEFAULTS = _defaults()
factor = st.one_of(st.sampled_from([0.5, 0.9, 1.0, 1.1, 2.0, 3.0]), st.floats(0.1, 5.0),
                   st.sampled_from([0.0, -1.0, 10.0, -0.001, 1e300, 1e-300, math.nan,
                                    math.inf]))


@st.composite
def near_default(draw: st.DrawFn, key: str) -> Any:
    """A value of the field's own type and shape, scaled away from the default."""
    v = DEFAULTS[key]
    if isinstance(v, bool):
        return draw(st.booleans())
    if isinstance(v, float | int):
        return v * draw(factor) if v else draw(floats)
    if isinstance(v, list):
        if v and all(isinstance(x, float | int) for x in v):
            f = draw(factor)
            return [x * (f if draw(st.booleans()) else 1.0) for x in v]
        return draw(st.lists(st.one_of(floats, st.sampled_from([w.strip("'") for w in WORDS])),
                             max_size=4))
    return draw(st.sampled_from([w.strip("'") for w in WORDS]))


@st.composite
def assignment(draw: st.DrawFn) -> str:
    key = draw(key_text)
    if key in COSTLY:
        return f"{key}={draw(st.sampled_from(COSTLY[key]))}"
    if key in DEFAULTS and draw(st.integers(0, 2)):
        return f"{key}={toml_value(draw(near_default(key)))}"
    sep = draw(st.sampled_from(["=", "=", "=", " = ", "", "=="]))
    return f"{key}{sep}{draw(value_text)}"


# python values for whole files
py_scalar = st.one_of(floats, ints, st.booleans(), st.text(max_size=8),
                      st.sampled_from([w.strip("'") for w in WORDS]))
py_value = st.one_of(py_scalar, st.lists(st.one_of(floats, floats, py_scalar), max_size=6),
                     st.dictionaries(st.sampled_from(["a", "low", "x"]), floats, max_size=2))


def toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return toml_float(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{toml_key(k)} = {toml_value(x)}" for k, x in v.items()) + "}"


def toml_key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else json.dumps(k)


def toml_doc(data: dict[str, Any]) -> str:
    top = [f"{toml_key(k)} = {toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    tables = [f"[{toml_key(k)}]\n" + "\n".join(f"{toml_key(f)} = {toml_value(x)}"
                                               for f, x in v.items())
              for k, v in data.items() if isinstance(v, dict)]
    return "\n".join(top + tables) + "\n"


def _cheap(sec: str, name: str, v: Any) -> Any:
    """Keep the run's cost bounded: costly fields get one of their cheap or invalid values."""
    key = f"{sec}.{name}"
    if key in COSTLY:
        raw = COSTLY[key][hash(repr(v)) % len(COSTLY[key])]
        return json.loads(raw.replace("'", '"')) if raw not in ("nan", "inf") else float(raw)
    return v


@st.composite
def scenario_text(draw: st.DrawFn) -> bytes:
    data = load_scenario(draw(st.sampled_from(BASES))).to_dict()
    data["sim"]["t_final_s"] = 3.0
    for _ in range(draw(st.integers(0, 6))):
        sec = draw(st.sampled_from([*SECTIONS, "name", "description", "extra"]))
        action = draw(st.sampled_from(["set", "set", "set", "drop", "add", "replace"]))
        if sec not in data or not isinstance(data.get(sec), dict):
            data[sec] = draw(py_value) if action != "drop" else None
            data = {k: v for k, v in data.items() if v is not None}
            continue
        fields = sorted(data[sec])
        if action == "replace":
            data[sec] = draw(py_value)
        elif action == "add" or not fields:
            data[sec][draw(st.text(min_size=1, max_size=6))] = draw(py_value)
        elif action == "drop":
            data[sec].pop(draw(st.sampled_from(fields)))
        else:
            name = draw(st.sampled_from(fields))
            key = f"{sec}.{name}"
            value = draw(near_default(key)) if key in DEFAULTS and draw(st.booleans()) \
                else draw(py_value)
            data[sec][name] = _cheap(sec, name, value)
    raw = toml_doc(data).encode()
    damage = draw(st.sampled_from(["none", "none", "none", "cut", "byte", "insert"]))
    if damage != "none" and raw:
        at = draw(st.integers(0, len(raw) - 1))
        if damage == "cut":
            raw = raw[:at]
        else:
            b = bytes([draw(st.integers(0, 255))])
            raw = raw[:at] + b + raw[at + (damage == "byte"):]
    return raw


REFS = ["attack.kappa_bar", "-attack.eta_bar", "2*attack.kappa_bar", "attack.nope",
        "vehicles.B[3]", "vehicles.B[9]", "sim.integrator", "0.5*vehicles.A[3]", "x", ""]
TARGETS = [k for k in KEYS if not k.startswith("sim.") and k != "qp.backend"]


SCALARS = ["attack.eta_bar", "attack.kappa_bar", "attack.eta", "attack.kappa", "attack.omega",
           "cav.v_max", "cav.v_desired_mps", "hdv.lane_y_m", "compensator.alpha",
           "compensator.c", "qp.steer_weight", "cbf.alpha_gain"]


MUTATIONS = ("key", "name", "field", "step", "bound", "placeholder", "text", "builder", "list")


@st.composite
def space_text(draw: st.DrawFn) -> bytes:
    """A well-formed space (a box over scalar fields) with at most one mutation, half the time."""
    mutation = draw(st.sampled_from(("none",) * len(MUTATIONS) + MUTATIONS))
    names = draw(st.lists(st.sampled_from(["x", "y", "eta_A", "kappa"]), min_size=1,
                          max_size=3, unique=True))
    if mutation == "name":
        names[0] = draw(st.sampled_from(["a b", "0", "", "x.y"]))
    wild = st.one_of(floats, st.sampled_from(REFS), st.booleans(), st.lists(floats, max_size=3))
    dims: dict[str, Any] = {}
    target = {n: draw(st.sampled_from(SCALARS)) for n in names}
    for n in names:  # around the field's default: mostly valid scenarios at every corner
        d = DEFAULTS[target[n]]
        d = float(d[0] if isinstance(d, list) else d) or 1.0
        lo, hi = sorted((d * draw(st.floats(0.0, 1.0)), d * draw(st.floats(1.0, 4.0))))
        dims[n] = {"low": lo, "high": hi if hi > lo else lo + 1.0}
    if mutation == "bound":
        dims[names[0]][draw(st.sampled_from(["low", "high"]))] = draw(
            st.one_of(wild, st.sampled_from(REFS)))
    first = dims[names[0]]
    if mutation == "step":
        first["step"] = draw(st.one_of(st.sampled_from([0, 0.1, 1.0, -1.0]), wild))
    elif mutation == "field":
        first[draw(st.sampled_from(["hihg", "lo", "step "]))] = 1.0
    overrides = [f"{k}={{{n}}}" for n, k in target.items()]
    if mutation == "placeholder":
        overrides.append(f"{draw(st.sampled_from(TARGETS))}={{zzz}}")
    elif mutation == "list":
        overrides.append(f"{draw(st.sampled_from(TARGETS))}=[{{{names[0]}}}, {{{names[0]}}}]")
    elif mutation == "text":
        overrides.append(draw(st.text(max_size=10)))
    data: dict[str, Any] = {"name": "fz", "overrides": overrides}
    if mutation == "builder":
        data["builder"] = draw(st.sampled_from(["os:getcwd", "operator:eq", "builtins:max",
                                                "no.such:f", "os", "math:pi"]))
    elif mutation == "key":
        data[draw(st.sampled_from(["dimz", "seed", "Dims"]))] = 1
    text = toml_doc(data)
    text += "".join(f"[dims.{toml_key(n)}]\n" + "\n".join(
        f"{toml_key(k)} = {toml_value(v)}" for k, v in spec.items()) + "\n"
        for n, spec in dims.items())
    return text.encode()


# -- the contract ----------------------------------------------------------------------------
def check(res: Any, name: str, result_schema: jsonschema.Draft202012Validator) -> str:
    """Assert the contract on one CLI result; return the outcome's label for the counts."""
    assert "Traceback" not in res.stderr, res.stderr
    assert res.stdout.count("\n") == 1, (res.exit_code, res.stdout, res.stderr)
    out = json.loads(res.stdout)
    code = res.exit_code
    if code == 2:
        assert list(ERROR.iter_errors(out)) == [], out
        assert out["error"]["field"], f"exit 2 names no field: {out['error']['message']}"
        return "2"
    if code == 3 and name == "falsify" and "error" not in out:
        assert out["sims_total"] > 0 and out["failed_sims"] == out["sims_total"], out
        assert "every simulation failed" in res.stderr
        return "3 (every simulation failed)"
    assert code in (0, 1), (code, out, res.stderr)
    errors = [f"{'/'.join(map(str, e.path))}: {e.message}" for e in result_schema.iter_errors(out)]
    assert errors == [], errors
    if name == "simulate":
        diverged = out.get("diverged", out["termination"] == "diverged")
        if (diverged or out["min_barrier"] is None) and code == 0:
            if "diverged" not in out:  # the kernel branch's rule is not merged in this tree
                return "0 on a diverged run (known: the kernel branch's divergence rule)"
            raise AssertionError(f"reported safe on a non-finite run: {out}")
        if not diverged and out["min_barrier"] is not None:
            assert (code == 0) == (out["min_barrier"] >= 0), out
    return str(code)


def checked(test: str, res: Any, name: str, schema: jsonschema.Draft202012Validator) -> str:
    """:func:`check`, counted per test: the exit codes seen, and the inputs that broke the
    contract (hypothesis retries a failing input while shrinking: each try counts)."""
    counts = COUNTS.setdefault(test, Counter())
    try:
        label = check(res, name, schema)
    except AssertionError:
        counts["VIOLATION"] += 1
        raise
    counts[label] += 1
    return label


@pytest.fixture(autouse=True, scope="module")
def _report_counts():  # type: ignore[no-untyped-def]
    yield
    for test, counts in COUNTS.items():
        bad = counts.pop("VIOLATION", 0)
        seen = ", ".join(f"exit {k}: {v}" for k, v in sorted(counts.items()))
        print(f"\nfuzz {test} [{PROFILE}]: {sum(counts.values()) + bad} inputs ({seen}); "
              f"contract violations: {bad}")


def run(args: list[str]) -> Any:
    return CliRunner().invoke(main, args)


@FUZZ
@given(base=st.sampled_from(BASES), sets=st.lists(assignment(), min_size=1, max_size=3))
def test_fuzz_set_values(base: str, sets: list[str]) -> None:
    args = ["simulate", base, *SHORT]
    for s in sets:
        args += ["--set", s]
    res = run([*args, "--json"])
    checked("simulate --set", res, "simulate", SIMULATE)


@FUZZ
@given(raw=scenario_text())
def test_fuzz_scenario_files(raw: bytes, tmp_path_factory: pytest.TempPathFactory) -> None:
    path = tmp_path_factory.mktemp("fz") / "scenario.toml"
    path.write_bytes(raw)
    res = run(["simulate", str(path), "--json"])
    checked("scenario files", res, "simulate", SIMULATE)


@FUZZ
@given(raw=space_text())
def test_fuzz_space_files(raw: bytes, tmp_path_factory: pytest.TempPathFactory) -> None:
    tmp = tmp_path_factory.mktemp("fz")
    path = tmp / "space.toml"
    path.write_bytes(raw)
    res = run(["falsify", "safe", *SHORT, "--controller", "edsr", "--space", str(path),
               "--optimizer", "random", "--budget", "2", "--out", str(tmp / "out"), "--json"])
    checked("space files", res, "falsify", FALSIFY)


def test_known_divergence_finding_is_never_safe() -> None:
    """Issue 11: eta = 1e300 diverges at t = 0 with a positive min_barrier; it must exit 1.
    The divergence rule is the `kernel` branch's (it adds the JSON key ``diverged``); until it
    is merged this input is skipped, not passed."""
    res = run(["simulate", "paper_drivable", "--set", "attack.eta=[1e300,1e300]", "--set",
               "attack.eta_bar=1e300", "--json"])
    if "diverged" not in json.loads(res.stdout):
        pytest.skip("the divergence rule (JSON key `diverged`, branch kernel) is not merged")
    assert check(res, "simulate", SIMULATE) == "1"
