"""Measure where the paper's printed numbers disagree with each other.

Run as::

    python scripts/paper_discrepancies.py [--out docs/paper-discrepancies.md]

Every number in the generated document is computed by this script from the
printed values of the paper (shared/000_60830d8c78510446.txt) and the model
package ``inpipe_model``; nothing is typed in by hand except the printed
values themselves, which are collected, with their equation numbers, in the
"Printed values" block below. The project's rule: the paper is the spec, not
the truth. This script implements what is printed, measures each disagreement
and writes it down; it never fixes a published value and never tunes a
parameter or a gain to match one.

Conventions
-----------
x = (phi, phi_dot, alpha, alpha_dot) = (x1, x2, x3, x4) [rad, rad/s, rad, rad/s]
and u = (T_m, T_s) [N m] as in Eq. 17. Matrix entries are written with numpy's
0-based indices, ``A[3,1]``, together with the paper's 1-based ``A_42``.
Design tools are python-control's (``control.place``, ``control.lqr``,
``control.ctrb``, ``control.lyap``); nothing of them is reimplemented here.
"""
from __future__ import annotations

import argparse
import itertools
import math
import sys
from pathlib import Path

import control as ct
import numpy as np
import sympy as sp
from scipy.optimize import brentq

from inpipe_model import A33, ALPHA_OP, B33, PARAMETER_INFO, TABLE_1, Parameters, make_equations
from inpipe_model.parameters import TABLE_1_IWHEEL_1E4

REPO = Path(__file__).resolve().parent.parent
DEFAULT_OUT = REPO / "docs" / "paper-discrepancies.md"

# --------------------------------------------------------------------------
# Printed values (the only numbers typed in; each with its source)
# --------------------------------------------------------------------------
#: Eq. 34 (and Table 2, "Desire Poles of Pole-placement") [1/s].
P34 = np.array([-50.0, -49.0, -182.0, -10.0])
#: Eq. 35 (= Eq. 36), the pole-placement gain.
K35 = np.array([[18.660, 0.066, -21.909, 5.714], [-0.718, -0.007, 14.964, 0.179]])
#: Table 2, K_Pole-Placement.
K_T2_PP = np.array([[8.1510, -0.3989, -16.7818, 5.6070], [-0.5805, -0.0121, 2.5804, 0.0668]])
#: Eq. 37 (= Eq. 39), the LQR gain.
K37 = np.array([[2.261, 0.018, -10.609, 0.006], [3.08, 0.018, 0.717, 0.088]])
#: Table 2, K_LQR.
K_T2_LQR = np.array([[2.2618, 0.0180, -10.6091, 0.0063], [3.0803, 0.0184, 0.7177, 0.0887]])
#: Eq. 38.
Q38 = np.diag([1.0, 0.0, 1.0, 0.0])
R38 = np.diag([0.1, 0.01])
#: Eq. 43, P_LQR [1/s].
P43 = np.array([-2.02, -1.03 + 1.57j, -1.03 - 1.57j, -0.016])
#: Half a unit of the last printed digit of each printed gain entry.
K35_HALF_ULP = np.full((2, 4), 0.0005)
K37_HALF_ULP = np.array([[0.0005, 0.0005, 0.0005, 0.0005], [0.005, 0.0005, 0.0005, 0.0005]])
K_T2_HALF_ULP = np.full((2, 4), 0.00005)
#: Eq. 33 entries that are neither 0 nor the kinematic 1, with half a unit of
#: their last printed digit: (row, col, printed value, half ulp).
EQ33_ENTRIES = (
    ("A", 1, 2, -94.78, 0.005),
    ("A", 1, 3, 673.05, 0.005),
    ("A", 3, 1, -0.0002, 0.00005),
    ("B", 1, 0, 113.6, 0.05),
    ("B", 3, 1, 3333.0, 0.5),
)
#: The rounded constants of Eq. 19-20: (text, value, decimals printed, what it
#: stands for at alpha_op, its exact value).
EQ19_CONSTANTS = (
    ("0.007", 0.007, 3, "tan^2(alpha_op)", math.tan(ALPHA_OP) ** 2),
    ("1.007", 1.007, 3, "1 + tan^2(alpha_op) = sec^2(alpha_op)", 1.0 + math.tan(ALPHA_OP) ** 2),
    ("0.99", 0.99, 2, "cos(alpha_op)", math.cos(ALPHA_OP)),
    (
        "0.014",
        0.014,
        3,
        "2 sin(alpha_op) tan(alpha_op) sec^2(alpha_op) (the u = 0 Jacobian, see below)",
        2.0 * math.sin(ALPHA_OP) * math.tan(ALPHA_OP) / math.cos(ALPHA_OP) ** 2,
    ),
)
#: Controller sample period of shared/INTERFACE.md [s].
SAMPLE_PERIOD = 1e-3
ALPHA_OP_DEG = 5.0

# --------------------------------------------------------------------------
# Formatting
# --------------------------------------------------------------------------


def f4(x, digits: int = 4) -> str:
    """A real number with ``digits`` significant digits; tiny round-off shown as 0."""
    x = float(x)
    if x == 0.0 or abs(x) < 1e-300:
        return "0"
    return f"{x:.{digits}g}"


def froff(x, floor: float = 1e-9) -> str:
    """A residual: two significant digits, or ``< floor`` when it is round-off (platform-dependent)."""
    return f"< {floor:g}" if abs(float(x)) < floor else f4(x, 2)


def fc(z, digits: int = 4) -> str:
    """A complex number, ``a ± bi`` style (one member of a pair)."""
    z = complex(z)
    if z.imag == 0.0:
        return f4(z.real, digits)
    sign = "+" if z.imag > 0 else "-"
    return f"{f4(z.real, digits)} {sign} {f4(abs(z.imag), digits)}i"


def clean_eigs(ev, rel: float = 1e-12) -> np.ndarray:
    """Eigenvalues with round-off below ``rel`` x max|ev| set to 0, sorted by real part."""
    ev = np.asarray(ev, dtype=complex)
    scale = max(1.0, float(np.max(np.abs(ev)))) if ev.size else 1.0
    re = np.where(np.abs(ev.real) < rel * scale, 0.0, ev.real)
    im = np.where(np.abs(ev.imag) < rel * scale, 0.0, ev.imag)
    out = re + 1j * im
    return out[np.lexsort((out.imag, out.real))]


def fmt_eigs(ev, digits: int = 4) -> str:
    """Eigenvalues with conjugate pairs written once as ``a ± bi``."""
    ev = clean_eigs(ev)
    parts, used = [], [False] * len(ev)
    for i, z in enumerate(ev):
        if used[i]:
            continue
        used[i] = True
        if z.imag != 0.0:
            for j in range(i + 1, len(ev)):
                if not used[j] and abs(ev[j] - z.conjugate()) <= 1e-9 * max(1.0, abs(z)):
                    used[j] = True
                    break
            parts.append(f"{f4(z.real, digits)} ± {f4(abs(z.imag), digits)}i")
        else:
            parts.append(f4(z.real, digits))
    return "[" + ", ".join(parts) + "]"


def fmt_matrix(M, digits: int = 4) -> str:
    """A matrix on one line, rows separated by ';'."""
    M = np.atleast_2d(M)
    return "[" + "; ".join(", ".join(f4(v, digits) for v in row) for row in M) + "]"


def table(header, rows) -> list[str]:
    """A markdown table."""
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return out


# --------------------------------------------------------------------------
# Linearizations
# --------------------------------------------------------------------------


def eq19_linearization(p: Parameters):
    """A and B of Eq. 19-20 exactly as printed, rounded constants included.

    Parameters
    ----------
    p : Parameters
        Table 1 values.

    Returns
    -------
    A, B : ndarray
        4 x 4 and 4 x 2.

    Notes
    -----
    The printed A_23 = Gamma F_N b mu (0.014 R^2 alpha_M - 0.99) / D19 is
    evaluated literally although its bracket subtracts a dimensionless 0.99
    from 0.014 R^2 alpha_M [kg m^2] (see section 1.1 of the document).
    """
    n = p.n_wheels
    D19 = 0.007 * p.R**2 * p.alpha_M + n * p.alpha_m * p.b_leg**2 + p.I_B  # Eq. 19-20 denominator
    cw = n * p.I_wheel
    A = np.zeros((4, 4))
    A[0, 1] = 1.0
    A[2, 3] = 1.0
    A[1, 2] = n * p.F_N * p.b_leg * p.mu * (0.014 * p.R**2 * p.alpha_M - 0.99) / D19
    A[1, 3] = 1.007 * p.R * p.lam * p.g / D19
    A[3, 1] = 1.007 * p.R * p.g * p.lam / cw  # printed with a + sign
    B = np.zeros((4, 2))
    B[1, 0] = 1.0 / D19
    B[3, 1] = 1.0 / cw
    return A, B


def linearizations():
    """Every (A, B) pair the document compares, as {key: (label, A, B)}."""
    out = {}
    out["eq19"] = ("Eq. 19-20 as printed, Table 1",) + eq19_linearization(TABLE_1)
    e = make_equations("paper", TABLE_1, ALPHA_OP)
    out["paper"] = ("Eq. 17 exact Jacobian, hold torque, Table 1",) + e.linearize()
    out["paper_u0"] = ("Eq. 17 exact Jacobian, u = 0, Table 1",) + e.linearize(
        x_op=np.array([0.0, 0.0, ALPHA_OP, 0.0]), u_op=np.zeros(2)
    )
    out["paper_iw"] = ("Eq. 17 exact Jacobian, hold torque, I_wheel = 1e-4",) + make_equations(
        "paper", TABLE_1_IWHEEL_1E4, ALPHA_OP
    ).linearize()
    out["lagrange"] = ("lagrange, hold torque, Table 1",) + make_equations("lagrange", TABLE_1, ALPHA_OP).linearize()
    out["lagrange_iw"] = ("lagrange, hold torque, I_wheel = 1e-4",) + make_equations(
        "lagrange", TABLE_1_IWHEEL_1E4, ALPHA_OP
    ).linearize()
    out["eq19_iw"] = ("Eq. 19-20 as printed, I_wheel = 1e-4",) + eq19_linearization(TABLE_1_IWHEEL_1E4)
    out["eq33"] = ("Eq. 33 as printed", A33.copy(), B33.copy())
    return out


def entry(AB, which: str, i: int, j: int) -> float:
    """One entry of A (``which == "A"``) or B of an (A, B) pair."""
    A, B = AB
    return float((A if which == "A" else B)[i, j])


