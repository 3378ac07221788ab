"""Planted bugs on both kernels: a mutation harness for the property suite and the gate.

The fast kernel is compiled, so a bug cannot be monkeypatched into it. Each :class:`Mutant`
is a one-line plant (file, exact old text, new text) of the kind a developer really makes: a
sign, a min for a max, the wrong bound vector, an equation changed on one kernel only. For
each, :func:`run_mutant` copies the source tree into a temporary directory (the repository's
own files are only read), applies the plant there (the old text must occur exactly once),
and runs, with a fresh ``NUMBA_CACHE_DIR``, the checks that should catch it:

* ``properties``: a targeted subset of the property suite (:data:`SUITES`) under the ``ci``
  profile, on the kernel named by ``EDSR_TEST_KERNEL`` (``fast`` or ``reference``);
* ``gate``: ``python -m edsr gate``, once per mutant, with its fast-kernel job (the gate's
  cases run on both kernels: the ``*-reference`` cases of ``ci/gate.toml`` set
  ``sim.kernel=reference``).

``python -m property_tests.mutants --json`` prints the table (mutant, caught_by_properties,
caught_by_gate, kernel, seconds); ``--only NAME`` restricts it, ``--kernel`` picks the
kernels, ``--control`` adds the unmutated tree (which nothing may catch), ``--no-gate`` and
``--no-properties`` leave out one column.
``property_tests/test_mutants.py`` (marker ``mutation``, run by CI as its own step) keeps
the four named plants of issue 13 caught, :data:`GATE_PLANTS` caught by the gate and
:data:`SHARED_PLANTS` by their own unit tests (``extra``, run alone there: ``suite=()``).
Figures: docs/FINDINGS.md, "Quality".
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: What the copy leaves out (caches, virtual environments, VCS metadata).
IGNORE = shutil.ignore_patterns(".git", "__pycache__", ".venv", ".hypothesis", ".pytest_cache",
                                ".mypy_cache", ".ruff_cache", "*.egg-info", "artifacts")

#: The property-suite subset each kernel runs: the fast kernel runs the pins, the kernels'
#: row agreement and the generated properties; the reference kernel (~300x slower) the pins
#: and the row agreement (about 15 simulations). A
#: mutant may add files (:attr:`Mutant.extra`, e.g. the repaired controller's tests).
SUITES = {
    "fast": ("property_tests/test_pins.py", "property_tests/quality/test_kernels.py",
             "property_tests/test_properties.py"),
    "reference": ("property_tests/test_pins.py", "property_tests/quality/test_kernels.py"),
}
KERNELS = tuple(SUITES)


@dataclass(frozen=True, slots=True, kw_only=True)
class Mutant:
    """One planted bug: replace ``old`` (which must occur exactly once) by ``new`` in
    ``path``. ``kernels`` says which kernel the planted code runs on (informational)."""

    name: str
    path: str
    old: str
    new: str
    what: str
    kernels: str = "both"
    extra: tuple[str, ...] = ()

    def apply(self, root: Path) -> None:
        """Plant the bug in the tree at ``root`` (a copy)."""
        file = root / self.path
        text = file.read_text()
        n = text.count(self.old)
        if n != 1:
            raise ValueError(f"mutant {self.name}: the old text occurs {n} times in "
                             f"{self.path}, need exactly 1: {self.old!r}")
        file.write_text(text.replace(self.old, self.new))


M = Mutant
MUTANTS: tuple[Mutant, ...] = (
    M(name="eq23-compensator-sign", path="edsr/compensator.py",
      old="u = u_s - gamma_hat", new="u = u_s + gamma_hat",
      what="eq23's sign: u = u^s + gamma_hat"),
    M(name="eq24-sign", path="edsr/compensator.py",
      old="return eps / (abs(eps) + max(decay, floor)) * exp_capped(rho_hat)",
      new="return -eps / (abs(eps) + max(decay, floor)) * exp_capped(rho_hat)",
      what="eq24's sign: gamma_hat = -eps/(|eps| + exp(-c t^2)) exp(rho_hat)"),
    M(name="eq19-min-as-max", path="edsr/safety_qp.py",
      old="acc += hi if hi < lo else lo", new="acc += lo if hi < lo else hi",
      what="eq19's margin at the applied input takes the max of gmin xi, gmax xi"),
    M(name="eq19-lane-min-as-max", path="edsr/eq19_bounds.py",
      old="                c = min(c, lf)", new="                c = max(c, lf)",
      what="eq19's corner minimum of a lane row taken as a max (fast kernel only)",
      kernels="fast"),
    M(name="eq21-nu-read-from-w", path="edsr/trigger.py",
      old="if abs(e_dot) >= nu:", new="if abs(e_dot) >= w:",
      what="eq21's e_dot threshold read from the e vector w instead of nu"),
    M(name="eq13-reset-sign", path="edsr/estimator.py",
      old="return xdot_h - fa_nominal", new="return fa_nominal - xdot_h",
      what="eq13's reset of the adaptive terms with the wrong sign"),
    M(name="eq25-rate-sign", path="edsr/compensator.py",
      old="return alpha * abs(eps)", new="return alpha * eps",
      what="eq25's rate alpha eps instead of alpha |eps|"),
    M(name="eq24-decay", path="edsr/compensator.py",
      old="return math.exp(-c * t * t)", new="return math.exp(-c * t)",
      what="eq24's time part exp(-c t) instead of exp(-c t^2)"),
    M(name="eq1-steering-sign", path="edsr/dynamics.py",
      old="v * s + v * c * phi", new="v * s - v * c * phi",
      what="eq1's lateral rate with the steering term's sign flipped (the plant)"),
    M(name="eq16-clf-sign", path="edsr/clf.py",
      old="return err * err, 0.0, 2.0 * err, 0.0", new="return err * err, 0.0, -2.0 * err, 0.0",
      what="eq16's speed CLF with L_g V of the wrong sign"),
    M(name="eq14-heading-row", path="edsr/estimator.py",
      old="heading = v / wheelbase_m if paper_heading else 0.0", new="heading = 0.0",
      what="eq14's heading row vbar/L_w dropped (the zero model silently)"),
    M(name="eq3-lane-constant-fast", path="edsr/eq19_bounds.py",
      old="b0 = y0 + l_w / 2 if sign > 0 else 1.5 * l_w - y0",
      new="b0 = y0 + l_w / 2 if sign > 0 else 2.5 * l_w - y0",
      what="eq3's upper lane bound 5l/2 - y in the fast kernel's CBF rows (fast only)",
      kernels="fast"),
    M(name="eq15-alpha-sign-reference", path="edsr/cbf.py",
      old="return b, k_alpha * b, lg", new="return b, -k_alpha * b, lg",
      what="the speed rows' class-K term -alpha b in the reference kernel's CBF terms",
      kernels="reference"),
    M(name="eq5-attack-rate-sign", path="edsr/attacks.py",
      old="return 0.0 if eta == 0.0 else eta * exp_capped(kappa * t)",
      new="return 0.0 if eta == 0.0 else eta * exp_capped(-kappa * t)",
      what="eq5's attack eta exp(-kappa t): the attack decays where it should grow"),
    M(name="hdv-disturbance-draws", path="edsr/hdv.py",
      old="self._disturbance = (2.0 * raw - 1.0) * bound",
      new="self._disturbance = (2.0 * raw - 0.5) * bound",
      what="the HDV's disturbance draws biased, up to 1.5 x the bound (other draws)"),
    M(name="reference-model-sign", path="edsr/compensator.py",
      old="return v_ref_k + u_s * tau", new="return v_ref_k - u_s * tau",
      what="edsr_repaired's reference model v_ref' = -u^s",
      extra=("property_tests/test_repaired.py",)),
)
#: Plants the gate missed until 2026-12-24 (found by a planted-bug sweep: each moved no run the
#: gate pinned, because every case gave A and B the same compensator, QP weights and trigger
#: boxes, or took no run through the option): the gate's asymmetric and option cases
#: (ci/gate.toml) now catch each; ``test_mutants.py`` checks it, with the gate only.
GATE_PLANTS: tuple[Mutant, ...] = (
    M(name="alpha-a-b-swapped-fast", path="edsr/integrate.py",
      old="prm[P_ALA], prm[P_ALB] = comp.alpha", new="prm[P_ALB], prm[P_ALA] = comp.alpha",
      what="eq25's alpha of A and B swapped in the plant's parameters", kernels="fast"),
    M(name="c-a-for-b-reference", path="edsr/controllers/event_qp.py",
      old="gamma_hat(t, eps_b, rho_b, c[1], bl[1])",
      new="gamma_hat(t, eps_b, rho_b, c[0], bl[1])",
      what="eq24's c of A used for B", kernels="reference"),
    M(name="robust-box-a-b-swapped", path="edsr/robust_set.py",
      old="half[0:4], half[4:8], half[12:16] = tr.s_A, tr.s_B, tr.s_U",
      new="half[0:4], half[4:8], half[12:16] = tr.s_B, tr.s_A, tr.s_U",
      what="eq19's R(t_k) with A's and B's half-widths swapped"),
    M(name="eq21-s-a-read-from-s-b", path="edsr/trigger.py",
      old="if abs(d_a) >= s_a:", new="if abs(d_a) >= s_b:",
      what="eq21's condition on A's move compared with B's box"),
    M(name="alpha-u-a-b-swapped", path="edsr/safety_qp.py",
      old="w = [qp.alpha_u[0], qp.steer_weight, qp.alpha_u[1], qp.steer_weight, *qp.p]",
      new="w = [qp.alpha_u[1], qp.steer_weight, qp.alpha_u[0], qp.steer_weight, *qp.p]",
      what="eq20's input weights of A and B swapped (once in eq20_cost_and_box since "
           "2026-12-24; it was the fast kernel's copy)"),
    M(name="boundary-layer-a-for-b-fast", path="edsr/integrate.py",
      old="gb = gamma_hat_of(eb, tp[o + 3], y[Y_RHO_B], kc.bl_b)",
      new="gb = gamma_hat_of(eb, tp[o + 3], y[Y_RHO_B], kc.bl_a)",
      what="eq24's boundary layer of A used for B", kernels="fast"),
    M(name="drift-a-for-b-reference", path="edsr/controllers/event_qp.py",
      old="rho_hat_rate(eps_b, al[1], dr[1])", new="rho_hat_rate(eps_b, al[1], dr[0])",
      what="eq25's drift of A used for B", kernels="reference"),
    M(name="decay-c-a-for-b-fast", path="edsr/integrate.py",
      old="out[n, o + 3] = eq24_decay(t, prm[P_CB])",
      new="out[n, o + 3] = eq24_decay(t, prm[P_CA])",
      what="eq24's exp(-c t^2) of B with A's c", kernels="fast"),
    M(name="crossing-axes-other-cav", path="edsr/barriers.py",
      old="a2, b2 = cav.ellipse_a[k] ** 2, cav.ellipse_b[k] ** 2",
      new="a2, b2 = cav.ellipse_a[1 - k] ** 2, cav.ellipse_b[1 - k] ** 2",
      what="the between-grid-point crossing check with the other CAV's ellipse"),
    M(name="crossing-speed-end-of-step", path="edsr/barriers.py",
      old="low = (qc - qb ** 2 / (4 * qa)) / vs ** 2",
      new="low = (qc - qb ** 2 / (4 * qa)) / v[1:] ** 2",
      what="the crossing check's b v^2 divided by the step's end speed, not the speed there"),
    M(name="eq23-saturation-upper-dropped", path="edsr/compensator.py",
      old="u = min(max(u, u_min), u_max)", new="u = max(u, u_min)",
      what="qp.input_bounds=saturate_applied clips the applied input from below only"),
    M(name="eq13-increment-sign", path="edsr/estimator.py",
      old="return h_before + (xdot_h - fa_before)", new="return h_before - (xdot_h - fa_before)",
      what="eq13's increments (estimator.h_update=increment) with the wrong sign"),
    M(name="lookahead-w-read-from-nu", path="edsr/trigger.py",
      old="ahead(moved[2], rates[2], ts), w, nu, s_a, s_b, s_h)",
      new="ahead(moved[2], rates[2], ts), nu, nu, s_a, s_b, s_h)",
      what="the one-sample-ahead trigger compares e with nu instead of w"),
    M(name="drivable-steer-unclamped", path="edsr/hdv.py",
      old="return min(max(steer, phi_lo), phi_hi)", new="return steer",
      what="the drivable HDV's lane-keeping steering not clamped to phi_range"),
    M(name="completion-tested-at-t0", path="edsr/barriers.py",
      old="return k > 0 and abs(y_b - lane_width_m) <= sigma_m",
      new="return k >= 0 and abs(y_b - lane_width_m) <= sigma_m",
      what="the lane change counted complete at t0, before any QP, when B starts in the lane "
           "(the fast kernel's copy of the rule passed the gate and every test)"),
    M(name="uub-allowance-declared", path="edsr/properties.py",
      old="    mismatch = tuple(min(d, r) for d, r in zip(declared, realised, strict=True))",
      new="    mismatch = declared",
      what="the UUB bound's mismatch allowance is the declared s_i[3], not the run's drift "
           "(a declaration inflates B on an unchanged run; the pins catch it too)",
      extra=("tests/test_uub_mismatch.py",)),
)

#: Bugs in option paths that the main property subset (``SUITES["fast"]``) lets through, each
#: caught by ``property_tests/test_options.py`` (its ``test_option_plants_are_caught``, marker
#: ``mutation``; measured: docs/FINDINGS.md, "Quality").
OPTION_PLANTS = (
    M(name="eq21-s-a-read-from-s-b", path="edsr/trigger.py",
      old="if abs(d_a) >= s_a:", new="if abs(d_a) >= s_b:",
      what="eq21's condition on A's move compared with B's box (both kernels)"),
    M(name="saturation-clips-u-s", path="edsr/compensator.py",
      old="u = min(max(u, u_min), u_max)", new="u = min(max(u_s, u_min), u_max)",
      what="qp.input_bounds=saturate_applied clips u^s and drops the compensator "
           "(both kernels)"),
    M(name="brake-fallback-b-coasts-fast", path="edsr/fast_loop.py",
      old="xi[0], xi[1], xi[2], xi[3] = f[F_UMIN], 0.0, f[F_UMIN], 0.0",
      new="xi[0], xi[1], xi[2], xi[3] = f[F_UMIN], 0.0, 0.0, 0.0",
      what="qp.on_infeasible=brake brakes A only (fast kernel)", kernels="fast"),
    M(name="lookahead-horizon-two-samples", path="edsr/trigger.py",
      old="return abs(dev) + ts * abs(rate)", new="return abs(dev) + 2.0 * ts * abs(rate)",
      what="trigger.lookahead extrapolates two samples ahead, not one (both kernels)"),
    M(name="lookahead-u-read-from-s-b", path="edsr/trigger.py",
      old="if ahead(moved[3], rates[3], ts) >= s_u:",
      new="if ahead(moved[3], rates[3], ts) >= s_b:",
      what="trigger.lookahead compares U's move with B's box (both kernels)"),
    M(name="lookahead-u-strict", path="edsr/trigger.py",
      old="if ahead(moved[3], rates[3], ts) >= s_u:",
      new="if ahead(moved[3], rates[3], ts) > s_u:",
      what="trigger.lookahead's U condition strict, eq21's are >= (both kernels)"),
)
#: Plants in model code both kernels share (helper h85, session 31) that the property subset
#: (``SUITES``) misses or catches only at run level, by one pin; each ``extra`` is the one unit
#: test that restates the equation (added for it; the tenth's predates it), and
#: ``test_mutants.py``'s ``test_shared_plants_are_caught`` runs that test alone (marker
#: ``mutation``). Kernel parity cannot see these: the fast kernel calls or inlines the same
#: function.
EQ19_ROWS, CLF_TERMS = "tests/test_eq19_rows.py", "tests/test_clf.py"
BACKUP_QP = f"{EQ19_ROWS}::test_the_backup_qp_prices_its_slack_at_1e4_t_squared"
ROBUST_BOX = "tests/test_robust_box.py::test_the_half_widths_are_eq19_s_i_plus_eq18_bounds"
SHARED_PLANTS = (
    M(name="backup-soft-weight-10x-smaller", path="edsr/safety_qp.py",
      old="BACKUP_SOFT_WEIGHT = 1e4", new="BACKUP_SOFT_WEIGHT = 1e3",
      what="the backup QP's slack weight 1e3, docs/MODEL_CHOICES.md says 1e4 t^2",
      extra=(BACKUP_QP,)),
    M(name="backup-soft-weight-factor-2-dropped", path="edsr/safety_qp.py",
      old="P[n, n] = 2.0 * BACKUP_SOFT_WEIGHT", new="P[n, n] = BACKUP_SOFT_WEIGHT",
      what="the backup QP's slack cost W t^2 / 2 (P's factor 2 dropped)", extra=(BACKUP_QP,)),
    M(name="backup-slack-column-sign-reference", path="edsr/safety_qp.py",
      old="G[:, n] = np.where(soft, -1.0, 0.0)", new="G[:, n] = np.where(soft, 1.0, 0.0)",
      what="the backup QP's soft rows G xi + t <= h: tightened, not relaxed (the fast kernel "
           "has its own slack column)", kernels="reference", extra=(BACKUP_QP,)),
    M(name="backup-level-1-softens-every-pair", path="edsr/safety_qp.py",
      old='return level == 2 or name.endswith("-H")',
      new='return level >= 1 or name.endswith("-H")',
      what="the backup's level 1 softens every pair row, not only H's (docs/REPAIR.md)",
      extra=("tests/verification/test_backup_claim.py::"
             "test_backup_levels_soften_the_documented_rows",)),
    M(name="eq19-margin-nan-upper-unchecked", path="edsr/safety_qp.py",
      old="if lo != lo or hi != hi:", new="if lo != lo:",
      what="eq19's margin finite where only the gmax term is undefined (0 * inf)",
      extra=(f"{EQ19_ROWS}::test_eq19_margin_is_nan_where_only_the_upper_bound_is_undefined",)),
    M(name="eq20-p-reversed", path="edsr/safety_qp.py",
      old="qp.alpha_u[1], qp.steer_weight, *qp.p]",
      new="qp.alpha_u[1], qp.steer_weight, *qp.p[::-1]]",
      what="eq20's slack weights p_j in reverse order",
      extra=(f"{EQ19_ROWS}::test_eq20_cost_weighs_each_input_and_slack_by_its_own_weight",)),
    M(name="eq16-lane-lf-factor-2-dropped", path="edsr/clf.py",
      old="return err * err, 2.0 * err * v * math.sin(th), 0.0,",
      new="return err * err, err * v * math.sin(th), 0.0,",
      what="eq16's lane CLF L_f V = (y - l) v sin(theta), without its factor 2",
      extra=(f"{CLF_TERMS}::test_clf_terms_are_the_time_derivative_along_eq1",)),
    M(name="eq16-lane-lg-phi-v-dropped", path="edsr/clf.py",
      old="0.0, 2.0 * err * v * math.cos(th)", new="0.0, 2.0 * err * math.cos(th)",
      what="eq16's lane CLF L_g V along phi without the speed v",
      extra=(f"{CLF_TERMS}::test_clf_terms_are_the_time_derivative_along_eq1",)),
    M(name="robust-box-s-h-dropped", path="edsr/robust_set.py",
      old="half[8:10] += np.asarray(tr.w[:2])", new="half[8:10] = np.asarray(tr.w[:2])",
      what="eq19's R(t_k): H's position half-width w alone, s_H dropped", extra=(ROBUST_BOX,)),
    M(name="robust-box-nu-halved", path="edsr/robust_set.py",
      old="half[16:20] = tr.nu", new="half[16:20] = 0.5 * np.asarray(tr.nu)",
      what="eq19's R(t_k): e_dot's half-width nu / 2 (eq18 says nu)", extra=(ROBUST_BOX,)),
)
#: The tests the shared plants' control runs: every ``extra`` of :data:`SHARED_PLANTS`, once.
SHARED_TESTS = tuple(dict.fromkeys(t for m in SHARED_PLANTS for t in m.extra))
BY_NAME = {m.name: m for m in (*MUTANTS, *GATE_PLANTS, *SHARED_PLANTS)}
#: The four plants issue 13 names (property_tests/test_mutants.py runs these).
NAMED = ("eq23-compensator-sign", "eq19-min-as-max", "eq21-nu-read-from-w", "eq13-reset-sign")


@dataclass(frozen=True, slots=True, kw_only=True)
class Outcome:
    """One row of the table. ``caught_by_*`` is None where the check was not run."""

    mutant: str
    kernel: str
    caught_by_properties: bool | None
    caught_by_gate: bool | None
    seconds: float
    first_failure: str = ""


def copy_tree(dest: Path, root: Path = ROOT) -> Path:
    """A copy of the source tree at ``root`` under ``dest``; returns the copy's root."""
    out = dest / "src"
    shutil.copytree(root, out, ignore=IGNORE, symlinks=True)
    return out


