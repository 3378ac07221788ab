"""The smallest attack rate kappa that defeats ``edsr_repaired`` (docs/REPAIR.md, boundary).

A bisection over kappa (the same for both CAVs) on the falsifier's verdicts: at each kappa,
``edsr falsify paper_drivable --controller edsr_repaired`` searches the rest of the space
(``--family eq30``: eta, omega, phase, onset per CAV as in the built-in ``eq30``;
``--family amp``: eta per CAV only, onset 0, as the built-in ``kappa_above_bar`` on which
EDSR's ~1.1 was measured) with ``--optimizer`` and ``--budget`` x ``--runs``; kappa is
"defeating" when any run is falsified. Assumes the verdict is monotone in kappa (it is a
search, not a proof: "safe" means "not falsified within the budget").

    python3 docs/repair_boundary.py --family eq30 --lo 0.5 --hi 2.0 --steps 6
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

_DIMS = {
    "eq30": [("eta", "0.0", '"attack.eta_bar"'), ("omega", "0.0", "10.0"),
             ("phase", "0.0", repr(2 * math.pi)), ("onset", "0.0", "10.0")],
    "amp": [("eta", "0.0", '"attack.eta_bar"')],
}


def space_file(family: str, kappa: float, folder: Path) -> Path:
    """A space with kappa fixed (a box of width 1e-9) and the family's other dims per CAV."""
    lines = [f'name = "{family}_kappa_{kappa:.4f}"', "overrides = [",
             "  'attack.kind=\"sinusoid\"',", "  \"attack.kappa=[{kappa},{kappa}]\","]
    lines += [f'  "attack.{d}' + ("_s" if d == "onset" else "") + f'=[{{{d}_A}},{{{d}_B}}]",'
              for d, _, _ in _DIMS[family]]
    lines += ["]", "", "[dims]", f"kappa = {{ low = {kappa!r}, high = {kappa + 1e-9!r} }}"]
    for d, lo, hi in _DIMS[family]:
        periodic = ", periodic = true" if d == "phase" else ""
        lines += [f"{d}_{c} = {{ low = {lo}, high = {hi}{periodic} }}" for c in "AB"]
    path = folder / f"{family}_{kappa:.4f}.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def falsified(family: str, kappa: float, args: argparse.Namespace, folder: Path) -> dict:
    cmd = [sys.executable, "-m", "edsr", "falsify", "paper_drivable", "--controller",
           "edsr_repaired", "--space", str(space_file(family, kappa, folder)), "--optimizer",
           args.optimizer, "--budget", str(args.budget), "--runs", str(args.runs), "--workers",
           "1", "--json", "--out", str(folder / f"out_{family}_{kappa:.4f}")]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    data = json.loads(res.stdout)
    cx = data.get("counterexamples") or []
    return {"kappa": kappa, "falsified_runs": data["falsified_runs"], "runs": data["runs"],
            "sims_median": data["sims_median"], "best_robustness": data["best_robustness"],
            "first": cx[0] if cx else None}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--family", choices=sorted(_DIMS), default="eq30")
    ap.add_argument("--lo", type=float, default=0.5)
    ap.add_argument("--hi", type=float, default=2.0)
    ap.add_argument("--steps", type=int, default=6)
    ap.add_argument("--optimizer", default="random")
    ap.add_argument("--budget", type=int, default=300)
    ap.add_argument("--runs", type=int, default=2)
    args = ap.parse_args()
    lo, hi = args.lo, args.hi
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for end in (lo, hi):
            r = falsified(args.family, end, args, folder)
            print(json.dumps({k: v for k, v in r.items() if k != "first"}), flush=True)
            if (r["falsified_runs"] > 0) != (end == hi):
                print(f"not bracketed at kappa={end}: widen --lo/--hi", flush=True)
                return
        for _ in range(args.steps):
            mid = 0.5 * (lo + hi)
            r = falsified(args.family, mid, args, folder)
            print(json.dumps({k: v for k, v in r.items() if k != "first"}), flush=True)
            lo, hi = (lo, mid) if r["falsified_runs"] > 0 else (mid, hi)
    print(json.dumps({"family": args.family, "safe_at": lo, "defeated_at": hi,
                      "optimizer": args.optimizer, "budget": args.budget, "runs": args.runs}))


if __name__ == "__main__":
    main()
