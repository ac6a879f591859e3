"""Build InPipePlant.fmu and InPipeController.fmu with pythonfmu.

Each FMU ships its own copy of the project's packages under names made unique
by a hash of their sources (``inpipe_model_<tag>`` ...), and an entry module
``inpipe_plant_<tag>``: pythonfmu FMUs share one interpreter and one module
cache, so an FMU must never pick up another FMU's (or the host's) copy.
"""
from __future__ import annotations

import hashlib
import re
import shutil
import tempfile
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
FMU_SRC = REPO / "fmu_src"
CONTROLLER_SRC = REPO / "controller"

#: package name -> source directory
PACKAGES = {
    "inpipe_model": FMU_SRC / "inpipe_model",
    "inpipe_fmi": FMU_SRC / "inpipe_fmi",
    "inpipe_control": CONTROLLER_SRC / "inpipe_control",
}

#: FMU name -> (entry script, packages it ships, host requirements)
FMUS = {
    "InPipePlant": (FMU_SRC / "InPipePlant.py", ("inpipe_model", "inpipe_fmi"), ("numpy>=1.24", "scipy>=1.10")),
    "InPipeController": (CONTROLLER_SRC / "InPipeController.py", ("inpipe_model", "inpipe_fmi", "inpipe_control"),
                         ("numpy>=1.24", "scipy>=1.10", "control>=0.10")),
}


def _sources(paths):
    for p in paths:
        if p.is_dir():
            yield from sorted(q for q in p.rglob("*.py") if "__pycache__" not in q.parts)
        else:
            yield p


def source_tag(name: str) -> str:
    """10 hex digits of the SHA-256 of everything the FMU ``name`` ships."""
    script, pkgs, _ = FMUS[name]
    h = hashlib.sha256()
    for f in _sources([script] + [PACKAGES[p] for p in pkgs]):
        h.update(f.relative_to(REPO).as_posix().encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:10]


def _rename(text: str, mapping: dict) -> str:
    for old, new in mapping.items():
        text = re.sub(rf"\b{old}\b", new, text)
    return text


def build_fmu(name: str, out_dir: Path | str = REPO / "build") -> Path:
    """Build one FMU into ``out_dir`` and return its path."""
    from pythonfmu.builder import FmuBuilder

    script, pkgs, requirements = FMUS[name]
    tag = source_tag(name)
    mapping = {p: f"{p}_{tag}" for p in pkgs}
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f"inpipe_{name}_") as tmp:
        stage = Path(tmp)
        entry = stage / f"{name.lower()}_{tag}.py"
        entry.write_text(_rename(script.read_text(), mapping))
        project_files = []
        for p in pkgs:
            dst = stage / mapping[p]
            for src in _sources([PACKAGES[p]]):
                target = dst / src.relative_to(PACKAGES[p])
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_text(_rename(src.read_text(), mapping))
            project_files.append(dst)
        (stage / "requirements.txt").write_text("\n".join(requirements) + "\n")
        project_files.append(stage / "requirements.txt")
        fmu = FmuBuilder.build_FMU(
            entry, dest=out_dir / f"{name}.fmu", project_files=project_files,
            canGetAndSetFMUstate=True, canSerializeFMUstate=True, needsExecutionTool=True,
            canHandleVariableCommunicationStepSize=True)
    return Path(fmu)


def build_all(out_dir: Path | str = REPO / "build", names=None) -> list:
    """Build every FMU (or those in ``names``); returns their paths.

    When both FMUs are built, InPipeSystem.ssp (inpipe.ssp.build_ssp) is written beside
    them and its path is the last of the list.
    """
    names = list(FMUS) if names is None else list(names)
    paths = [build_fmu(n, out_dir) for n in names]
    built = dict(zip(names, paths))
    if "InPipePlant" in built and "InPipeController" in built:
        from .ssp import build_ssp

        paths.append(build_ssp(out_dir, built["InPipePlant"], built["InPipeController"]))
    return paths
