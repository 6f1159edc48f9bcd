"""Finds the built package and CLI: PNEUMA_BUILD_DIR (set by CTest), else <repo>/build."""
import os
import sys

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BUILD = os.path.abspath(os.environ.get("PNEUMA_BUILD_DIR", os.path.join(REPO, "build")))
sys.path.insert(0, os.path.join(BUILD, "python"))


@pytest.fixture(scope="session")
def repo():
    return REPO


@pytest.fixture(scope="session")
def build_dir():
    return BUILD


@pytest.fixture(scope="session")
def cli():
    """The built `pneuma` binary."""
    path = os.path.join(BUILD, "pneuma")
    if not os.access(path, os.X_OK):
        pytest.fail(f"{path}: the pneuma CLI is not built (cmake --build build --target pneuma)")
    return path
