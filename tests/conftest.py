"""Shared fixtures: FMUs built once per test session into a temporary directory."""
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
for sub in ("fmu_src", "controller", "."):
    p = str(REPO / sub)
    if p not in sys.path:
        sys.path.insert(0, p)


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("fmus")


@pytest.fixture(scope="session")
def plant_fmu(fmu_dir):
    from inpipe.build import build_fmu

    return build_fmu("InPipePlant", fmu_dir)


@pytest.fixture(scope="session")
def controller_fmu(fmu_dir):
    from inpipe.build import build_fmu

    return build_fmu("InPipeController", fmu_dir)
