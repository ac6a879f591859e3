"""Figures of merit against closed forms."""
import math

import numpy as np
import pytest

from inpipe.metrics import cost_J, mechanical_energy, step_metrics, tracking_errors


def test_cost_J_closed_form_exponential_decay():
    # x1 = x3 = exp(-a t), other states 0, u = (u1, u2) constant, Q = diag(1,0,1,0), R = diag(0.1, 0.01):
    # J = 1/2 [ 2 (1 - exp(-2 a T)) / (2 a) + (0.1 u1^2 + 0.01 u2^2) T ]   (Eq. 28, first line)
    a, T, h = 2.0, 3.0, 1e-3
    t = np.arange(0, T + h / 2, h)
    e = np.exp(-a * t)
    x = np.column_stack([e, np.zeros_like(t), e, np.zeros_like(t)])
    u = np.tile([0.3, -0.2], (t.size, 1))
    Q, R = np.diag([1, 0, 1, 0]), np.diag([0.1, 0.01])
    exact = 0.5 * (2 * (1 - math.exp(-2 * a * T)) / (2 * a) + (0.1 * 0.09 + 0.01 * 0.04) * T)
    # trapezoid on exp(-2at): relative error ~ (2 a h)^2 / 12 = 1.3e-6
    assert cost_J(t, x, u, Q, R) == pytest.approx(exact, rel=3e-6)
    assert cost_J(t, x, u, Q, R, half=False) == pytest.approx(2 * exact, rel=3e-6)
    # the reference is subtracted: x_ref = x, u_ref = u gives zero
    assert cost_J(t, x, u, Q, R, x_ref=x, u_ref=u) == 0.0


def test_held_torques_are_summed_exactly():
    # u held at u_k over [t_k, t_k+1): J_u = 1/2 sum R u_k^2 h, whatever the last row holds
    t = np.array([0.0, 1.0, 2.0, 3.0])
    x = np.zeros((4, 4))
    u = np.array([[1.0, 0], [2.0, 0], [3.0, 0], [1e9, 0]])
    assert cost_J(t, x, u, np.eye(4), np.diag([1.0, 1.0])) == pytest.approx(0.5 * (1 + 4 + 9))


def test_mechanical_energy_closed_form():
    # T_m = 2 N.m held, phi_dot = t: integral |2 t| over [0, 1] = 1 J (trapezoid exact for linear)
    t = np.linspace(0, 1, 101)
    assert mechanical_energy(t, t, np.zeros_like(t), np.full_like(t, 2.0), np.zeros_like(t)) == pytest.approx(1.0)
    # sign does not matter: |T_s alpha_dot| with T_s = -1, alpha_dot = -3: 3 J over 1 s
    assert mechanical_energy(t, np.zeros_like(t), np.full_like(t, -3.0), np.zeros_like(t),
                             np.full_like(t, -1.0)) == pytest.approx(3.0)


def test_tracking_errors_and_step_metrics():
    t = np.linspace(0, 10, 1001)
    ref = np.column_stack([0.05 * t, np.zeros_like(t), 0.005 * t, np.zeros_like(t)])
    x = ref.copy()
    x[:, 0] += 1e-3 * np.exp(-t)
    m = tracking_errors(t, x, ref)
    assert m["max_abs_phi"] == pytest.approx(1e-3) and m["max_abs_alpha"] == 0.0
    assert m["iae_phi"] == pytest.approx(1e-3 * (1 - math.exp(-10)), rel=1e-4)  # trapezoid, h = 0.01
    s = step_metrics(t, np.exp(-t))  # first order: no overshoot, 2 % band at t = ln 50 = 3.91 s
    assert s["overshoot"] == 0.0 and s["settling_time"] == pytest.approx(math.log(50), abs=0.011)
    s2 = step_metrics(t, np.exp(-0.3 * t) * np.cos(3 * t))
    assert s2["overshoot"] > 0.5 and s2["zero_crossings"] >= 10
