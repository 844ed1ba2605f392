"""Small example loops for the chapters and tests (not the engine bench: see ``aw.bench``).

``servo_system`` is a 2×2 plant of two coupled, lightly damped second-order modes with an
LQG servo controller (Kalman observer plus integrators of the tracking error, 6 states):
a controller with more states than inputs, so the weights Qc of eq. (13) have something to
choose between, and with integral action strong enough that saturation causes windup.

``distillation_loop`` is the ill-conditioned 2×2 plant of Skogestad, Morari and Doyle (1988),
the LV distillation-column model that has served as a windup benchmark since, with an
inverse-based PI controller with integral action (the loop transfer is 0.7/s · I, so the
unsaturated loop decouples perfectly) and input limits of ±15 units. Inputs are scaled by
that range: the saturation is ±1 in the coordinates the LMIs see.
"""

from __future__ import annotations

import control
import numpy as np

from aw.core.loop import AWLoop, assemble_loop

__all__ = ["DISTILLATION_GAIN", "distillation_loop", "distillation_system", "servo_loop",
           "servo_system", "thirty_state_loop"]

#: Steady-state gain of the LV distillation model, G(s) = G0 / (75 s + 1).
DISTILLATION_GAIN = np.array([[87.8, -86.4], [108.2, -109.6]])
#: Input range (absolute limit of each input), used to scale the inputs.
INPUT_LIMIT = 15.0
#: Time constant of the plant (min).
TIME_CONSTANT = 75.0
#: Loop gain 0.7/s of the inverse-based controller.
LOOP_GAIN = 0.7


def distillation_system() -> tuple[control.StateSpace, control.StateSpace, tuple]:
    """Plant, controller and saturation limits in scaled inputs (u_scaled = u / 15).

    Plant ``G(s) = G0 S / (75 s + 1)`` (S = 15 I); controller
    ``K(s) = 0.7 (75 s + 1)/s · (G0 S)⁻¹``, i.e. a PI controller with two integrators.
    """
    G0s = DISTILLATION_GAIN * INPUT_LIMIT
    plant = control.ss(-np.eye(2) / TIME_CONSTANT, G0s / TIME_CONSTANT, np.eye(2),
                       np.zeros((2, 2)))
    inv = np.linalg.inv(G0s)
    controller = control.ss(np.zeros((2, 2)), np.eye(2), LOOP_GAIN * inv,
                            LOOP_GAIN * TIME_CONSTANT * inv)
    return plant, controller, (np.array([-1.0, -1.0]), np.array([1.0, 1.0]))


def distillation_loop() -> AWLoop:
    """The closed loop of eq. (9) for ``distillation_system``."""
    plant, controller, sat = distillation_system()
    return assemble_loop(plant, controller, saturation=sat)


def servo_system() -> tuple[control.StateSpace, control.StateSpace, tuple]:
    """Plant, LQG servo controller and saturation limits ±1 of the servo example.

    Plant modes ωn = 1 rad/s, ζ = 0.6 and ωn = √2 rad/s, ζ = 0.71, DC gain
    ``[[1, 0.4], [0.25, 1]]``. Controller: LQR on the plant augmented with the integrals of
    the tracking error (state weights diag(1, 0.1, 1, 0.1, 50, 50), input weight 0.05 I) and
    a Kalman observer (unit process noise, measurement noise 0.1 I), written as a controller
    on ``e = r − y`` (the observer sees ``−e``, the plant output relative to the reference).
    """
    Ap = np.array([[0.0, 1.0, 0.0, 0.0], [-1.0, -1.2, 0.0, 0.0],
                   [0.0, 0.0, 0.0, 1.0], [0.0, 0.0, -2.0, -2.0]])
    Bp = np.array([[0.0, 0.0], [1.0, 0.4], [0.0, 0.0], [0.5, 2.0]])
    Cp = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    plant = control.ss(Ap, Bp, Cp, np.zeros((2, 2)))
    Aa = np.block([[Ap, np.zeros((4, 2))], [-Cp, np.zeros((2, 2))]])
    Ba = np.vstack([Bp, np.zeros((2, 2))])
    K, _, _ = control.lqr(Aa, Ba, np.diag([1.0, 0.1, 1.0, 0.1, 50.0, 50.0]), 0.05 * np.eye(2))
    Kx, Kz = K[:, :4], K[:, 4:]
    Lk, _, _ = control.lqe(Ap, np.eye(4), Cp, np.eye(4), 0.1 * np.eye(2))
    Ac = np.block([[Ap - Bp @ Kx - Lk @ Cp, -Bp @ Kz], [np.zeros((2, 4)), np.zeros((2, 2))]])
    Bc = np.vstack([-Lk, np.eye(2)])
    Cc = np.hstack([-Kx, -Kz])
    controller = control.ss(Ac, Bc, Cc, np.zeros((2, 2)))
    return plant, controller, (np.array([-1.0, -1.0]), np.array([1.0, 1.0]))


def servo_loop() -> AWLoop:
    """The closed loop of eq. (9) for ``servo_system``."""
    plant, controller, sat = servo_system()
    return assemble_loop(plant, controller, saturation=sat)


def thirty_state_loop() -> tuple:
    """The ~30-state loop of the simulator's speed target (test and benchmark).

    Plant 6 states, controller 20 (an inverse-DC-gain PI controller followed by a 9th-order
    Butterworth low-pass at 300 rad/s per channel), the actuator dynamics of eq. (31)
    (``aw.bench.Bench.actuator_uncertainty``, 4 states), asymmetric limits, an AW gain 0.5 I on
    the PI states, and a reference step. Returns ``(P, K, actuator, L, lower, upper, r)``.
    """
    from scipy.signal import butter

    from aw.bench import Bench

    A = np.diag([-1.0, -2.0, -0.5, -3.0, -1.5, -4.0])
    A[0, 1], A[2, 3], A[4, 5], A[1, 4] = 1.0, 2.0, 3.0, 0.5
    B = np.zeros((6, 2))
    B[1, 0], B[3, 1], B[5, 0], B[5, 1] = 2.0, 1.5, 1.0, 0.5
    C = np.zeros((2, 6))
    C[0, 0], C[1, 2], C[1, 4] = 1.0, 1.0, 0.3
    P = control.ss(A, B, C, np.zeros((2, 2)))
    Ginv = np.linalg.inv(P.dcgain())
    pi = control.ss(np.zeros((2, 2)), Ginv, np.eye(2), 0.3 * Ginv)
    b, a = butter(9, 300.0, analog=True)
    f = control.tf2ss(control.tf(b, a))
    K = control.append(f, f) * pi
    K = control.ss(K.A, K.B, K.C, K.D)
    # AW gain on the PI states only (the states without dynamics of their own)
    pi_states = np.flatnonzero(~np.abs(K.A).any(axis=1))
    assert pi_states.size == 2 and K.nstates == 20
    L = np.zeros((K.nstates, 2))
    L[pi_states, :] = 0.5 * np.eye(2)
    lower, upper = np.array([-0.8, -0.6]), np.array([1.2, 0.9])
    return P, K, Bench.default().actuator_uncertainty, L, lower, upper, np.array([1.0, -0.8])