def lumped(p: Parameters, alpha: float = ALPHA_OP) -> dict:
    """The four lumped quantities the Eq. 17 Jacobian at (0, 0, alpha, 0) depends on.

    D1 = Gamma alpha_m b^2 + I_B + R^2 alpha_M tan^2 [kg m^2]; c_w = Gamma I_wheel
    [kg m^2]; c_f = Gamma mu b F_N [N m] (Eq. 13); c_g sec^2 = lambda R g sec^2 [N m].
    """
    t = math.tan(alpha)
    return {
        "D1": p.n_wheels * p.alpha_m * p.b_leg**2 + p.I_B + p.R**2 * p.alpha_M * t * t,
        "c_w": p.n_wheels * p.I_wheel,
        "c_f": p.n_wheels * p.mu * p.b_leg * p.F_N,
        "c_g_sec2": p.lam * p.R * p.g * (1.0 + t * t),
    }


def implied_by_eq33() -> dict:
    """Lumped quantities implied by Eq. 33 under the structure of the Eq. 17 Jacobian.

    With the hold torque, the Jacobian of Eq. 17 at x_op is
    A[1,2] = -c_f cos(a)/D1, A[1,3] = c_g sec^2/D1, A[3,1] = -c_g sec^2/c_w,
    B[1,0] = 1/D1, B[3,1] = 1/c_w. Solving each printed entry for its lumped
    quantity gives the values below.
    """
    D1 = 1.0 / B33[1, 0]
    cw = 1.0 / B33[3, 1]
    return {
        "D1": D1,
        "c_w": cw,
        "c_f": -A33[1, 2] * D1 / math.cos(ALPHA_OP),
        "c_g_sec2 (from A[1,3])": A33[1, 3] * D1,
        "c_g_sec2 (from A[3,1])": -A33[3, 1] * cw,
    }


def single_parameter_scan(decades: float = 15.0, points_per_decade: int = 40):
    """For each printed Eq. 33 entry and each Table 1 field, the values that reproduce it.

    Only one field is changed at a time (Gamma treated as a real number); the
    entry is that of the "paper" linearization (exact Jacobian of Eq. 17 at the
    hold torque). Roots are bracketed on a logarithmic grid of factors
    10^-decades .. 10^decades times the Table 1 value and refined with brentq.

    Returns
    -------
    dict
        {(which, i, j): {field: [value, ...]}}.
    """
    factors = np.logspace(-decades, decades, int(2 * decades * points_per_decade) + 1)
    logf = np.log10(factors)

    def entries_at(name, f):
        p = TABLE_1.with_values(**{name: getattr(TABLE_1, name) * f})
        AB = make_equations("paper", p, ALPHA_OP).linearize()
        return [entry(AB, w, i, j) for (w, i, j, _, _) in EQ33_ENTRIES]

    result = {(w, i, j): {} for (w, i, j, _, _) in EQ33_ENTRIES}
    for name, *_ in PARAMETER_INFO:
        vals = np.array([entries_at(name, f) for f in factors])
        for k, (w, i, j, target, _) in enumerate(EQ33_ENTRIES):
            h = vals[:, k] - target
            roots = []
            for m in range(len(factors) - 1):
                if h[m] == 0.0:
                    roots.append(factors[m])
                elif h[m] * h[m + 1] < 0.0:
                    g = lambda lf: entries_at(name, 10.0**lf)[k] - target  # noqa: E731
                    roots.append(10.0 ** brentq(g, logf[m], logf[m + 1], xtol=1e-12))
            result[(w, i, j)][name] = [getattr(TABLE_1, name) * f for f in roots]
    return result


# --------------------------------------------------------------------------
# Controllability
# --------------------------------------------------------------------------


def ctrb_ranks(A, B) -> dict:
    """Rank of the controllability matrix of Eq. 22, three ways.

    ``numeric``: numpy's default tolerance (as MATLAB's rank(ctrb(A,B)));
    ``scaled``: the same after scaling each column to unit norm (column
    scaling cannot change the rank); ``exact``: sympy on the exact rationals
    of the float entries. Also the condition number (largest over smallest
    singular value) of the unscaled matrix.
    """
    C = ct.ctrb(A, B)
    s = np.linalg.svd(C, compute_uv=False)
    norms = np.linalg.norm(C, axis=0)
    Cs = C[:, norms > 0] / norms[norms > 0]
    exact = sp.Matrix([[sp.Rational(float(v)) for v in row] for row in C]).rank()
    return {
        "numeric": int(np.linalg.matrix_rank(C)),
        "scaled": int(np.linalg.matrix_rank(Cs)),
        "exact": int(exact),
        "cond": float(s[0] / s[-1]) if s[-1] > 0 else math.inf,
    }


# --------------------------------------------------------------------------
# LQR helpers
# --------------------------------------------------------------------------


def are_residual(A, B, Q, R, S) -> float:
    """||A^T S + S A + Q - S B R^-1 B^T S||_F / ||Q||_F (Eq. 30)."""
    res = A.T @ S + S @ A + Q - S @ B @ np.linalg.solve(R, B.T @ S)
    return float(np.linalg.norm(res) / np.linalg.norm(Q))


def implied_cost_matrix(A, B, Q, R, K) -> dict:
    """The cost matrix P of a given gain and how far K is from being the LQR gain.

    For a stabilizing K, P solves (A - BK)^T P + P (A - BK) + Q + K^T R K = 0
    (``control.lyap``); J = 1/2 x0^T P x0 is the Eq. 28 cost of using K from
    x0. K is the LQR gain of (A, B, Q, R) exactly when K = R^-1 B^T P, and
    then P is the stabilizing solution S of the Riccati equation (Eq. 30).

    Returns
    -------
    dict
        ``stable``; ``P``; ``gain_res`` = ||K - R^-1 B^T P|| / ||K||;
        ``are_res`` = relative ARE residual of P; ``sym_gap``: for the
        symmetric S that K = R^-1 B^T S needs, the two values that the
        symmetry S[1,3] = S[3,1] would have to reconcile.
    """
    Acl = A - B @ K
    stable = bool(np.max(np.linalg.eigvals(Acl).real) < 0.0)
    out = {"stable": stable}
    # B^T S = R K fixes rows 1 and 3 of S (B has entries only there).
    RK = R @ K
    out["sym_gap"] = (RK[0, 3] / B[1, 0], RK[1, 1] / B[3, 1])
    if stable:
        P = ct.lyap(Acl.T, Q + K.T @ R @ K)
        P = 0.5 * (P + P.T)
        out["P"] = P
        out["gain_res"] = float(np.linalg.norm(K - np.linalg.solve(R, B.T @ P)) / np.linalg.norm(K))
        out["are_res"] = are_residual(A, B, Q, R, P)
    return out


def truncate(x, decimals: int):
    """x truncated (toward zero) to ``decimals`` decimals."""
    s = 10.0**decimals
    return np.trunc(np.asarray(x) * s + np.sign(x) * 1e-9) / s


# --------------------------------------------------------------------------
# Symbolic model equations (sympy)
# --------------------------------------------------------------------------


