"""Write the MCAP run file of every pinned counterexample into ``property_tests/corpus/``.

Run ``python -m property_tests.corpus.record`` after changing :mod:`property_tests.examples`.
Each file is ``<EXAMPLE>-<controller>.mcap``; ``edsr replay FILE`` re-simulates it and Foxglove
opens it. The ``edsr.extra`` metadata record names the example and the properties it violates.
"""

from __future__ import annotations

import sys
from pathlib import Path

from edsr.properties import check_all
from edsr.simulator import simulate
from property_tests.examples import ALL

HERE = Path(__file__).resolve().parent


def main() -> int:
    """Record every example for both controllers; print one line per file."""
    try:
        from edsr.recording import McapRecorder
    except ImportError:  # the recording module is optional for the suite itself
        print("edsr.recording is not available; nothing recorded", file=sys.stderr)
        return 1
    for name, case in ALL.items():
        for controller in ("edsr", "baseline"):
            sc = case.scenario()
            plain = check_all(simulate(sc, controller, seed=case.seed))
            violated = sorted(k for k, r in plain.items() if not r.held)
            path = HERE / f"{name}-{controller}.mcap"
            extra = {"example": name, "overrides": list(case.overrides), "violated": violated,
                     "command": case.command(controller)}
            simulate(sc, controller, seed=case.seed,
                     recorder=McapRecorder(path, extra_metadata=extra))
            print(f"{path.name}: {', '.join(violated) or 'none violated'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
