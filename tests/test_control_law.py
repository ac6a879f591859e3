"""The controller's scalar fast path gives the same torques as its general (numpy) path."""
import numpy as np
import pytest

from inpipe_control import ControllerConfig, ControllerCore, MeasurementError
from inpipe_model import ALPHA_OP, Parameters

RNG = np.random.default_rng(7)


@pytest.mark.parametrize("cfg", [
    ControllerConfig(law="lqr"),
    ControllerConfig(law="pole_placement", gains="printed", T_m_max=0.05, T_s_max=1e-3),
    ControllerConfig(law="lqr", equations="lagrange", design="discrete", ramp_rates="zero", alpha_ref_0=0.0),
    ControllerConfig(law="pole_placement", equations="paper", params=Parameters(I_wheel=1e-4), phi_ref_0=0.3),
])
def test_fast_path_equals_general_path(cfg):
    fast = ControllerCore(cfg)
    slow = ControllerCore(cfg)
    slow._fast = False
    assert fast._fast
    for k in range(50):
        t = k * 1e-3
        x = (RNG.normal(0, 0.1), RNG.normal(0, 0.05), ALPHA_OP + RNG.normal(0, 0.02), RNG.normal(0, 0.05))
        uf, xf, _, rf = fast._compute(t, x, None)
        us, xs, _, rs = slow._compute(t, x, None)
        # the same formula in a different evaluation order: round-off of the largest term only
        np.testing.assert_allclose(uf, us, rtol=1e-12, atol=1e-14 * (1 + np.abs(fast.K).max()))
        np.testing.assert_array_equal(xf, xs)
        np.testing.assert_allclose(rf, rs, rtol=0, atol=1e-15)


def test_fast_path_rejects_nan_naming_the_input():
    c = ControllerCore(ControllerConfig())
    with pytest.raises(MeasurementError, match="alpha_dot = nan"):
        c.sample(0.0, 0.0, 0.0, ALPHA_OP, float("nan"))
    assert np.array_equal(c.u, c.u_op)  # the held torque is unchanged