class Symbolic:
    """Eq. 6-10 and 14-16 in sympy, and Euler-Lagrange equations derived from them.

    The equations of motion are written, as Eq. 15-17 are, in the lumped
    constants R, alpha_M, alpha_m, lambda (Eq. 8-9) treated as independent
    positive symbols; the kinetic energy of Eq. 5-6 needs the raw Table 1
    symbols (``raw_*`` attributes). Trigonometric identities are checked after
    rewriting sin, cos and tan of x3 in tau = tan(x3) (|x3| < pi/2), which
    makes every difference a rational function that sympy cancels exactly.
    """

    def __init__(self):
        t = sp.Symbol("t")
        self.t = t
        self.phi = sp.Function("phi")(t)
        self.al = sp.Function("alpha")(t)
        self.phid, self.ald = self.phi.diff(t), self.al.diff(t)
        self.x1, self.x2, self.x3, self.x4 = sp.symbols("x1 x2 x3 x4", real=True)
        self.tau = sp.Symbol("tau", real=True)
        self.Tm, self.Ts = sp.symbols("T_m T_s", real=True)
        lumped_names = "R alpha_M alpha_m lambda Gamma b I_B I_wheel mu F_N g"
        (self.R, self.aM, self.am, self.lam, self.Gam, self.b, self.IB, self.Iw, self.mu, self.FN,
         self.g) = sp.symbols(lumped_names, positive=True)
        S, C = sp.sin(self.al), sp.cos(self.al)
        self.D1 = (self.R * S / C) ** 2 * self.aM + self.Gam * self.b**2 * self.am + self.IB
        # Eq. 7
        self.T7 = sp.Rational(1, 2) * self.D1 * self.phid**2 + sp.Rational(1, 2) * self.Gam * self.Iw * self.ald**2
        self.Tf = self.Gam * self.mu * self.b * self.FN * sp.sin(self.al)  # Eq. 13
        self.grav = self.lam * self.g * self.R * sp.tan(self.al)  # Eq. 9: dV = grav dphi
        # raw Table 1 symbols for Eq. 5-6
        raw = sp.symbols("M_m M_h m r I_WZ I_WX", positive=True)
        self.raw_Mm, self.raw_Mh, self.raw_m, self.raw_r, self.raw_IWZ, self.raw_IWX = raw

    # -------------------------------------------------------------- helpers
    def to_state(self, expr):
        """Replace phi(t), alpha(t) and their derivatives by x1..x4."""
        t = self.t
        rep = [
            (self.phi.diff(t, 2), sp.Symbol("phi_ddot")),
            (self.al.diff(t, 2), sp.Symbol("alpha_ddot")),
            (self.phid, self.x2),
            (self.ald, self.x4),
            (self.phi, self.x1),
            (self.al, self.x3),
        ]
        for a, b in rep:
            expr = expr.subs(a, b)
        return expr

    def reduce(self, expr):
        """expr with sin, cos, tan of x3 written in tau = tan(x3), cancelled and factored."""
        tau = self.tau
        e = expr.subs({sp.sin(self.x3): tau / sp.sqrt(1 + tau**2), sp.cos(self.x3): 1 / sp.sqrt(1 + tau**2),
                       sp.tan(self.x3): tau})
        return sp.factor(sp.cancel(sp.together(e)))

    def show(self, expr) -> str:
        """A reduced expression as text, tau written back as tan(x3)."""
        return str(self.reduce(expr).subs(self.tau, sp.tan(self.x3)))

    def euler_lagrange(self, L, Q_phi, Q_alpha):
        """(phi_ddot, alpha_ddot) from d/dt dL/dq_dot - dL/dq = Q (Eq. 10), in x1..x4."""
        t = self.t
        eqs = [sp.diff(L.diff(q.diff(t)), t) - L.diff(q) - Qq for q, Qq in ((self.phi, Q_phi), (self.al, Q_alpha))]
        pdd, add = self.phi.diff(t, 2), self.al.diff(t, 2)
        sol = sp.solve(eqs, [pdd, add], dict=True)[0]
        return self.to_state(sol[pdd]), self.to_state(sol[add])

    def printed_15_16(self):
        """Eq. 15 and Eq. 16 as printed, in x1..x4."""
        x2, x3, x4 = self.x2, self.x3, self.x4
        R, aM, lam, g, Gam = self.R, self.aM, self.lam, self.g, self.Gam
        S, C, tn = sp.sin(x3), sp.cos(x3), sp.tan(x3)
        den = Gam * self.am * self.b**2 + self.IB + R**2 * aM * tn**2
        pdd = (lam * R * g * (1 + tn**2) * x4 - 2 * R**2 * aM * S / C**3 * x4 * x2
               - Gam * self.mu * self.b * self.FN * S) / den + self.Tm / den
        add = (R**2 * aM * (tn + tn**3) / (Gam * self.Iw)) * x2**2 \
            - (lam * R * g * (1 + tn**2) / (Gam * self.Iw)) * x2 + self.Ts / (Gam * self.Iw)
        return pdd, add

    def printed_26_row2(self):
        """Row x2 of f(x) + g(x)u in Eq. 26 as printed (no 1/C^3 in the Coriolis term)."""
        x2, x3, x4 = self.x2, self.x3, self.x4
        R, aM, lam, g, Gam = self.R, self.aM, self.lam, self.g, self.Gam
        S, tn = sp.sin(x3), sp.tan(x3)
        den = Gam * self.am * self.b**2 + self.IB + R**2 * aM * tn**2
        return (lam * R * g * (1 + tn**2) * x4 - 2 * R**2 * aM * S * x4 * x2
                - Gam * self.mu * self.b * self.FN * S) / den + self.Tm / den

    def subs_params(self, p: Parameters) -> dict:
        """sympy substitution of Table 1 values (lumped and raw symbols)."""
        return {
            self.R: p.R, self.aM: p.alpha_M, self.am: p.alpha_m, self.lam: p.lam, self.Gam: p.n_wheels,
            self.b: p.b_leg, self.IB: p.I_B, self.Iw: p.I_wheel, self.mu: p.mu, self.FN: p.F_N, self.g: p.g,
            self.raw_Mm: p.M_motor, self.raw_Mh: p.M_hull, self.raw_m: p.m_wheel, self.raw_r: p.r_wheel,
            self.raw_IWZ: p.I_wz, self.raw_IWX: p.I_wx,
        }

    def numeric(self, expr, p: Parameters):
        """A float function f(x1, x2, x3, x4, T_m, T_s) of an expression at Table 1 values."""
        e = expr.subs(self.subs_params(p))
        return sp.lambdify((self.x1, self.x2, self.x3, self.x4, self.Tm, self.Ts), e, "math")

    # ------------------------------------------------------ Eq. 5-6 vs Eq. 7
    def inertia_terms(self):
        """The phi inertia d^2T/dphi_dot^2 of Eq. 7 and of Eq. 5-6, term by term, in raw symbols.

        Returns
        -------
        rows : list of (label, Eq. 7 term, Eq. 5-6 term)
        totals : (Eq. 7, Eq. 5-6) full inertias from sympy, for checking the sum of the rows
        alpha : (Eq. 7, Eq. 5-6) alpha inertias d^2T/dalpha_dot^2
        """
        Mm, Mh, m, r, IWZ, IWX = (self.raw_Mm, self.raw_Mh, self.raw_m, self.raw_r, self.raw_IWZ, self.raw_IWX)
        Gam, b, IB, Iw = self.Gam, self.b, self.IB, self.Iw
        R = r + b
        phid, ald, al = self.phid, self.ald, self.al
        S, C, tn = sp.sin(al), sp.cos(al), sp.tan(al)
        aM = Mm + Mh + Gam * m + Gam * IWX / r**2  # Eq. 8
        am = m + IWZ / r**2  # Eq. 8
        T7 = sp.Rational(1, 2) * ((R * S / C) ** 2 * aM + Gam * b**2 * am + IB) * phid**2 \
            + sp.Rational(1, 2) * Gam * Iw * ald**2
        zd = R * tn * phid  # Eq. 3
        T_motor = sp.Rational(1, 2) * Mm * zd**2
        T_hull = sp.Rational(1, 2) * Mh * zd**2 + IB * phid**2
        T_w1 = sp.Rational(1, 2) * ((m * r**2 + IWZ) * (b * C / (b + r)) ** 2 + (m * r**2 + IWX) * S**2) * phid**2
        T_w2 = sp.Rational(1, 2) * Gam * Iw * ald**2
        T6 = T_motor + T_hull + Gam * (T_w1 + T_w2)  # Eq. 5
        x3 = self.x3
        tx, sx, cx = sp.tan(x3), sp.sin(x3), sp.cos(x3)
        rows = [
            ("motor + hull translation", (Mm + Mh) * R**2 * tx**2, (Mm + Mh) * R**2 * tx**2),
            ("wheel mass in alpha_M (Gamma m)", Gam * m * R**2 * tx**2, sp.Integer(0)),
            ("hull rotation (I_B)", IB, 2 * IB),
            ("wheel, I_WX terms", Gam * IWX * R**2 * tx**2 / r**2, Gam * (m * r**2 + IWX) * sx**2),
            ("wheel, I_WZ terms", Gam * b**2 * (m + IWZ / r**2), Gam * (m * r**2 + IWZ) * b**2 * cx**2 / R**2),
        ]
        totals = (self.to_state(T7.diff(phid, 2)), self.to_state(T6.diff(phid, 2)))
        alpha = (T7.diff(ald, 2), T6.diff(ald, 2))
        return rows, totals, alpha


# --------------------------------------------------------------------------
# The document, section by section
# --------------------------------------------------------------------------


def section_linearization(L, facts) -> list[str]:
    out = ["## 1. The linearization: Eq. 19-20 and Eq. 33 against Table 1", ""]
    p = TABLE_1
    out += [
        f"Table 1 gives R = r + b = {f4(p.R)} m, alpha_M = {f4(p.alpha_M, 7)} kg, "
        f"alpha_m = {f4(p.alpha_m, 5)} kg and lambda = {f4(p.lam)} kg (Eq. 8-9). "
        f"The operating point is x_op = (0, 0, {ALPHA_OP_DEG:g} deg, 0) (Sec. 3.1, 4.4).",
        "",
        "### 1.1 The rounded constants of Eq. 19-20",
        "",
        "Printed: Eq. 19-20 evaluate the trigonometric factors at alpha_op = 5 deg with rounded constants.",
        "",
    ]
    rows = []
    truncated = []
    for txt, v, dec, meaning, exact in EQ19_CONSTANTS:
        tr = float(truncate(exact, dec))
        rd = round(exact, dec)
        if abs(tr - v) < 1e-12 and abs(rd - v) > 1e-12:
            truncated.append(txt)
        rows.append([f"`{txt}`", meaning, f4(exact, 6), f4((v - exact) / exact * 100, 3) + " %",
                     f"{tr:.{dec}f}", f"{rd:.{dec}f}"])
    out += table(["printed", "stands for", "exact at 5 deg", "printed vs exact", "exact truncated",
                  "exact rounded"], rows)
    two_tan2 = 2.0 * 0.007
    facts["eq19_truncated"] = truncated
    A0 = L["paper_u0"][1]
    Ah = L["paper"][1]
    d1 = lumped(p)["D1"]
    D19 = 0.007 * p.R**2 * p.alpha_M + p.n_wheels * p.alpha_m * p.b_leg**2 + p.I_B
    out += [
        "",
        f"- {', '.join(truncated)} are the exact values truncated, not rounded, to the printed decimals. "
        f"0.014 is neither: it equals 2 x 0.007 = {two_tan2:g}, i.e. 2 tan^2 with the truncated tan^2 "
        "(sin tan sec^2 ~ tan^2 for a small angle).",
        "- The 0.014 R^2 alpha_M term of A_23 exists only in the Jacobian taken at u = 0, where x_op is not "
        "an equilibrium: dx2/dx3 = (c_f/D1) (2 sin tan sec^2 R^2 alpha_M / D1 - cos) with c_f = Gamma mu b F_N. "
        "Eq. 19 prints the bracket without the 1/D1, so it subtracts the dimensionless 0.99 from "
        "0.014 R^2 alpha_M [kg m^2]: the printed A_23 is dimensionally inconsistent. "
        f"Taken literally with Table 1 it gives {f4(L['eq19'][1][1, 2])}; the exact u = 0 Jacobian gives "
        f"{f4(A0[1, 2])}, the Jacobian at the hold torque (the operating point as an equilibrium, "
        f"what `linearize()` uses) {f4(Ah[1, 2])}.",
        f"- Eq. 19-20's denominator 0.007 R^2 alpha_M + Gamma alpha_m b^2 + I_B = {f4(D19)} kg m^2 versus "
        f"D1 = {f4(d1)} kg m^2 with the exact tan^2 ({f4((D19 - d1) / d1 * 100, 3)} %). "
        "Eq. 29 and the B^T of Eq. 30 print it as Gamma alpha_m b^2 + I_B + 0.007 R^2 alpha_m (lower-case "
        f"alpha_m), which is {f4(p.n_wheels * p.alpha_m * p.b_leg**2 + p.I_B + 0.007 * p.R**2 * p.alpha_m)} kg m^2.",
        "",
        "### 1.2 Entry by entry",
        "",
        "Printed: Eq. 33 says it is Eq. 18-19 'for the robot with the characteristics of Table 1'. "
        "Each column below is computed from Table 1 (except the last); the ratio columns divide Eq. 33 by "
        "the column named.",
        "",
    ]
    keys = ["eq19", "paper", "paper_u0", "lagrange", "paper_iw", "eq33"]
    names = {"eq19": "Eq. 19-20 printed", "paper": "Eq. 17 Jacobian (hold)", "paper_u0": "Eq. 17 Jacobian (u = 0)",
             "lagrange": "lagrange", "paper_iw": "Eq. 17 Jacobian, I_wheel = 1e-4", "eq33": "Eq. 33 printed"}
    header = ["entry"] + [names[k] for k in keys] + ["Eq. 33 / Eq. 19", "Eq. 33 / Eq. 17 (hold)",
                                                     "Eq. 33 / (I_wheel = 1e-4)"]
    rows = []
    for (w, i, j) in [("A", 1, 2), ("A", 1, 3), ("A", 3, 1), ("B", 1, 0), ("B", 3, 1)]:
        vals = {k: entry(L[k][1:], w, i, j) for k in keys}

        def ratio(a, b):
            return f4(a / b) if b != 0 else "(0 in the denominator)"

        rows.append([f"{w}[{i},{j}] ({w}_{i + 1}{j + 1})"] + [f4(vals[k], 6 if k == "eq33" else 4) for k in keys]
                    + [ratio(vals["eq33"], vals["eq19"]), ratio(vals["eq33"], vals["paper"]),
                       ratio(vals["eq33"], vals["paper_iw"])])
    out += table(header, rows)
    out += [
        "",
        "All other entries are 0 or the kinematic 1 in every column (the Eq. 17 Jacobian's A[1,1] = "
        "-2 R^2 alpha_M tan sec^2 x4 / D1 vanishes at x4 = 0).",
        "",
    ]
    return out


