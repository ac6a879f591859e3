"""The native plant's C code loaded with ctypes, for the tests of its pure layers.

``model_library(tmp)`` compiles the generated model and the integrator (no FMI
layer) into a shared library with the same compiler and flags as the FMU build.
"""
import ctypes
import subprocess
from pathlib import Path

from inpipe_model import PARAMETER_INFO
from inpipe_native import symbolic
from inpipe_native.build import C_DIR, CFLAGS, find_compiler

DOUBLE_P = ctypes.POINTER(ctypes.c_double)


class Coef(ctypes.Structure):
    """inpipe_coef of inpipe_model_gen.h (the generator writes the fields in symbolic.COEF_NAMES order)."""
    _fields_ = [(n, ctypes.c_double) for n in symbolic.COEF_NAMES]


class Table1(ctypes.Structure):
    """inpipe_table1 of inpipe_model_gen.h: PARAMETER_INFO order, n_wheels an int."""
    _fields_ = [(n, ctypes.c_int if n == "n_wheels" else ctypes.c_double) for n, *_ in PARAMETER_INFO]


def model_library(tmp: Path) -> ctypes.CDLL:
    out = Path(tmp) / "libinpipe_model_test.so"
    if not out.exists():
        srcs = [str(C_DIR / n) for n in ("inpipe_model_gen.c", "inpipe_integrator.c")]
        flags = [f for f in CFLAGS if f != "-fvisibility=hidden"]
        subprocess.run([find_compiler(), *flags, "-shared", f"-I{C_DIR}", *srcs, "-o", str(out), "-lm"],
                       check=True, capture_output=True, text=True)
    lib = ctypes.CDLL(str(out))
    lib.inpipe_coef_from_table1.argtypes = [ctypes.POINTER(Table1), ctypes.c_double, ctypes.POINTER(Coef)]
    for name in symbolic.RHS:
        for kind in ("rhs", "jac"):
            f = getattr(lib, f"inpipe_{kind}_{name}")
            f.argtypes = [ctypes.POINTER(Coef), DOUBLE_P, ctypes.c_double, ctypes.c_double, DOUBLE_P]
            f.restype = None
    lib.inpipe_mechanical_energy.argtypes = [ctypes.POINTER(Coef), DOUBLE_P]
    lib.inpipe_mechanical_energy.restype = ctypes.c_double
    lib.inpipe_expm.argtypes = [ctypes.c_int, DOUBLE_P, DOUBLE_P]
    lib.inpipe_expm.restype = ctypes.c_int
    for f in (lib.inpipe_phi1_apply, lib.inpipe_phi3_apply):
        f.argtypes = [ctypes.c_int, DOUBLE_P, DOUBLE_P, DOUBLE_P]
        f.restype = ctypes.c_int
    return lib


def doubles(values):
    arr = (ctypes.c_double * len(values))(*values)
    return arr


def coefficients(lib, params, alpha_op) -> Coef:
    p = Table1(**{n: getattr(params, n) for n, *_ in PARAMETER_INFO})
    c = Coef()
    lib.inpipe_coef_from_table1(ctypes.byref(p), alpha_op, ctypes.byref(c))
    return c
