"""Shared pytest configuration: long physics validations run only with --run-validation."""

import pytest

# The shared checkers assert too: let pytest explain their failures as it does in test files.
pytest.register_assert_rewrite("sonine_helpers")


def pytest_addoption(parser):
    parser.addoption(
        "--run-validation", action="store_true", default=False,
        help="also run the long physics validations (marked 'validation')",
    )


def pytest_collection_modifyitems(config, items):
    if config.getoption("--run-validation"):
        return
    skip = pytest.mark.skip(reason="long validation: run with --run-validation")
    for item in items:
        if "validation" in item.keywords:
            item.add_marker(skip)