def section_implied(scan, facts) -> list[str]:
    p = TABLE_1
    lt = lumped(p)
    im = implied_by_eq33()
    out = [
        "### 1.3 What Eq. 33 implies, and which parameter values would reproduce it",
        "",
        "With the hold torque the Jacobian of Eq. 17 depends on four lumped quantities: "
        "A[1,2] = -c_f cos(alpha_op)/D1, A[1,3] = c_g sec^2/D1, A[3,1] = -c_g sec^2/c_w, B[1,0] = 1/D1, "
        "B[3,1] = 1/c_w, where D1 = Gamma alpha_m b^2 + I_B + R^2 alpha_M tan^2 (phi inertia), "
        "c_w = Gamma I_wheel (alpha inertia), c_f = Gamma mu b F_N (Eq. 13), c_g = lambda R g. "
        "Solving each printed entry of Eq. 33 for its lumped quantity:",
        "",
    ]
    rows = [
        ["D1 [kg m^2]", "1/B[1,0]", f4(im["D1"]), f4(lt["D1"]), f4(im["D1"] / lt["D1"])],
        ["c_w = Gamma I_wheel [kg m^2]", "1/B[3,1]", f4(im["c_w"]), f4(lt["c_w"]), f4(im["c_w"] / lt["c_w"])],
        ["c_f = Gamma mu b F_N [N m]", "-A[1,2]/(B[1,0] cos)", f4(im["c_f"]), f4(lt["c_f"]),
         f4(im["c_f"] / lt["c_f"])],
        ["c_g sec^2 = lambda R g sec^2 [N m]", "A[1,3]/B[1,0]", f4(im["c_g_sec2 (from A[1,3])"]),
         f4(lt["c_g_sec2"]), f4(im["c_g_sec2 (from A[1,3])"] / lt["c_g_sec2"])],
        ["c_g sec^2 = lambda R g sec^2 [N m]", "-A[3,1]/B[3,1]", f4(im["c_g_sec2 (from A[3,1])"]),
         f4(lt["c_g_sec2"]), f4(im["c_g_sec2 (from A[3,1])"] / lt["c_g_sec2"])],
    ]
    out += table(["quantity", "from Eq. 33", "implied by Eq. 33", "Table 1", "implied / Table 1"], rows)
    gap = im["c_g_sec2 (from A[1,3])"] / im["c_g_sec2 (from A[3,1])"]
    # the same identity with every printed entry moved by half a unit of its last digit
    half = {(w, i, j): h for (w, i, j, _, h) in EQ33_ENTRIES}
    lo13 = (A33[1, 3] - half[("A", 1, 3)]) / (B33[1, 0] + half[("B", 1, 0)])
    hi31 = (-A33[3, 1] + half[("A", 3, 1)]) / (B33[3, 1] - half[("B", 3, 1)])
    facts["identity_gap"] = gap
    facts["identity_gap_min"] = lo13 / hi31
    facts["I_wheel_implied"] = im["c_w"] / p.n_wheels
    facts["D1_implied"] = im["D1"]
    facts["A31_iw"] = -lt["c_g_sec2"] / im["c_w"]
    out += [
        "",
        f"- B[3,1] = 3333 = 1/(Gamma I_wheel) implies I_wheel = {f4(im['c_w'] / p.n_wheels)} kg m^2, not "
        f"Table 1's {f4(p.I_wheel)} (factor {f4(im['c_w'] / p.n_wheels / p.I_wheel)}).",
        f"- B[1,0] = 113.6 = 1/D1 implies a phi inertia D1 = {f4(im['D1'])} kg m^2, {f4(im['D1'] / lt['D1'])} "
        f"times Table 1's {f4(lt['D1'])} (e.g. I_B = {f4(im['D1'] - (lt['D1'] - p.I_B))} kg m^2 if only I_B "
        "differed).",
        "- A[1,3] and A[3,1] carry the same lambda R g sec^2. Whatever the parameters, Eq. 17 gives "
        "A[1,3]/B[1,0] = -A[3,1]/B[3,1] (= lambda R g sec^2) and Eq. 19 gives A[1,3]/B[1,0] = "
        f"+A[3,1]/B[3,1] (= 1.007 lambda R g). Eq. 33 has A[1,3]/B[1,0] = {f4(im['c_g_sec2 (from A[1,3])'])} N m "
        f"and -A[3,1]/B[3,1] = {f4(im['c_g_sec2 (from A[3,1])'])} N m: a factor {f4(gap)} apart (at least "
        f"{f4(lo13 / hi31)} with every entry moved by half a unit of its last printed digit), and the sign "
        "that Eq. 19 needs is the wrong one. No parameter set, single or joint, makes Eq. 33 come out of Eq. 17 "
        f"or of Eq. 19. For instance I_wheel = 1e-4, which reproduces B[3,1], gives A[3,1] = "
        f"{f4(-lt['c_g_sec2'] / im['c_w'])} against the printed -0.0002.",
        f"- A[1,2] implies c_f = {f4(im['c_f'])} N m against Table 1's {f4(lt['c_f'])} N m (e.g. F_N = "
        f"{f4(im['c_f'] / (p.n_wheels * p.mu * p.b_leg))} N or mu = {f4(im['c_f'] / (p.n_wheels * p.F_N * p.b_leg))} "
        "if only one of them differed).",
        "",
        "Single-parameter search: each Table 1 field changed alone (all others at Table 1, Gamma treated as a "
        "real number), the exact Jacobian of Eq. 17 at the hold torque, roots searched over 10^-15 .. 10^15 "
        "times the Table 1 value. A cell gives the value(s) of that field that reproduce that Eq. 33 entry "
        "exactly, with the factor to Table 1 in brackets; '-' means none in the range.",
        "",
    ]
    header = ["field (Table 1 value)"] + [f"{w}[{i},{j}] = {v:g}" for (w, i, j, v, _) in EQ33_ENTRIES]
    rows = []
    for name, sym, unit, _ in PARAMETER_INFO:
        cells = []
        for (w, i, j, _, _) in EQ33_ENTRIES:
            roots = scan[(w, i, j)][name]
            cells.append(", ".join(f"{f4(v)} (x{f4(v / getattr(p, name), 3)})" for v in roots) if roots else "-")
        rows.append([f"{name} ({f4(getattr(p, name))} {unit})"] + cells)
    out += table(header, rows)
    common = []
    for name, *_ in PARAMETER_INFO:
        sets = [scan[(w, i, j)][name] for (w, i, j, _, _) in EQ33_ENTRIES]
        if all(sets):
            v0 = sets[0][0]
            if all(any(abs(v - v0) <= 1e-2 * abs(v0) for v in s) for s in sets):
                common.append(name)
    facts["single_common"] = common
    out += [
        "",
        "- Fields that reproduce all five entries with one common value (within 1 %): "
        + (", ".join(common) if common else "**none**") + ".",
    ]
    for (w, i, j, v, _) in EQ33_ENTRIES:
        cand = [(abs(math.log10(r / getattr(p, n))), n, r) for n, *_ in PARAMETER_INFO for r in scan[(w, i, j)][n]]
        if not cand:
            out.append(f"- {w}[{i},{j}] = {v:g}: no single field reproduces it.")
            continue
        best = min(cand)
        facts[f"best_{w}{i}{j}"] = (best[1], best[2])
        out.append(f"- {w}[{i},{j}] = {v:g}: the smallest single change that reproduces it is {best[1]} = "
                   f"{f4(best[2])} (factor {f4(best[2] / getattr(p, best[1]), 3)}).")
    out.append("")
    return out


def section_signs(L, facts) -> list[str]:
    A19, A33_, Ah = L["eq19"][1], L["eq33"][1], L["paper"][1]
    s = lambda v: "+" if v > 0 else ("-" if v < 0 else "0")  # noqa: E731
    out = [
        "### 1.4 Sign structure of A[1,3] and A[3,1]",
        "",
        "Printed: Eq. 19 has A_24 = +1.007 R lambda g/D and A_42 = +1.007 R g lambda/(Gamma I_wheels) (same sign). "
        "Eq. 24-25 (closed loop) print A^_42 = -k22/(Gamma I) - 1.007 R g lambda/(Gamma I), i.e. A_42 < 0, and "
        "Eq. 30 uses the + sign of Eq. 19 again.",
        "",
    ]
    rows = [
        ["Eq. 19 as printed", f4(A19[1, 3]), f4(A19[3, 1]), s(A19[1, 3]) + " / " + s(A19[3, 1]),
         f4(A19[1, 3] * A19[3, 1])],
        ["Eq. 17 exact Jacobian", f4(Ah[1, 3]), f4(Ah[3, 1]), s(Ah[1, 3]) + " / " + s(Ah[3, 1]),
         f4(Ah[1, 3] * Ah[3, 1])],
        ["Eq. 33 as printed", f4(A33_[1, 3]), f4(A33_[3, 1]), s(A33_[1, 3]) + " / " + s(A33_[3, 1]),
         f4(A33_[1, 3] * A33_[3, 1])],
    ]
    out += table(["source", "A[1,3] (A_24)", "A[3,1] (A_42)", "signs", "product A_24 A_42"], rows)
    out += [
        "",
        "Eq. 33 has the signs of the exact Jacobian of Eq. 17 (and of Eq. 24), not those of Eq. 19. "
        "The sign of the product decides the character of the phi_dot <-> alpha_dot coupling: negative "
        "gives an oscillation (section 2), positive a real pair of poles (one unstable).",
        "",
    ]
    return out