def _env(tree: Path, kernel: str, cache: Path) -> dict[str, str]:
    env = dict(os.environ)
    env.update(NUMBA_CACHE_DIR=str(cache), HYPOTHESIS_PROFILE="ci", EDSR_TEST_KERNEL=kernel,
               PYTHONPATH=str(tree) + os.pathsep + env.get("PYTHONPATH", ""))
    env.pop("CI", None)
    return env


def _first_failure(output: str) -> str:
    for line in output.splitlines():
        if line.startswith(("FAILED ", "ERROR ")):
            return line[:200]
    return ""


def run_properties(tree: Path, kernel: str, cache: Path, extra: tuple[str, ...] = (), *,
                   suite: tuple[str, ...] | None = None) -> tuple[bool, str]:
    """Run the kernel's :data:`SUITES` subset, or ``suite`` in its place (and ``extra``), in
    ``tree``: (caught, first failing test)."""
    cmd = [sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider",
           "-m", "not mutation", *(SUITES[kernel] if suite is None else suite), *extra]
    proc = subprocess.run(cmd, cwd=tree, env=_env(tree, kernel, cache), capture_output=True,
                          text=True, check=False)
    if proc.returncode not in (0, 1):   # collection/usage error, no tests: never a catch
        tail = (proc.stdout + proc.stderr).strip().splitlines()[-1:] or ["?"]
        raise RuntimeError(f"the {kernel} subset did not run in {tree} (pytest exit "
                           f"{proc.returncode}: {tail[0][:200]})")
    return proc.returncode == 1, _first_failure(proc.stdout)


