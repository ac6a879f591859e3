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


@pytest.fixture(scope="session")
def native_fmus(fmu_dir):
    """{2: InPipePlant_native_fmi2.fmu, 3: InPipePlant_native_fmi3.fmu}, built with the system C compiler."""
    from inpipe_native.build import build_native_fmus

    return dict(zip((2, 3), build_native_fmus(fmu_dir)))


@pytest.fixture(scope="session")
def native_fmu(native_fmus):
    return native_fmus[2]
