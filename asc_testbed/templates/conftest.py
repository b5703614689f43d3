"""The templates of ``asc-testbed new-controller`` are copied into a user's project, where
their test runs; pytest does not collect them here (python/ and c/ each hold a
test_controller.py of the same name)."""

collect_ignore_glob = ["*"]