def section_open_loop(L, facts) -> list[str]:
    out = ["## 2. Open-loop poles, the fast oscillation, controllability (Eq. 22)", ""]
    rows = []
    ranks = {}
    for k in ["eq33", "eq19", "paper", "paper_iw", "lagrange", "lagrange_iw", "eq19_iw"]:
        label, A, B = L[k]
        r = ctrb_ranks(A, B)
        ranks[k] = r
        rows.append([label, fmt_eigs(np.linalg.eigvals(A)), r["numeric"], r["scaled"], r["exact"], f4(r["cond"], 3)])
    out += table(["A, B", "eigenvalues of A [1/s]", "rank ctrb (numpy default tol)", "rank (columns scaled)",
                  "rank (exact)", "cond(ctrb)"], rows)
    p = TABLE_1
    lt, li = lumped(p), lumped(TABLE_1_IWHEEL_1E4)
    w1 = lt["c_g_sec2"] / math.sqrt(lt["D1"] * lt["c_w"])
    w2 = li["c_g_sec2"] / math.sqrt(li["D1"] * li["c_w"])
    ev_p = clean_eigs(np.linalg.eigvals(L["paper"][1]))
    ev_i = clean_eigs(np.linalg.eigvals(L["paper_iw"][1]))
    ev33 = clean_eigs(np.linalg.eigvals(A33))
    nyq = math.pi / SAMPLE_PERIOD
    facts["eig33"] = ev33
    facts["omega_fast"] = (np.abs(ev_p.imag).max(), np.abs(ev_i.imag).max())
    low = [L[k][0] for k, r in ranks.items() if r["numeric"] < 4]
    facts["ctrb_numeric_low"] = low
    out += [
        "",
        f"- Eq. 33's open loop has an unstable real pole at {f4(ev33.real.max())} 1/s and a slow oscillation at "
        f"{f4(np.abs(ev33.imag).max())} rad/s.",
        "- Eq. 17 with Table 1 has a fast oscillation from the lambda R g (1 + tan^2 alpha) coupling between "
        "phi_dot and alpha_dot: omega ~ lambda R g sec^2 / sqrt(D1 Gamma I_wheel) = "
        f"{f4(w1)} rad/s (eigenvalue: {f4(np.abs(ev_p.imag).max())} rad/s, period "
        f"{f4(2 * math.pi / np.abs(ev_p.imag).max())} s); with I_wheel = 1e-4 it is {f4(w2)} rad/s "
        f"(eigenvalue: {f4(np.abs(ev_i.imag).max())} rad/s). Both are far above Eq. 33's and above the "
        f"Nyquist frequency pi/h = {f4(nyq)} rad/s of the interface's controller period h = {SAMPLE_PERIOD:g} s.",
        "- The lagrange linearization has no such coupling: A is a chain x4 -> x3 -> x2 -> x1 and all four "
        "poles are 0.",
        "- Eq. 22 (rank 4) holds exactly for every pair: with B = [b1 e2, b2 e4] (b1 = B[1,0], b2 = B[3,1]), "
        "AB = [b1 (e1 + A[3,1] e4), b2 (A[1,3] e2 + e3)] through the kinematic 1s of A, so [B, AB] spans R^4 "
        "whenever b1 and b2 are nonzero. A numerical rank with the default tolerance (numpy's, like MATLAB's "
        f"rank(ctrb(A,B))) gives {min(r['numeric'] for r in ranks.values())} instead for: {'; '.join(low)}; "
        "their entries span so many decades (condition number column) that the small singular values fall "
        "under the tolerance. Scaling the columns, which cannot change the rank, gives 4.",
        "",
    ]
    return out


def pole_distance(ev1, ev2) -> float:
    """max |ev1 - ev2| over the best one-to-one matching of two sets of 4 poles."""
    ev1, ev2 = np.asarray(ev1, dtype=complex), np.asarray(ev2, dtype=complex)
    return float(min(np.max(np.abs(ev1 - ev2[list(perm)])) for perm in itertools.permutations(range(len(ev2)))))


def rounding_corners(A, B, K, half_ulp):
    """Closed-loop eigenvalues of A - B K' for every K' at a corner of the print-rounding box of K.

    Each entry moves by +- its half unit of the last printed digit; 2^8 corners.
    """
    out = []
    for signs in itertools.product((-1.0, 1.0), repeat=K.size):
        Kc = K + np.reshape(signs, K.shape) * half_ulp
        out.append(np.linalg.eigvals(A - B @ Kc))
    return out


def section_pole_placement(L, facts) -> list[str]:
    out = ["## 3. Pole placement (Eq. 34-35, Table 2)", ""]
    diff = np.abs(K35 - K_T2_PP)
    out += [
        f"Printed: Eq. 35 K = {fmt_matrix(K35, 6)}; Table 2 K = {fmt_matrix(K_T2_PP, 6)}, both for the poles "
        f"P = {fmt_matrix(P34)} (Eq. 34, Table 2). The two gains differ by up to {f4(diff.max())} "
        f"(entry-wise relative difference up to {f4((diff / np.abs(K35)).max())}); they are not roundings of "
        "each other.",
        "",
    ]
    Kp = ct.place(A33, B33, P34)
    rows = []
    for name, K in [("Eq. 35", K35), ("Table 2", K_T2_PP), ("control.place(A33, B33, P34)", Kp)]:
        ev = clean_eigs(np.linalg.eigvals(A33 - B33 @ K))
        rows.append([name, fmt_eigs(ev), froff(pole_distance(ev, P34)) if pole_distance(ev, P34) < 1e-6
                     else f4(pole_distance(ev, P34)), f4(ev.real.max()),
                     "yes" if ev.real.max() < 0 else "**no**"])
    out += table(["gain", "eig(A33 - B33 K) [1/s]", "max distance to Eq. 34 poles [1/s]", "max real part",
                  "stable"], rows)
    ev_t2 = clean_eigs(np.linalg.eigvals(A33 - B33 @ K_T2_PP))
    ev_35 = clean_eigs(np.linalg.eigvals(A33 - B33 @ K35))
    ev_pl = clean_eigs(np.linalg.eigvals(A33 - B33 @ Kp))
    err_pl = pole_distance(ev_pl, P34)
    c35 = rounding_corners(A33, B33, K35, K35_HALF_ULP)
    ct2 = rounding_corners(A33, B33, K_T2_PP, K_T2_HALF_ULP)
    shift35 = max(pole_distance(e, ev_35) for e in c35)
    near35 = min(pole_distance(e, P34) for e in c35)
    t2_min_unstable = min(float(np.max(e.real)) for e in ct2)
    facts["pp"] = {"ev35": ev_35, "evT2": ev_t2, "Kplace": Kp}
    out += [
        "",
        f"- Eq. 35 on A33, B33 is {'stable' if ev_35.real.max() < 0 else 'unstable'} but its poles "
        f"{fmt_eigs(ev_35)} are not the requested {fmt_matrix(P34)}. Moving every entry of Eq. 35 by half a "
        f"unit of its last printed digit (all 256 corners) moves the poles by at most {f4(shift35, 3)} 1/s; the "
        f"closest any corner gets to Eq. 34 is {f4(near35)} 1/s. Print rounding does not explain it.",
        f"- Table 2's pole-placement gain makes the loop on A33, B33 unstable: eigenvalues "
        f"{', '.join(fc(z) for z in ev_t2 if z.real > 0)} 1/s in the right half plane (at every corner of its "
        f"print rounding the largest real part is at least {f4(t2_min_unstable)} 1/s).",
        f"- control.place on A33, B33 places the poles of Eq. 34 (pole error {froff(err_pl)} 1/s) with the gain "
        f"{fmt_matrix(Kp)}. With two inputs the gain that places four poles is not unique, so this gain "
        "differing from Eq. 35 is not itself a discrepancy; the closed-loop poles of the printed gains are.",
        "",
        "The printed gains on the other linearizations (max real part of eig(A - B K), 1/s; negative = stable; "
        "in brackets the max distance of the poles to Eq. 34, for the pole-placement gains):",
        "",
    ]
    rows = []
    placed = []
    for k in ["eq33", "eq19", "paper", "paper_iw", "lagrange", "lagrange_iw"]:
        label, A, B = L[k]
        cells = []
        for K in (K35, K_T2_PP, K37, K_T2_LQR):
            ev = np.linalg.eigvals(A - B @ K)
            c = f4(np.max(ev.real))
            if K is K35 or K is K_T2_PP:
                dist = pole_distance(ev, P34)
                c += f" ({f4(dist, 3)})"
                if dist < 0.01 * np.max(np.abs(P34)):
                    placed.append((label, "Eq. 35" if K is K35 else "Table 2"))
            cells.append(c)
        rows.append([label] + cells)
    out += table(["A, B", "Eq. 35", "Table 2 pole placement", "Eq. 37", "Table 2 LQR"], rows)
    facts["pp_placed_anywhere"] = placed
    out += ["",
            ("No linearization computed here makes either printed pole-placement gain place the Eq. 34 poles "
             "(to 1 % of the largest)." if not placed else
             "Printed gains that place the Eq. 34 poles (to 1 %): " + "; ".join(f"{b} on {a}" for a, b in placed)),
            ""]
    return out


