"""pythonfmu slave of the plant: a thin adapter around inpipe_model.Plant.

The build step (``inpipe build``) copies this file and the packages it imports
into the FMU under names unique to the build, so that several FMUs (or another
version of this project) can share one Python interpreter.
"""
import math

from pythonfmu import Fmi2Slave
from pythonfmu.default_experiment import DefaultExperiment

from inpipe_fmi import fail_fatally, finish_model_description, log_error, register_all, tolerance_from_setup
from inpipe_fmi.plant_variables import DEFAULT_EXPERIMENT, DESCRIPTION, VARIABLES
from inpipe_model import PARAMETER_INFO, ParameterError, Parameters, Plant
from inpipe_model.integrator import DEFAULT_RTOL, IntegrationError
from inpipe_model.plant import InputError


class InPipePlant(Fmi2Slave):
    """Screw in-pipe inspection robot (paper Sec. 2, Table 1): torques in, state out."""

    author = "inpipe project"
    description = DESCRIPTION
    version = "0.1.0"
    license = "MIT"
    default_experiment = DefaultExperiment(*DEFAULT_EXPERIMENT)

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
