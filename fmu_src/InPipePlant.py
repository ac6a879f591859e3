"""pythonfmu slave of the plant: a thin adapter around inpipe_model.Plant.

The build step (``inpipe build``) copies this file and the packages it imports
into the FMU under names unique to the build, so that several FMUs (or another
version of this project) can share one Python interpreter.
"""
import math

from pythonfmu import Fmi2Slave
from pythonfmu.default_experiment import DefaultExperiment

from inpipe_fmi import Var, fail_fatally, finish_model_description, log_error, register_all, tolerance_from_setup
from inpipe_model import ALPHA_OP, PARAMETER_INFO, TABLE_1, ParameterError, Parameters, Plant
from inpipe_model.integrator import DEFAULT_RTOL, IntegrationError
from inpipe_model.plant import InputError

_T1 = TABLE_1.as_dict()

VARIABLES = (
    Var("T_m", "Real", "input", 0.0, "N.m", "main motor torque, held over each communication step"),
    Var("T_s", "Real", "input", 0.0, "N.m", "steering motor torque, held over each communication step"),
    Var("phi", "Real", "output", 0.0, "rad", "x1: hull rotation angle"),
    Var("phi_dot", "Real", "output", 0.0, "rad/s", "x2: hull rotation rate"),
    Var("alpha", "Real", "output", ALPHA_OP, "rad", "x3: wheel (steering) angle"),
    Var("alpha_dot", "Real", "output", 0.0, "rad/s", "x4: wheel angle rate"),
    Var("z", "Real", "output", 0.0, "m", "axial position of the robot centre (integral of z_dot)"),
    Var("z_dot", "Real", "output", 0.0, "m/s", "axial velocity R tan(alpha) phi_dot (Eq. 3)"),
    Var("E_mech", "Real", "output", 0.0, "J", "mechanical energy T + lambda g z (Eq. 7, 9)"),
) + tuple(
    Var(name, "Integer" if name == "n_wheels" else "Real", "parameter", _T1[name],
        None if unit == "1" else unit, f"Table 1: {meaning} ({symbol})")
    for name, symbol, unit, meaning in PARAMETER_INFO
) + (
    Var("phi_0", "Real", "parameter", 0.0, "rad", "initial hull angle"),
    Var("phi_dot_0", "Real", "parameter", 0.0, "rad/s", "initial hull rate"),
    Var("alpha_0", "Real", "parameter", ALPHA_OP, "rad", "initial wheel angle (5 deg)"),
    Var("alpha_dot_0", "Real", "parameter", 0.0, "rad/s", "initial wheel angle rate"),
    Var("z_0", "Real", "parameter", 0.0, "m", "initial axial position"),
    Var("alpha_op", "Real", "parameter", ALPHA_OP, "rad", "operating point of equations='eq33' (5 deg)"),
    Var("alpha_max", "Real", "parameter", math.radians(89.0), "rad",
        "|alpha| limit: reaching it ends the step with an error (tan is singular at 90 deg)"),
    Var("equations", "String", "parameter", "eq33", None,
        "model: 'paper' (Eq. 15-17 as printed), 'lagrange' (re-derived from Eq. 7-9, 14), 'eq33' (Eq. 33; "
        "the default, as on InPipeController, so that the two FMUs agree out of the box)"),
    Var("integrator", "String", "parameter", "auto", None,
        "'auto' (explicit Dormand-Prince 5(4), switching to exponential Rosenbrock exprb32 when stiff), "
        "'explicit' or 'exponential'; error-controlled at the fmi2SetupExperiment tolerance (default 1e-8)"),
)


class InPipePlant(Fmi2Slave):
    """Screw in-pipe inspection robot (paper Sec. 2, Table 1): torques in, state out."""

    author = "inpipe project"
    description = ("Screw in-pipe inspection robot with steerable wheel angle: 2-DOF model of "
                   "'Optimal Control of Screw In-pipe Inspection Robot with Controllable Pitch Rate'. "
                   "Inputs T_m, T_s [N.m]; outputs phi, phi_dot, alpha, alpha_dot, z, z_dot.")
    version = "0.1.0"
    license = "MIT"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=1e-3, tolerance=DEFAULT_RTOL)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        register_all(self, VARIABLES)
        self._t0 = 0.0
        self._rtol = DEFAULT_RTOL
        self._plant = None

    # ------------------------------------------------------------ XML
    def to_xml(self, model_options=dict()):
        return finish_model_description(super().to_xml(model_options), VARIABLES)

    # ------------------------------------------------------ lifecycle
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._t0 = float(start_time)
        try:
            self._rtol = tolerance_from_setup(tolerance, DEFAULT_RTOL)
        except ValueError as e:
            fail_fatally(self, str(e))

    def enter_initialization_mode(self):
        self._outputs_from_start_values()

    def exit_initialization_mode(self):
        try:
            params = Parameters(**{name: getattr(self, name) for name, *_ in PARAMETER_INFO})
            self._plant = Plant(
                params, equations=self.equations,
                x0=(self.phi_0, self.phi_dot_0, self.alpha_0, self.alpha_dot_0), z0=self.z_0,
                alpha_op=self.alpha_op, rtol=self._rtol, alpha_max=self.alpha_max,
                t0=self._t0, method=self.integrator)
        except (ParameterError, ValueError, TypeError) as e:
            fail_fatally(self, f"invalid parameter: {e}")
        self._publish()

    def do_step(self, current_time, step_size):
        if self._plant is None:
            log_error(self, "doStep before initialization")
            return False
        try:
            self._plant.step(current_time, step_size, self.T_m, self.T_s)
        except InputError as e:
            log_error(self, f"bad input: {e}")
            return False
        except IntegrationError as e:
            state = "" if e.y is None else (
                " state (phi, phi_dot, alpha, alpha_dot, z) = (" + ", ".join(f"{v:.9g}" for v in e.y) + ")")
            log_error(self, f"step [{current_time:.9g}, {current_time + step_size:.9g}] s failed: {e};{state}")
            return False
        except Exception as e:  # a defect, not bad input: still never let it escape into pythonfmu
            log_error(self, f"step at t = {current_time:.9g} s failed unexpectedly: {type(e).__name__}: {e}")
            return False
        self._publish()
        return True

    # ---------------------------------------------------------- state
    def _get_fmu_state(self):
        state = super()._get_fmu_state()
        state["_plant"] = None if self._plant is None else self._plant.get_state()
        state["_t0"] = self._t0
        state["_rtol"] = self._rtol
        return state

    def _set_fmu_state(self, state):
        state = dict(state)
        plant_state = state.pop("_plant", None)
        super()._set_fmu_state(state)
        if plant_state is not None and self._plant is not None:
            self._plant.set_state(plant_state)
            self._publish()

    # -------------------------------------------------------- helpers
    def _publish(self):
        p = self._plant
        y = p.y
        self.phi, self.phi_dot, self.alpha, self.alpha_dot, self.z = y
        self.z_dot = p.z_dot
        self.E_mech = p.mechanical_energy()

    def _outputs_from_start_values(self):
        self.phi, self.phi_dot, self.alpha, self.alpha_dot = (
            self.phi_0, self.phi_dot_0, self.alpha_0, self.alpha_dot_0)
        self.z = self.z_0
        R = self.r_wheel + self.b_leg
        a = self.alpha_0
        self.z_dot = R * math.tan(a) * self.phi_dot_0 if abs(a) < math.pi / 2 else 0.0
