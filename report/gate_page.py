"""``edsr gate --report DIR``: the gate's verdict as a page, each failing check drawn.

A pinned case's failing checks are grouped by run: the run is re-simulated now (recorded to
``DIR/runs/``) and drawn against its baseline. The baselines store each run's outcome (every
constraint's minimum, the properties), not its trajectory, so "before" is drawn as those
numbers: dotted lines in every barrier panel and bars beside today's minima. A failing corpus
file has both runs: the recorded one (before, dashed) and its re-simulation (after, solid),
recorded to ``DIR/runs/``. When the gate passes, the page says so above the summary table.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

from edsr.recording import McapRecorder, load_run
from edsr.simulator import simulate

from . import draw
from .html import PAGE_NAME, code, esc, figure, link, num, table, versions, write_page

RUNS_DIR = "runs"


def _safe_name(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("_")


def _summary_rows(report: Any) -> list[list[str]]:
    rows = [[code(name) if name != "corpus replays" else name,
             *(str(n) if n else "" for n in counts)] for name, counts in report.summary()]
    return [[*r[:-1], f'<span class="bad">{r[-1]}</span>' if r[-1] else ""] for r in rows]


def _minima(outcome: dict[str, Any]) -> dict[str, float]:
    return {f"b_{k}": v for k, v in outcome["min_barrier_by_pair"].items()} | \
        dict(outcome["min_barrier_other"])


def _case_block(case: Any, seed: int, baseline: dict[str, Any] | None,
                out: Path) -> str:
    """A failing pinned run: re-simulated now, drawn against the baseline's numbers."""
    rel = f"{RUNS_DIR}/{_safe_name(case.name)}_seed{seed}.mcap"
    (out / RUNS_DIR).mkdir(parents=True, exist_ok=True)
    try:
        traj = simulate(case.resolved, case.controller, seed=seed,
                        recorder=McapRecorder(out / rel))
    except Exception as exc:  # the gate already reports a crashing run as a failed check
        return f"<p class=\"bad\">the run raised {esc(type(exc).__name__)}: {esc(exc)}</p>"
    now = {draw.label(k): float(v.min()) for k, v in traj.barriers().items()}
    parts = [f"<p>Now: {esc(traj.termination)} at t = {traj.t_end:.3f} s; recorded as "
             f"{link(rel)}. Before: the baseline in <code>ci/baselines.json</code> "
             "(its numbers; the baselines keep no trajectory).</p>"]
    if baseline is not None:
        before = _minima(baseline)
        parts.append(figure(draw.barriers(traj, before_minima=before,
                                          title=f"{case.name} seed {seed}: every barrier now "
                                                "(dotted: the baseline's minimum)"),
                            alt=f"barriers of {case.name} seed {seed}, before and after"))
        parts.append(figure(draw.minima(before, now, title="each constraint's minimum: "
                                                           "baseline vs now"),
                            alt=f"minima of {case.name} seed {seed} before and after"))
    else:
        parts.append(figure(draw.barriers(traj), alt=f"barriers of {case.name} seed {seed}"))
    return "".join(parts)


def _corpus_block(path: Path, out: Path) -> str:
    """A failing corpus file: the recorded run (before) and its re-simulation (after)."""
    from edsr.replay import rerun

    try:
        rf = load_run(path, allow_partial=True)
        new, _, _ = rerun(rf)
    except Exception as exc:  # shown on the page: the gate has already failed this file
        return f"<p class=\"bad\">cannot be re-run: {esc(type(exc).__name__)}: {esc(exc)}</p>"
    rel = f"{RUNS_DIR}/{_safe_name(path.stem)}.after.mcap"
    (out / RUNS_DIR).mkdir(parents=True, exist_ok=True)
    McapRecorder(out / rel, extra_metadata=rf.extra).write(new)
    src = os.path.relpath(path, out)
    return (f"<p>Before: {link(src)} as recorded; after: its re-simulation now, "
            f"{link(rel)}.</p>"
            + figure(draw.barriers(new, before=rf.trajectory,
                                   title=f"{path.name}: every barrier, recorded (dashed) and "
                                         "re-simulated (solid)"),
                     alt=f"barriers of {path.name} before and after"))


