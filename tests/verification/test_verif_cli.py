"""edsr certify: one JSON object on stdout, pinned statuses, exit codes."""

import json

from click.testing import CliRunner

from verification.cli import certify

KEYS = {"name", "equation", "status", "kind", "residual", "min_eig", "solve_s", "check_s",
        "refutation", "cross_check", "cross_check_detail", "cross_check_s"}


def test_certify_json_subset():
    res = CliRunner().invoke(certify, ["--json", "--claim", "eq16_speed_clf",
                                       "--claim", "t1_dominance_exists"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert [c["name"] for c in data["claims"]] == ["eq16_speed_clf", "t1_dominance_exists"]
    assert all(set(c) == KEYS for c in data["claims"])
    assert data["claims"][1]["status"] == "refuted"
    assert data["claims"][1]["refutation"]


def test_certify_bad_claim_exits_2():
    res = CliRunner().invoke(certify, ["--claim", "no_such_claim"])
    assert res.exit_code == 2
    assert "no_such_claim" in res.output


def test_certify_everything_matches_pins():
    res = CliRunner().invoke(certify, ["--json"])
    assert res.exit_code == 0, res.output
    claims = json.loads(res.stdout)["claims"]
    names = [c["name"] for c in claims]
    # Theorem 1's 15 steps, then Theorem 1''s 14 (repaired_*; 5 for the envelope gain, 1 for
    # the backup law, a cell certificate z3 has no polynomial form of)
    assert len(names) == 29
    assert sum(n.startswith("repaired_") for n in names) == 14
    values = [c["cross_check"] for c in claims]
    assert values.count("agrees") == 24 and values.count("not_applicable") == 5, values


def test_the_smt_timeout_help_gives_the_maximum_it_enforces():
    """The help said "at most 4294967 = 2^32 ms" while 4294967.295 (2^32 - 1 ms, z3's limit,
    docs/AUDIT.md) is accepted and 4294967.296 refused."""
    from verification.smt import TIMEOUT_MAX_S

    opt = next(p for p in certify.params if p.name == "smt_timeout_s")
    assert f"at most {TIMEOUT_MAX_S:.10g}" in (opt.help or "")
    assert TIMEOUT_MAX_S == (2**32 - 1) / 1000
