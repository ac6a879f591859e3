"""The plant as a plain Python object: state, held torques, one communication step.

This is everything the plant FMU does, without any FMI: the pythonfmu slave
(fmu_src/InPipePlant.py) only declares variables and calls :class:`Plant`; the
monolithic reference of the co-simulation uses the same class.
"""
from __future__ import annotations

import math

from .equations import make_equations
from .integrator import DEFAULT_RTOL, IntegrationError, Integrator, SingularStateError
from .parameters import ALPHA_OP, ParameterError, Parameters


class InputError(ValueError):
    """A torque input or a step request is invalid."""


class Plant:
    """The screw in-pipe robot, integrated over communication steps.

    Parameters
    ----------
    params : Parameters
        Table 1 values; validated here.
    equations : str
        ``"paper"``, ``"lagrange"`` or ``"eq33"``.
    x0 : sequence of 4 float
        Initial (phi [rad], phi_dot [rad/s], alpha [rad], alpha_dot [rad/s]).
    z0 : float
        Initial axial position [m].
    alpha_op : float
        Operating point of ``"eq33"`` [rad].
    rtol : float
        Relative tolerance of the integrator [-].
    alpha_max : float
        |alpha| limit [rad], 0 < alpha_max < pi/2; reaching it stops the step.
    t0 : float
        Start time [s].
    """

    def __init__(self, params: Parameters = Parameters(), equations: str = "lagrange",
                 x0=(0.0, 0.0, ALPHA_OP, 0.0), z0: float = 0.0, alpha_op: float = ALPHA_OP,
                 rtol: float = DEFAULT_RTOL, alpha_max: float = math.radians(89.0),
                 t0: float = 0.0, method: str = "auto"):
        params.validate()
        if not (math.isfinite(alpha_max) and 0.0 < alpha_max < math.pi / 2):
            raise ParameterError(f"alpha_max = {alpha_max!r}: expected 0 < alpha_max < pi/2 rad")
        names = ("phi_0", "phi_dot_0", "alpha_0", "alpha_dot_0")
        if len(x0) != 4:
            raise ParameterError(f"x0 = {x0!r}: expected 4 values {names}")
        for name, v in zip(names + ("z_0", "start time"), tuple(x0) + (z0, t0)):
            if not math.isfinite(v):
                raise ParameterError(f"{name} = {v!r}: expected a finite number")
        if abs(x0[2]) >= alpha_max:
            raise ParameterError(f"alpha_0 = {x0[2]!r}: expected |alpha_0| < alpha_max = {alpha_max:.6g} rad")
        self.params = params
        self.model = make_equations(equations, params, alpha_op)
        self.integrator = Integrator(rtol=rtol, alpha_max=alpha_max, method=method)
        self.t = float(t0)
        self.y = [float(v) for v in x0] + [float(z0)]
        self.T_m = 0.0
        self.T_s = 0.0

    # ------------------------------------------------------------ outputs
    @property
    def x(self):
        """(phi, phi_dot, alpha, alpha_dot)."""
        return tuple(self.y[:4])

    @property
    def z(self) -> float:
        return self.y[4]

    @property
    def z_dot(self) -> float:
        """R tan(alpha) phi_dot [m/s] (Eq. 3)."""
        return self.model.R * math.tan(self.y[2]) * self.y[1]

    def mechanical_energy(self) -> float:
        """T + V [J] (Eq. 7 and V = lambda g z)."""
        return self.model.kinetic_energy(self.y) + self.model.potential_energy(self.y)

    # --------------------------------------------------------------- step
    def step(self, t: float, h: float, T_m: float, T_s: float) -> None:
        """Advance from ``t`` to ``t + h`` with (T_m, T_s) [N m] held.

        Raises
        ------
        InputError
            Non-finite torque, non-positive or non-finite h, or t not the plant's time.
        SingularStateError, IntegrationError
            From the integrator; the plant keeps its state at the start of the step.
        """
        for name, v in (("T_m", T_m), ("T_s", T_s)):
            if not math.isfinite(v):
                raise InputError(f"{name} = {v!r} N.m at t = {t:.9g} s: expected a finite torque")
        if not (math.isfinite(h) and h > 0.0):
            raise InputError(f"communication step size = {h!r} s at t = {t:.9g} s: expected a finite value > 0")
        if not math.isclose(t, self.t, rel_tol=1e-12, abs_tol=1e-12):
            raise InputError(f"doStep at t = {t!r} s but the plant is at t = {self.t!r} s")
        saved = self.integrator.get_state()
        try:
            y1 = self.integrator.advance(self.model, self.y, t, h, T_m, T_s)
        except IntegrationError:
            self.integrator.set_state(saved)
            raise
        if not all(math.isfinite(v) for v in y1):
            self.integrator.set_state(saved)
            raise IntegrationError(f"non-finite state {y1!r} at t = {t + h:.9g} s", t=t, y=self.y)
        self.y = y1
        self.t = t + h
        self.T_m = T_m
        self.T_s = T_s

    # -------------------------------------------------------------- state
    def get_state(self) -> dict:
        """Everything that determines future outputs, as JSON-able values."""
        return {"t": self.t, "y": list(self.y), "T_m": self.T_m, "T_s": self.T_s,
                "integrator": self.integrator.get_state()}

    def set_state(self, s: dict) -> None:
        self.t = s["t"]
        self.y = list(s["y"])
        self.T_m = s["T_m"]
        self.T_s = s["T_s"]
        self.integrator.set_state(s["integrator"])


__all__ = ["Plant", "InputError", "SingularStateError", "IntegrationError", "ParameterError"]