def write_gate_report(report: Any, config: Any, out: Path) -> Path:
    """Write ``out/index.html`` for one gate run.

    Parameters
    ----------
    report
        The :class:`ci.gate.GateReport`.
    config
        The :class:`ci.config.GateConfig` it ran (for the cases, baselines and corpus files).
    out
        The report directory (created if missing).
    """
    from ci.baselines import read_baselines
    from ci.errors import BaselineError
    from ci.gate import GateStatus

    out.mkdir(parents=True, exist_ok=True)
    failed = [c for c in report.checks if c.status == GateStatus.FAIL]
    verdict = report.verdict
    sentence = (f"edsr gate {'FAILED' if failed else 'PASSED'}: {report.failed} failed, "
                f"{report.improved} improved, {report.count(GateStatus.CHANGED)} changed, "
                f"{report.count(GateStatus.PASS)} passed; {report.runs} runs in "
                f"{report.wall_s:.1f} s.")
    hint = report.hint()
    body = [f'<header id="header"><h1>edsr gate</h1>'
            f'<p class="verdict v-{verdict}" id="verdict">{esc(sentence)}</p>'
            + (f"<p>{esc(hint)}</p>" if hint else "")
            + f"<p>Config {code(report.config)}, baselines {code(report.baselines)}.</p>"
            + (f"<p class=\"dim\">note: the baselines also hold {len(report.stale)} case(s) "
               f"this config does not list (not checked): {esc(', '.join(report.stale))}</p>"
               if report.stale else "")
            + f"<pre>{esc('edsr gate --config ' + report.config + ' --json')}</pre></header>",
            '<section id="summary"><h2>Summary</h2>'
            + table(("case", GateStatus.PASS, GateStatus.IMPROVED, GateStatus.CHANGED,
                     GateStatus.FAIL), _summary_rows(report)) + "</section>"]
    if failed:
        body.append('<section id="failing"><h2>Failing checks</h2>'
                    + table(("check", "old", "new", "detail"),
                            [(code(c.name), esc(num(c.old) if not isinstance(c.old, dict)
                                                else c.old), esc(num(c.new) if not
                                                                 isinstance(c.new, dict)
                                                                 else c.new), esc(c.detail))
                             for c in failed]))
        try:
            baselines = read_baselines(config.baselines)
        except BaselineError:
            baselines = {}
        cases = {c.name: c for c in config.cases}
        files = {config.relative(p): p for p in config.corpus_files()}
        runs: dict[tuple[str, int | None], list[Any]] = {}
        for c in failed:
            runs.setdefault((c.case if c.kind == "case" else c.name, c.seed), []).append(c)
        for (name, seed), checks in runs.items():
            title = f"{name} seed {seed}" if seed is not None else name
            items = "".join(f"<li>{code(c.metric or c.name)}: {esc(c.detail)}</li>"
                            for c in checks)
            block = ""
            if checks[0].kind == "corpus" and name in files:
                block = _corpus_block(files[name], out)
            elif name in cases and seed is not None and \
                    all(c.metric != "run" for c in checks):
                base = baselines.get(name, {}).get("seeds", {}).get(seed)
                block = _case_block(cases[name], seed, base, out)
            body.append(f'<h3 class="failing-run">{esc(title)}</h3><ul>{items}</ul>{block}')
        body.append("</section>")
    else:
        body.append('<section id="failing"><h2>Failing checks</h2><p class="good">None: every '
                    "pinned case matches its baseline and every corpus file replays as "
                    "recorded.</p></section>")
    body.append('<section id="versions"><h2>Versions</h2>'
                + table(("component", "version"), [(esc(k), code(v))
                                                   for k, v in versions().items()])
                + "</section>")
    return write_page(out / PAGE_NAME, f"edsr gate: {verdict}", "".join(body))
