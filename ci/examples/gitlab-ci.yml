# GitLab CI for edsr-suite: copy to .gitlab-ci.yml (docs/GATE.md, "In CI").
# Runs the README's two commands, ruff, the safety gate and a short falsification smoke, and
# publishes both JUnit files (shown in the merge request) and the counterexample MCAPs.
stages:
  - test

edsr-suite:
  stage: test
  image: python:3.11
  variables:
    CI: "true"
    HYPOTHESIS_PROFILE: ci
    MPLBACKEND: Agg
    PIP_CACHE_DIR: "$CI_PROJECT_DIR/.cache/pip"
  cache:
    paths:
      - .cache/pip
  script:
    - mkdir -p artifacts
    # README 1: install and run EDSR on the paper's scenario
    - python3 -m venv .venv && .venv/bin/python -m pip install -e . && .venv/bin/python -m edsr simulate
    # README 2: install the test extra and run the tests (JUnit for the property suite too)
    - python3 -m venv .venv && .venv/bin/python -m pip install -e '.[test]' && .venv/bin/python -m pytest -q --junitxml=artifacts/junit-pytest.xml
    - .venv/bin/python -m ruff check .
    - .venv/bin/python -m edsr gate --junit artifacts/junit-gate.xml
    - .venv/bin/python -m pytest -q -m mutation property_tests/test_mutants.py property_tests/test_options.py
  after_script:
    # falsification smoke: the baseline falls at once (exit 1 = counterexample found)
    - >-
      .venv/bin/python -m edsr falsify paper_drivable --controller baseline
      --set qp.on_infeasible=hold --optimizer random --budget 5
      --out artifacts/counterexamples || [ $? -eq 1 ]
  artifacts:
    when: always
    paths:
      - artifacts/junit-pytest.xml
      - artifacts/junit-gate.xml
      - artifacts/counterexamples/**/*.mcap
    reports:
      junit:
        - artifacts/junit-pytest.xml
        - artifacts/junit-gate.xml