def section_lqr(L, facts) -> list[str]:
    out = ["## 4. LQR (Eq. 28-31, 37-39, 43, Table 2)", ""]
    tr = truncate(K_T2_LQR, 3)
    rd = np.round(K_T2_LQR, 3)
    agree_trunc = np.all(np.abs(tr - K37) < 1e-9)
    n_round_differ = int(np.sum(np.abs(rd - K37) > 1e-9))
    d = np.abs(K37 - K_T2_LQR)
    out += [
        f"Printed: Eq. 37 K = {fmt_matrix(K37, 6)}; Table 2 K = {fmt_matrix(K_T2_LQR, 6)}; Q = diag(1, 0, 1, 0), "
        "R = diag(0.1, 0.01) (Eq. 38); closed-loop poles P_LQR = [-2.02, -1.03 ± 1.57i, -0.016] (Eq. 43).",
        "",
        f"- Eq. 37 and Table 2 differ by at most {f4(d.max())}. "
        + (f"Eq. 37 is Table 2 truncated to three decimals in every entry, so they agree to the printed digits; "
           f"rounding Table 2 to three decimals would differ from Eq. 37 in {n_round_differ} of 8 entries."
           if agree_trunc else
           f"Eq. 37 is not Table 2 truncated to three decimals; rounding differs in {n_round_differ} of 8 entries."),
        "",
    ]
    K, S, E = ct.lqr(A33, B33, Q38, R38)
    facts["eq37_is_truncated_T2"] = bool(agree_trunc)
    facts["lqr33"] = (K, E)
    rows = []
    for name, Kx in [("Eq. 37", K37), ("Table 2", K_T2_LQR), ("control.lqr(A33, B33, Q, R)", K)]:
        ev = clean_eigs(np.linalg.eigvals(A33 - B33 @ Kx))
        rows.append([name, fmt_matrix(Kx), fmt_eigs(ev), f4(pole_distance(ev, P43))])
    rows.append(["Eq. 43 (printed poles)", "", fmt_eigs(P43), "0"])
    out += table(["gain", "K", "eig(A33 - B33 K) [1/s]", "max distance to Eq. 43 [1/s]"], rows)
    ev37 = clean_eigs(np.linalg.eigvals(A33 - B33 @ K37))
    facts["ev37"] = ev37
    out += [
        "",
        f"- The Riccati residual of control.lqr's S is {froff(are_residual(A33, B33, Q38, R38, S))} "
        "(relative); its gain is the LQR gain of Eq. 32-33 with Eq. 38.",
        f"- Neither the printed gain nor the computed one has Eq. 43's poles: Eq. 37 gives {fmt_eigs(ev37)}, "
        f"control.lqr {fmt_eigs(E)}.",
        "- Eq. 28 scaled by any constant (see section 5.4) leaves the LQR gain unchanged: control.lqr with "
        f"(2Q, 2R) differs from (Q, R) by {froff(np.abs(ct.lqr(A33, B33, 2 * Q38, 2 * R38)[0] - K).max())}.",
        "",
        "### 4.1 Is Eq. 37 an LQR gain at all? (Eq. 29-30)",
        "",
        "K = R^-1 B^T S (Eq. 29) with B = B33 fixes rows 1 and 3 of S: S[1,:] = (R K)[0,:]/B[1,0] and "
        "S[3,:] = (R K)[1,:]/B[3,1]. Any S solving the Riccati equation (Eq. 30) is symmetric, so the two "
        "expressions for S[1,3] = S[3,1] must agree. For a given stabilizing K the cost matrix P of the loop "
        "((A - BK)^T P + P (A - BK) + Q + K^T R K = 0, control.lyap) equals S exactly when K is optimal.",
        "",
    ]
    rows = []
    for name, Kx, ulp in [("Eq. 37", K37, K37_HALF_ULP), ("Table 2", K_T2_LQR, K_T2_HALF_ULP),
                          ("control.lqr", K, None)]:
        r = implied_cost_matrix(A33, B33, Q38, R38, Kx)
        a, b = r["sym_gap"]
        if ulp is not None:
            a_lo = (R38[0, 0] * (Kx[0, 3] - ulp[0, 3])) / B33[1, 0]
            a_hi = (R38[0, 0] * (Kx[0, 3] + ulp[0, 3])) / B33[1, 0]
            b_lo = (R38[1, 1] * (Kx[1, 1] - ulp[1, 1])) / B33[3, 1]
            b_hi = (R38[1, 1] * (Kx[1, 1] + ulp[1, 1])) / B33[3, 1]
            inter = f"[{f4(a_lo)}, {f4(a_hi)}] vs [{f4(b_lo)}, {f4(b_hi)}]"
            overlap = "no" if (a_lo > b_hi or b_lo > a_hi) else "yes"
        else:
            inter, overlap = "-", "-"
        rows.append([name, f4(a), f4(b), f4(a / b), inter, overlap, froff(r["gain_res"]), froff(r["are_res"])])
    out += table(["gain", "S[1,3] from row 1", "S[3,1] from row 3", "ratio",
                  "intervals within print rounding", "overlap", "norm(K - R^-1 B^T P) / norm(K)",
                  "ARE residual of P (rel.)"], rows)
    r37 = implied_cost_matrix(A33, B33, Q38, R38, K37)
    P37 = r37["P"]
    facts["r37"] = r37
    facts["P37_over_S"] = (P37[0, 0] / S[0, 0], P37[2, 2] / S[2, 2])
    out += [
        "",
        "- No symmetric S gives Eq. 37 (or Table 2) through K = R^-1 B^T S with B33, even allowing for the "
        "print rounding of the two entries involved; so Eq. 37 is not the LQR gain of A33, B33, Q, R for "
        "any S solving Eq. 30.",
        f"- The cost of using Eq. 37 on A33, from a unit error in phi or in alpha: P[0,0]/S[0,0] = "
        f"{f4(P37[0, 0] / S[0, 0])}, P[2,2]/S[2,2] = {f4(P37[2, 2] / S[2, 2])} (1 for an optimal gain).",
        "",
        "### 4.2 Was Eq. 37 designed on another A, B?",
        "",
        "control.lqr with Eq. 38's Q and R on each linearization, nothing tuned. The distance column is "
        "max abs(K - K37) / max abs(K37).",
        "",
    ]
    rows = []
    dists = []
    for k in ["eq33", "eq19", "paper", "paper_iw", "lagrange", "lagrange_iw", "eq19_iw"]:
        label, A, B = L[k]
        Kk, Sk, Ek = ct.lqr(A, B, Q38, R38)
        dist = np.abs(Kk - K37).max() / np.abs(K37).max()
        dists.append(dist)
        rows.append([label, fmt_matrix(Kk, 3), fmt_eigs(Ek, 3), froff(are_residual(A, B, Q38, R38, Sk)),
                     f4(dist, 3), f4(pole_distance(Ek, P43), 3)])
    out += table(["A, B", "K_LQR", "closed-loop poles [1/s]", "ARE residual (rel.)", "distance to Eq. 37",
                  "max pole distance to Eq. 43 [1/s]"], rows)
    facts["lqr_min_distance"] = min(dists)
    out += [
        "",
        f"None of them reproduces Eq. 37 (smallest distance {f4(min(dists), 3)}) or Eq. 43. "
        "(For the Table 1 Eq. 17 / Eq. 19 pairs the Riccati problem "
        "is badly scaled, see the condition numbers of section 2; the residual column says how well it was "
        "solved.)",
        "",
    ]
    return out


def model_comparison(sym: Symbolic) -> dict:
    """The symbolic comparisons of section 5 (sympy), as expressions.

    Keys: ``lagrange``, ``gyroscopic``, ``eq2`` (each a pair phi_ddot,
    alpha_ddot derived by Euler-Lagrange), ``printed`` (Eq. 15-16), and the
    reduced differences ``printed - <key>``.
    """
    T7 = sym.T7
    out = {
        "printed": sym.printed_15_16(),
        # gravity of Eq. 9 as the generalized force -lambda g R tan(alpha) on phi
        "lagrange": sym.euler_lagrange(T7, sym.Tm - sym.Tf - sym.grav, sym.Ts),
        # Eq. 9's dV/dphi multiplied by phi_dot put into L as if it were a potential
        "gyroscopic": sym.euler_lagrange(T7 - sym.grav * sym.phid, sym.Tm - sym.Tf, sym.Ts),
        # V = lambda g z with z = R phi tan(alpha) of Eq. 2
        "eq2": sym.euler_lagrange(T7 - sym.lam * sym.g * sym.R * sym.phi * sp.tan(sym.al), sym.Tm - sym.Tf, sym.Ts),
    }
    for k in ("lagrange", "gyroscopic", "eq2"):
        out["diff_" + k] = tuple(sym.reduce(a - b) for a, b in zip(out["printed"], out[k]))
    return out


