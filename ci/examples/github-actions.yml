# GitHub Actions for edsr-suite: copy to .github/workflows/edsr.yml (docs/GATE.md, "In CI").
# Runs the README's two commands, ruff, the safety gate and a short falsification smoke, and
# publishes both JUnit files (pytest's and the gate's) and the counterexample MCAPs.
name: edsr-suite
on:
  push:
  pull_request:

jobs:
  test:
    runs-on: ubuntu-latest
    env:
      CI: "true"
      HYPOTHESIS_PROFILE: ci
      MPLBACKEND: Agg
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
          cache: pip
      - name: Make the artifact directory
        run: mkdir -p artifacts
      - name: "README 1: install and run EDSR on the paper's scenario"
        run: python3 -m venv .venv && .venv/bin/python -m pip install -e . && .venv/bin/python -m edsr simulate
      - name: "README 2: install the test extra and run the tests (JUnit for the property suite too)"
        run: python3 -m venv .venv && .venv/bin/python -m pip install -e '.[test]' && .venv/bin/python -m pytest -q --junitxml=artifacts/junit-pytest.xml
      - name: Lint
        run: .venv/bin/python -m ruff check .
      - name: Safety regression gate
        run: .venv/bin/python -m edsr gate --junit artifacts/junit-gate.xml
      - name: Planted bugs are caught on both kernels (property_tests/mutants.py; ~10-20 min)
        run: .venv/bin/python -m pytest -q -m mutation property_tests/test_mutants.py property_tests/test_options.py
      - name: Falsification smoke (the baseline falls at once; exit 1 = counterexample found)
        if: always()
        run: >-
          .venv/bin/python -m edsr falsify paper_drivable --controller baseline
          --set qp.on_infeasible=hold --optimizer random --budget 5
          --out artifacts/counterexamples || [ $? -eq 1 ]
      - name: Show the JUnit results
        if: always()
        uses: mikepenz/action-junit-report@v4
        with:
          report_paths: |
            artifacts/junit-pytest.xml
            artifacts/junit-gate.xml
      - name: Publish JUnit files and counterexample MCAPs
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: edsr-results
          path: |
            artifacts/junit-pytest.xml
            artifacts/junit-gate.xml
            artifacts/counterexamples/**/*.mcap
          if-no-files-found: warn
