# CI of this controller: install asc-testbed, run the tests (test_controller.py runs the
# controller in MuJoCo and asserts the [checks] of scenario.toml).
name: controller

on:
  push:
  pull_request:

jobs:
  test:
    runs-on: ubuntu-latest
    env:
      # the testbed to judge against; a wheel or a git URL works as well, e.g.
      # "asc-testbed @ git+https://example.org/asc-testbed.git@v0.1.0"
      ASC_TESTBED: "{{ASC_TESTBED_REQUIREMENT}}"
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - name: Install asc-testbed
        run: python -m pip install "$ASC_TESTBED" pytest
      - name: Run the controller's tests
        run: python -m pytest -q