def section_model(sym: Symbolic, facts) -> list[str]:
    out = ["## 5. The model equations", ""]
    p = TABLE_1
    sub = sym.subs_params(p)
    # ---- 5.1 Eq. 6 vs Eq. 7
    rows_t, totals, alpha_in = sym.inertia_terms()
    check7 = sym.reduce(sum(r[1] for r in rows_t) - totals[0])
    check6 = sym.reduce(sum(r[2] for r in rows_t) - totals[1])
    at = {sym.x3: ALPHA_OP}
    rows = []
    for label, e7, e6 in rows_t:
        v7 = float(e7.subs(sub).subs(at))
        v6 = float(e6.subs(sub).subs(at))
        rows.append([label, f"`{e7}`", f"`{e6}`", f4(v7), f4(v6)])
    c7 = float(totals[0].subs(sub).subs(at))
    c6 = float(totals[1].subs(sub).subs(at))
    rows.append(["**total**", "", "", f4(c7), f4(c6)])
    a7 = float(alpha_in[0].subs(sub))
    a6 = float(alpha_in[1].subs(sub))
    facts["inertia_ratio"] = (c7 / c6, a6 / a7)
    out += [
        "### 5.1 Eq. 5-6 against Eq. 7 (kinetic energy)",
        "",
        "Printed: Eq. 6 writes T_Hull = 1/2 M_h z_dot^2 + I_B phi_dot^2 (no 1/2), "
        "T_w1 = 1/2 {(m r^2 + I_WZ)(b C/(b+r))^2 + (m r^2 + I_WX) S^2} phi_dot^2 and "
        "T_w2 = 1/2 Gamma I_wheel alpha_dot^2, summed as T = T_motor + T_Hull + Gamma (T_w1 + T_w2) (Eq. 5). "
        "Eq. 7 writes T = 1/2 {R^2 tan^2 alpha_M + Gamma b^2 alpha_m + I_B} phi_dot^2 + "
        "1/2 Gamma I_wheel alpha_dot^2 with alpha_M, alpha_m of Eq. 8.",
        "",
        "The phi inertia d^2T/dphi_dot^2 term by term (sympy, z_dot = R tan(alpha) phi_dot from Eq. 3, "
        "R = r + b; values at alpha = 5 deg with Table 1, kg m^2). The rows add up to sympy's full "
        f"second derivative of each T (remainders `{check7}` and `{check6}`).",
        "",
    ]
    out += table(["term", "Eq. 7", "Eq. 5-6", "Eq. 7 value", "Eq. 5-6 value"], rows)
    out += [
        "",
        f"- Phi inertia: Eq. 7 / Eq. 5-6 = {f4(c7 / c6)}. Eq. 7 adds the wheels' translation (Gamma m), "
        "halves the I_B term (Eq. 6 has no 1/2), and replaces both wheel-spin terms: the I_WX part by "
        "Gamma (I_WX/r^2) R^2 tan^2 inside alpha_M, the I_WZ part by Gamma b^2 alpha_m.",
        f"- Alpha inertia: Eq. 7 has Gamma I_wheel = {f4(a7)} kg m^2; Eq. 5 multiplies T_w2, which already "
        f"carries Gamma, by Gamma again: Gamma^2 I_wheel = {f4(a6)} kg m^2 (ratio {f4(a6 / a7)}).",
        "- The project uses Eq. 7 (as Eq. 15-17 do).",
        "",
    ]
    # ---- 5.2 Eq. 15-16 vs Euler-Lagrange
    mc = model_comparison(sym)
    exact_9 = sym.show(sp.diff(sym.to_state(sym.grav), sym.x3))
    dl, dg, d2 = mc["diff_lagrange"], mc["diff_gyroscopic"], mc["diff_eq2"]
    facts["gyro_exact"] = all(e == 0 for e in dg)
    tau = sym.tau
    back = lambda e: str(e.subs(tau, sp.tan(sym.x3)))  # noqa: E731
    out += [
        "### 5.2 Eq. 15-16 against the Euler-Lagrange equations of Eq. 7-10 and 14",
        "",
        "Printed: Eq. 15 has +lambda R g (1 + tan^2 alpha) alpha_dot in the numerator of phi_ddot; Eq. 16 has "
        "-lambda R g (1 + tan^2 alpha) phi_dot / (Gamma I_wheel) in alpha_ddot; the generalized forces (Eq. 14) "
        "have no gravity term.",
        "",
        "Derived with sympy from T of Eq. 7 by Eq. 10, with Q of Eq. 14 and gravity from Eq. 9. "
        "dV = lambda g R tan(alpha) dphi is not an exact differential (d/dalpha of lambda g R tan(alpha) is "
        f"`{exact_9}`, not 0; z = integral of R tan(alpha) dphi depends on the path), so gravity enters as the "
        "generalized force Q_phi = -lambda g R tan(alpha) and nothing on alpha. This is the \"lagrange\" model.",
        "",
        "Printed minus derived (sympy; D1 = Gamma alpha_m b^2 + I_B + R^2 alpha_M tan^2):",
        "",
        f"- phi_ddot: `{back(dl[0])}`",
        f"- alpha_ddot: `{back(dl[1])}`",
        "",
        "So the printed equations differ from the derived ones by lambda R g (sec^2(alpha) alpha_dot + tan(alpha))/D1 "
        "in phi_ddot (the printed alpha_dot term, and the missing gravity torque) and by "
        "-lambda R g sec^2(alpha) phi_dot/(Gamma I_wheel) in alpha_ddot.",
        "",
        "The printed equations follow exactly (differences "
        f"`{back(dg[0])}` and `{back(dg[1])}`) from Euler-Lagrange with the Lagrangian "
        "L = T - lambda g R tan(alpha) phi_dot, i.e. with Eq. 9's dV/dphi put into L multiplied by phi_dot "
        "where d phi stands. That term is gyroscopic: it puts +lambda R g sec^2 alpha_dot into D1 phi_ddot and "
        "-lambda R g sec^2 phi_dot into Gamma I_wheel alpha_ddot, whose powers cancel, so in Eq. 15-17 gravity "
        "does no work and holding or lifting the robot in the vertical pipe costs no torque (section 6). "
        "A third reading, V = lambda g z with z = R phi tan(alpha) of Eq. 2, gives neither (differences "
        f"`{back(d2[0])}` and `{back(d2[1])}`).",
        "",
    ]
    # ---- numbers at a sample state
    xs = (0.0, 0.5, ALPHA_OP + 0.02, 0.1)
    us = (0.1, 0.0)
    rows = []
    cons = []
    for pp, plabel in [(TABLE_1, "Table 1"), (TABLE_1_IWHEEL_1E4, "I_wheel = 1e-4")]:
        y = (*xs, 0.0)
        rp = make_equations("paper", pp, ALPHA_OP).rhs(y, *us)
        rl = make_equations("lagrange", pp, ALPHA_OP).rhs(y, *us)
        sp_p = [sym.numeric(e, pp)(*xs, *us) for e in mc["printed"]]
        sp_l = [sym.numeric(e, pp)(*xs, *us) for e in mc["lagrange"]]
        cons += [abs(sp_p[0] - rp[1]) / abs(rp[1]), abs(sp_p[1] - rp[3]) / abs(rp[3]),
                 abs(sp_l[0] - rl[1]) / abs(rl[1]), abs(sp_l[1] - rl[3]) / abs(rl[3])]
        if plabel == "Table 1":
            facts["sample"] = (xs, us, sp_p, sp_l)
        rows.append([plabel, "phi_ddot [rad/s^2]", f4(sp_p[0]), f4(sp_l[0]), f4(sp_p[0] - sp_l[0])])
        rows.append([plabel, "alpha_ddot [rad/s^2]", f4(sp_p[1]), f4(sp_l[1]), f4(sp_p[1] - sp_l[1])])
    out += [
        f"At the sample state x = ({xs[0]:g}, {xs[1]:g} rad/s, {math.degrees(xs[2]):.4g} deg, {xs[3]:g} rad/s), "
        f"u = ({us[0]:g}, {us[1]:g}) N m:",
        "",
    ]
    out += table(["parameters", "quantity", "Eq. 15-16 printed", "Euler-Lagrange (lagrange)", "difference"], rows)
    out += [
        "",
        f"(The sympy expressions agree with the project's `paper` and `lagrange` right-hand sides to "
        f"{froff(max(cons), 1e-12)} relative.)",
        "",
    ]
    # energy balance at the sample state
    eP = make_equations("paper", TABLE_1, ALPHA_OP)
    eL = make_equations("lagrange", TABLE_1, ALPHA_OP)
    y = (*xs, 0.0)
    T7s = sym.to_state(sym.T7).subs(sub)
    Tgrad = [float(T7s.diff(v).subs({sym.x2: xs[1], sym.x3: xs[2], sym.x4: xs[3]}))
             for v in (sym.x2, sym.x3, sym.x4)]

    def dTdt(rhs):
        return Tgrad[0] * rhs[1] + Tgrad[1] * rhs[2] + Tgrad[2] * rhs[3]

    Pin = (us[0] - eP.friction_torque(xs[2])) * xs[1] + us[1] * xs[3]
    rp, rl = eP.rhs(y, *us), eL.rhs(y, *us)
    dV_p = p.lam * p.g * rp[4]
    dV_l = p.lam * p.g * rl[4]
    facts["energy"] = (dTdt(rp) + dV_p - Pin, dTdt(rl) + dV_l - Pin, dV_p)
    out += [
        "Energy balance at the same state, Table 1 (V = lambda g z, z_dot = R tan(alpha) phi_dot; "
        f"input power (T_m - T_f) phi_dot + T_s alpha_dot = {f4(Pin)} W):",
        "",
    ]
    out += table(["model", "dT/dt [W]", "dV/dt [W]", "d(T+V)/dt - input power [W]"], [
        ["paper (Eq. 15-17)", f4(dTdt(rp)), f4(dV_p), f4(dTdt(rp) + dV_p - Pin)],
        ["lagrange", f4(dTdt(rl)), f4(dV_l), froff(dTdt(rl) + dV_l - Pin, 1e-12)],
    ])
    out += [
        "",
        "In Eq. 15-17 dT/dt equals the input power, so the lift power lambda g z_dot appears from nothing.",
        "",
    ]
    # ---- 5.3 Eq. 26
    v26 = sym.numeric(sym.printed_26_row2(), TABLE_1)(*xs, *us)
    v15 = sym.numeric(mc["printed"][0], TABLE_1)(*xs, *us)
    out += [
        "### 5.3 Eq. 26",
        "",
        "Printed: Eq. 26's f(x) writes the Coriolis term as 2 R^2 alpha_M S_x3 x4 x2, without the 1/C^3 of "
        f"Eq. 15 and 17 (1/cos^3(5 deg) = {f4(1 / math.cos(ALPHA_OP) ** 3, 6)}). At the sample state its x2 row "
        f"gives {f4(v26, 7)} rad/s^2 against Eq. 17's {f4(v15, 7)} (difference {f4(v26 - v15, 3)}). "
        "Eq. 26 also lists only the x2 and x4 rows of f(x) (four rows of g(x)). The project uses Eq. 17.",
        "",
    ]
    # ---- 5.4 Eq. 28 and text
    out += [
        "### 5.4 Eq. 28 and the labels of Sec. 3.1",
        "",
        "- Eq. 28 (and Eq. 44-45) write J = 1/2 integral(X^T Q X + u^T R u) dt on the first line and the same "
        "integral without the 1/2 on the second: the two differ by a factor 2. The gain does not depend on "
        "it (section 4); the printed cost values J_LQR = 158246446.80 and J_PP = 3999219787.46 do, and "
        "which of the two they are is not said (see the placeholder section below).",
        "- Sec. 3.1 states the operating point as [phi, alpha, alpha_dot] = [x2, x3, x4] = [0, 5 pi/180, 0]; "
        "by Eq. 17 x2 is phi_dot, not phi, and phi = x1 is the state left out. Sec. 4.4 repeats "
        "[0, 5 pi/180, 0]. The project uses x_op = (0, 0, 5 deg, 0), i.e. phi_dot = alpha_dot = 0, alpha = 5 deg "
        "(phi does not enter the equations).",
        "- Table 2 labels the four desired poles [theta_dot, alpha_dot, alpha_dot]; Eq. 43 labels the LQR "
        "frequency omega_P.P; Eq. 29's second line writes R^-1 as diag(R11, R22) (it is diag(1/R11, 1/R22) "
        "= diag(10, 100)); Eq. 30 writes B as a 4 x 4 matrix; Eq. 25 puts lambda-hat - 1 in position 34 and "
        "0 in position 33 (det(lambda I - A) needs -1 and lambda-hat). Eq. 22 and Eq. 29-30 are stated "
        "for the symbolic Eq. 19-20.",
        "",
    ]
    return out