def run_gate(tree: Path, cache: Path) -> tuple[bool, str]:
    """``python -m edsr gate --json`` in ``tree``: (caught, the first non-pass check)."""
    proc = subprocess.run([sys.executable, "-m", "edsr", "gate", "--json"], cwd=tree,
                          env=_env(tree, "fast", cache), capture_output=True, text=True,
                          check=False)
    if proc.returncode == 0:
        return False, ""
    try:
        checks = json.loads(proc.stdout).get("checks", [])
        bad = [c for c in checks if c.get("status") != "pass"]
        return True, (f"gate: {len(bad)} checks not pass, e.g. {bad[0].get('name')}"
                      if bad else f"gate exit {proc.returncode}")
    except (json.JSONDecodeError, AttributeError):
        return True, f"gate exit {proc.returncode}"


def run_mutant(mutant: Mutant | None, kernel: str, *, gate: bool = True,
               properties: bool = True, suite: tuple[str, ...] | None = None) -> Outcome:
    """Plant ``mutant`` (None: the unmutated control) in a fresh copy and run the checks
    (``suite``: these tests in place of the kernel's :data:`SUITES` subset; the mutant's
    ``extra`` still run)."""
    if kernel not in KERNELS:
        raise ValueError(f"kernel must be one of {KERNELS}, got kernel={kernel!r}")
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="edsr-mutant-") as tmp:
        tree = copy_tree(Path(tmp))
        if mutant is not None:
            mutant.apply(tree)
        cache = Path(tmp) / "numba-cache"
        caught_p = caught_g = None
        notes = []
        if properties:
            caught_p, note = run_properties(tree, kernel, cache,
                                            () if mutant is None else mutant.extra,
                                            suite=suite)
            notes.append(note)
        if gate and kernel == "fast":
            caught_g, note = run_gate(tree, cache)
            notes.append(note)
    return Outcome(mutant="none (control)" if mutant is None else mutant.name, kernel=kernel,
                   caught_by_properties=caught_p, caught_by_gate=caught_g,
                   seconds=round(time.perf_counter() - start, 1),
                   first_failure="; ".join(n for n in notes if n))


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m property_tests.mutants",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print the table as JSON")
    parser.add_argument("--only", action="append", default=[], metavar="NAME",
                        help=f"run only these mutants (repeatable); known: {', '.join(BY_NAME)}")
    parser.add_argument("--kernel", action="append", choices=KERNELS, default=[],
                        help="kernels to run on (repeatable; default both)")
    parser.add_argument("--control", action="store_true", help="also run the unmutated tree")
    parser.add_argument("--no-gate", action="store_true", help="skip edsr gate")
    parser.add_argument("--no-properties", action="store_true",
                        help="skip the property subset (the gate's column only)")
    parser.add_argument("--workers", type=int, default=2, help="parallel mutants (default 2)")
    args = parser.parse_args(argv)
    unknown = [n for n in args.only if n not in BY_NAME]
    if unknown:
        parser.error(f"unknown mutant(s) {unknown}; known: {', '.join(BY_NAME)}")
    chosen: list[Mutant | None] = [BY_NAME[n] for n in args.only] if args.only else list(MUTANTS)
    if args.control:
        chosen.insert(0, None)
    jobs = [(m, k) for m in chosen for k in (args.kernel or KERNELS)]
    with ThreadPoolExecutor(max_workers=max(1, args.workers)) as pool:
        rows = list(pool.map(lambda job: run_mutant(job[0], job[1], gate=not args.no_gate,
                                                    properties=not args.no_properties),
                             jobs))
    if args.json:
        print(json.dumps([asdict(r) for r in rows], indent=1))
    else:
        for r in rows:
            print(f"{r.mutant:28s} {r.kernel:9s} properties={r.caught_by_properties!s:5s} "
                  f"gate={r.caught_by_gate!s:5s} {r.seconds:7.1f}s  {r.first_failure}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