def section_hold(facts) -> list[str]:
    out = ["## 6. Hold torque at the operating point", ""]
    rows = []
    p = TABLE_1
    for name in ["paper", "lagrange", "eq33"]:
        e = make_equations(name, p, ALPHA_OP)
        x_op, u_op = e.operating_point()
        rows.append([name, f4(u_op[0], 5), f4(u_op[1], 5)])
        facts["hold_" + name] = u_op
    tf = p.n_wheels * p.mu * p.b_leg * p.F_N * math.sin(ALPHA_OP)
    tg = p.lam * p.g * p.R * math.tan(ALPHA_OP)
    out += table(["equations", "T_m [N m]", "T_s [N m]"], rows)
    out += [
        "",
        f"- paper: T_m = Gamma mu b F_N sin(alpha_op) = {f4(tf, 5)} N m (Eq. 13 friction only; gravity does no "
        "work in Eq. 15-17, section 5.2).",
        f"- lagrange: the same plus lambda g R tan(alpha_op) = {f4(tg, 5)} N m, total {f4(tf + tg, 5)} N m.",
        "- eq33: 0, since Eq. 33 is written as dx/dt = A33 (x - x_op) + B33 u with no offset: x_op is an "
        "equilibrium at u = 0.",
        "- T_s = 0 in all three. The paper's control law u = -K X (Eq. 23, 27) has no u_op; the project's "
        "law is u = u_op - K (x - x_ref) with the model's hold torque (shared/INTERFACE.md).",
        "",
    ]
    return out


def section_project() -> list[str]:
    return [
        "## 7. What the project does about each finding",
        "",
        "The project implements the printed version and offers a consistent alternative beside it; it "
        "changes no published value.",
        "",
        "| finding | printed (implemented as is) | consistent alternative offered beside it |",
        "|---|---|---|",
        "| Eq. 15-17 vs Euler-Lagrange (gravity, sections 5.2, 6) | `equations = \"paper\"` | "
        "`equations = \"lagrange\"` |",
        "| Eq. 33 vs Table 1 (sections 1-2) | `equations = \"eq33\"` (A33, B33 as printed) | the linearization "
        "of `paper` / `lagrange` at the hold torque, computed by `linearize()` (exact Jacobian, no rounded "
        "constants of Eq. 19) |",
        "| B[3,1] = 3333 vs I_wheel = 2e-8 (section 1.3) | Table 1 (`I_wheel = 2e-8`) | Table 1 with "
        "`I_wheel = 1e-4` (`TABLE_1_IWHEEL_1E4`) |",
        "| Eq. 35, Table 2, Eq. 37 gains (sections 3-4) | gains \"printed\" | gains \"designed\" with "
        "control.place / control.lqr on the selected model |",
        "| Eq. 5-6 vs Eq. 7 (section 5.1) | Eq. 7, which Eq. 15-17 use | - |",
        "| Eq. 26 without 1/C^3 (section 5.3) | Eq. 17 | - |",
        "| Eq. 28 factor 1/2 (section 5.4) | the cost is reported with its factor stated | - |",
        "| no hold torque in u = -K X (section 6) | u = -K X equals the project's law for `eq33` (u_op = 0) | "
        "u = u_op - K (x - x_ref) with the model's hold torque |",
        "",
    ]


def section_placeholders() -> list[str]:
    ph = "> **PLACEHOLDER** - measured by the co-simulation report (`inpipe report`), which the lead writes."
    return [
        "## Simulation claims (Sec. 4)",
        "",
        "> **PLACEHOLDER.** Everything in this section is measured by the co-simulation report "
        "(`inpipe report`), which the lead writes. This script does not simulate and puts no numbers here; "
        "the lines below only list what the paper claims.",
        "",
        "### Sec. 4.3: kinematics and dynamics (Fig. 4-7)",
        "",
        ph,
        "",
        "- Claimed: obstacle bypass by steering; z velocity rises with alpha while it stays constant at fixed "
        "alpha; joint-space responses of fixed vs variable wheel angle; lower torque for the same displacement.",
        "",
        "### Sec. 4.4: tracking (Fig. 8-9, Eq. 40-42)",
        "",
        ph,
        "",
        "- Claimed: ramps x1 = 0.05 t, x3 = 0.005 t tracked with both gains; LQR faster and slightly over-damped, "
        "pole placement under-damped despite real poles.",
        "",
        "### Sec. 4.4: domain of attraction (Fig. 10, Eq. 43)",
        "",
        ph,
        "",
        "- Claimed: effective interval about 90 s (LQR) and 161 s (pole placement), about 3 m and 7 m.",
        "",
        "### Sec. 4.4: inputs and cost (Fig. 11, Eq. 44-45)",
        "",
        ph,
        "",
        "- Claimed: J_LQR = 158246446.80, J_Pole-Placement = 3999219787.46 (which of the two forms of Eq. 28, "
        "section 5.4, is not said); LQR inputs lower.",
        "",
        "### Sec. 4.4: tracking error and robustness (Fig. 12-13)",
        "",
        ph,
        "",
        "- Claimed: errors of order 1e-3 for both; with a sin(t) disturbance LQR tracks x1d = 0.5 t (printed "
        "'0 • 5t'), x3d = 0.005 t + 5 pi/180, feedforward deviates.",
        "",
        "Sec. 5 (the ADAMS comparison, Fig. 14-16, Table 3) cannot be re-run: no ADAMS model is published.",
        "",
    ]


def section_summary(facts) -> list[str]:
    ev33 = facts["eig33"]
    pp = facts["pp"]
    K, E = facts["lqr33"]
    hp, hl = facts["hold_paper"], facts["hold_lagrange"]
    return [
        "## Summary",
        "",
        f"1. Eq. 33 is not Table 1 through Eq. 19 or Eq. 17. It implies I_wheel = {f4(facts['I_wheel_implied'])} "
        f"kg m^2 (B[3,1]) and a phi inertia of {f4(facts['D1_implied'])} kg m^2 (B[1,0]); its A[1,3] and A[3,1] "
        f"violate the identity A[1,3]/B[1,0] = -A[3,1]/B[3,1] that Eq. 17 imposes for any parameters, by a "
        f"factor {f4(facts['identity_gap'])}. "
        + ("No single Table 1 field reproduces all entries" if not facts["single_common"] else
           "Single fields reproducing all entries: " + ", ".join(facts["single_common"]))
        + " (section 1.3). Eq. 19 and Eq. 33 disagree in the sign of A[3,1] (section 1.4).",
        f"2. Open loop of Eq. 33: {fmt_eigs(ev33)} 1/s. Eq. 17 with Table 1 oscillates at "
        f"{f4(facts['omega_fast'][0])} rad/s, with I_wheel = 1e-4 at {f4(facts['omega_fast'][1])} rad/s. "
        "Eq. 22 holds exactly for every A, B; the default-tolerance numerical rank is 2 for the Eq. 17/19 "
        "linearizations (Table 1 and I_wheel = 1e-4), whose controllability matrices are badly scaled (section 2).",
        f"3. Eq. 35 gives eig(A33 - B33 K) = {fmt_eigs(pp['ev35'])}, not Eq. 34; Table 2's different "
        f"pole-placement gain gives {fmt_eigs(pp['evT2'])} (unstable). control.place reaches Eq. 34 (section 3).",
        "4. Eq. 37 " + ("is Table 2 truncated to three decimals" if facts["eq37_is_truncated_T2"]
                        else "is not Table 2 truncated to three decimals") + "; on A33 it gives "
        f"{fmt_eigs(facts['ev37'])}, not Eq. 43's [-2.02, -1.03 ± 1.57i, -0.016]. No symmetric Riccati "
        "solution can produce it (S[1,3] vs S[3,1] ratio "
        f"{f4(facts['r37']['sym_gap'][0] / facts['r37']['sym_gap'][1], 3)}). "
        f"control.lqr on A33 gives poles {fmt_eigs(E)}; on any of the linearizations no LQR gain comes within "
        f"{f4(facts['lqr_min_distance'], 3)} (relative) of Eq. 37 (section 4).",
        "5. Eq. 15-16 are exactly the Euler-Lagrange equations of L = T - lambda g R tan(alpha) phi_dot (a "
        "gyroscopic term in which gravity does no work), not of Eq. 7, 9 and 14 "
        f"({'verified by sympy' if facts['gyro_exact'] else 'NOT verified'}); at the sample state the printed "
        f"model violates the energy balance by {f4(facts['energy'][0])} W = lambda g z_dot, the lagrange model by "
        f"{froff(facts['energy'][1], 1e-12)} W. Eq. 5-6 and Eq. 7 differ (phi inertia ratio "
        f"{f4(facts['inertia_ratio'][0])}, alpha inertia ratio {f4(facts['inertia_ratio'][1])}); Eq. 26 drops "
        "a 1/C^3; Eq. 28 has a factor 2 between its two lines (section 5).",
        f"6. Hold torque at 5 deg: paper {f4(hp[0], 4)} N m, lagrange {f4(hl[0], 4)} N m, eq33 0 (section 6).",
        "",
    ]


def build_document() -> str:
    """The whole markdown document as a string."""
    L = linearizations()
    scan = single_parameter_scan()
    sym = Symbolic()
    facts = {}
    body = []
    body += section_linearization(L, facts)
    body += section_implied(scan, facts)
    body += section_signs(L, facts)
    body += section_open_loop(L, facts)
    body += section_pole_placement(L, facts)
    body += section_lqr(L, facts)
    body += section_model(sym, facts)
    body += section_hold(facts)
    body += section_project()
    body += section_placeholders()
    head = [
        "# Discrepancies in the paper's printed numbers",
        "",
        "<!-- Generated by scripts/paper_discrepancies.py; do not edit by hand. Regenerate with "
        "`python scripts/paper_discrepancies.py`. -->",
        "",
        "The paper (shared/000_60830d8c78510446.txt) is this project's specification, not its truth. The "
        "project implements what is printed; where the printed numbers disagree with each other, this page "
        "measures the disagreement. Every number below is computed by `scripts/paper_discrepancies.py` from "
        "the printed values and the model package `inpipe_model` (Table 1 = `Parameters()`); nothing is "
        "tuned to match. Each finding gives what is printed, what follows from the paper's own other "
        "equations, the difference, and (section 7) what the project does about it. Matrix entries use "
        "numpy's 0-based indices, A[3,1], with the paper's 1-based A_42 beside them. Numbers have four "
        "significant digits unless more are needed. Section 4 of the paper (simulation claims) is left to "
        "the co-simulation report; see the placeholders at the end.",
        "",
    ]
    tail = [
        "---",
        "",
        f"Generated with numpy {np.__version__}, python-control {ct.__version__}, sympy {sp.__version__}.",
        "",
    ]
    return "\n".join(head + section_summary(facts) + body + tail)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT,
                        help="markdown file to write [default: docs/paper-discrepancies.md]")
    args = parser.parse_args(argv)
    text = build_document()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text, encoding="utf-8")
    print(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
