"""The bench's H∞ controller with integral action (Section VII.A: "order 20 with integral
action"): the weights of the parameter file's ``hinf`` section, the design and its checks.

The generic machinery (generalised plant, γ bisection, exact integrators) is
``aw.bench.hinf``; this module holds what is specific to the bench.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import control
import numpy as np

from aw.bench import hinf
from aw.bench.linear import LinearBench
from aw.bench.parameters import entry
from aw.core.linalg import check_hurwitz
from aw.core.loop import closed_loop_matrices
from aw.errors import AWInputError, UnstablePlantError

__all__ = ["HALF_POWER_DB", "BenchController", "EffortWeight", "HinfSettings",
           "SensitivityWeight", "design_controller", "hinf_weights"]

HALF_POWER_DB = 20.0 * math.log10(1.0 / math.sqrt(2.0))
"""The −3 dB of the bandwidths, exactly: |T_ii(jω_b)| = |T_ii(0)| / √2 (−3.0103 dB)."""


def _numbers(d: dict, key: str, names: tuple[str, ...]) -> tuple[float, ...]:
    v = entry(d, "hinf", key)
    try:
        out = tuple(float(v[n]) for n in names)
    except (KeyError, TypeError, ValueError):
        raise AWInputError(f"bench parameters: 'hinf.{key}' must have numbers "
                           f"{', '.join(names)}") from None
    if not all(math.isfinite(x) and x > 0 for x in out):
        raise AWInputError(f"bench parameters: 'hinf.{key}': {', '.join(names)} must be > 0")
    return out


@dataclass(frozen=True)
class SensitivityWeight:
    """W1_i(s) = (s/M + ω_b)/(s + ω_b A): |S_ii| ≲ γ/|W1_i|, i.e. bandwidth ≈ ω_b, peak ≲ M,
    and an integrator-like pole at −ω_b A (made exact after the design).

    Attributes
    ----------
    M, wb, A : float
        Peak bound, bandwidth [rad/s], low-frequency level.
    """

    M: float
    wb: float
    A: float

    def tf(self) -> control.StateSpace:
        """The weight as a SISO system.

        Returns
        -------
        control.StateSpace
        """
        return control.ss(control.tf([1.0 / self.M, self.wb], [1.0, self.wb * self.A]))


@dataclass(frozen=True)
class EffortWeight:
    """W2_j(s) = (K∞ s + K0 ω_c)/(s + ω_c): gain K0 at DC, K∞ above ω_c (penalises fast
    control action, K S rolls off).

    Attributes
    ----------
    K0, Kinf, wc : float
        DC gain, high-frequency gain, corner [rad/s].
    """

    K0: float
    Kinf: float
    wc: float

    def tf(self) -> control.StateSpace:
        """The weight as a SISO system.

        Returns
        -------
        control.StateSpace
        """
        return control.ss(control.tf([self.Kinf, self.K0 * self.wc], [1.0, self.wc]))


@dataclass(frozen=True)
class HinfSettings:
    """The ``hinf`` section of the parameter file.

    Attributes
    ----------
    W1_torque, W1_speed : SensitivityWeight
        Sensitivity weights of the shaft-torque and engine-speed channels.
    W2_pedal, W2_dyno : EffortWeight
        Control-effort weights of the pedal and the dynamometer.
    Wd : float
        Static weight of the input-disturbance channel (times I).
    gamma_factor : float
        The controller is computed at γ = gamma_factor · γ_opt (>= 1).
    residualise_above : float
        Controller modes faster than this [rad/s] are residualised.
    max_closed_loop_pole : float
        Bound on the largest |eigenvalue| of the unsaturated closed loop [rad/s].
    """

    W1_torque: SensitivityWeight
    W1_speed: SensitivityWeight
    W2_pedal: EffortWeight
    W2_dyno: EffortWeight
    Wd: float
    gamma_factor: float
    residualise_above: float
    max_closed_loop_pole: float

    @classmethod
    def from_dict(cls, d: dict) -> HinfSettings:
        """Read and validate the ``hinf`` section.

        Parameters
        ----------
        d : dict
            A parameter dict.

        Returns
        -------
        HinfSettings

        Raises
        ------
        AWInputError
            An entry is missing or not a positive number (``gamma_factor`` < 1).
        """
        w1 = ("M", "wb", "A")
        w2 = ("K0", "Kinf", "wc")

        def scalar(key: str) -> float:
            v = entry(d, "hinf", key)
            if isinstance(v, bool) or not isinstance(v, int | float) or not v > 0 \
                    or not math.isfinite(v):
                raise AWInputError(f"bench parameters: 'hinf.{key}' must be a number > 0, "
                                   f"got {v!r}")
            return float(v)

        s = cls(W1_torque=SensitivityWeight(*_numbers(d, "W1_torque", w1)),
                W1_speed=SensitivityWeight(*_numbers(d, "W1_speed", w1)),
                W2_pedal=EffortWeight(*_numbers(d, "W2_pedal", w2)),
                W2_dyno=EffortWeight(*_numbers(d, "W2_dyno", w2)),
                Wd=scalar("Wd"), gamma_factor=scalar("gamma_factor"),
                residualise_above=scalar("residualise_above"),
                max_closed_loop_pole=scalar("max_closed_loop_pole"))
        if s.gamma_factor < 1.0:
            raise AWInputError(f"bench parameters: 'hinf.gamma_factor' must be >= 1, got "
                               f"{s.gamma_factor}")
        return s

    @property
    def slow(self) -> float:
        """Ten times the faster of W1's near-integrator poles ω_b A [rad/s]: controller poles
        below it are the ones made exact integrators."""
        return 10.0 * max(self.W1_torque.wb * self.W1_torque.A,
                          self.W1_speed.wb * self.W1_speed.A)


def hinf_weights(settings: HinfSettings
                 ) -> tuple[control.StateSpace, control.StateSpace, np.ndarray]:
    """The weights of the bench's mixed-sensitivity design.

    Parameters
    ----------
    settings : HinfSettings

    Returns
    -------
    W1 : control.StateSpace
        diag(W1_T, W1_n) (see ``SensitivityWeight``).
    W2 : control.StateSpace
        diag(W2_α, W2_TD) (see ``EffortWeight``).
    Wd : numpy.ndarray
        Wd · I (2×2), the static input-disturbance weight.
    """
    W1 = control.append(settings.W1_torque.tf(), settings.W1_speed.tf())
    W2 = control.append(settings.W2_pedal.tf(), settings.W2_dyno.tf())
    return W1, W2, settings.Wd * np.eye(2)


@dataclass(frozen=True, eq=False)
class BenchController:
    """The bench's H∞ controller (u_c = K(s) e, e = r − y, scaled coordinates) and its checks.

    Attributes
    ----------
    K : control.StateSpace
        States [2 exact integrators; balanced stable part].
    gamma, gamma_opt : float
        The H∞ levels of the design (γ = gamma_factor · γ_opt).
    n_residualised : int
        Fast modes residualised.
    replaced_poles : numpy.ndarray
        W1's near-integrator poles −ω_b A of the raw design, made exact integrators.
    report : dict
        The controller's numbers of ``Bench.report`` (see ``design_controller``).
    design_seconds : float
        Wall time of the design.
    """

    K: control.StateSpace
    gamma: float
    gamma_opt: float
    n_residualised: int
    replaced_poles: np.ndarray
    report: dict
    design_seconds: float


def design_controller(linear: LinearBench, settings: HinfSettings) -> BenchController:
    """Design the bench's H∞ controller with integral action (deterministic).

    Mixed sensitivity (``aw.bench.hinf.mixed_sensitivity``) on the linear design model
    (scaled coordinates, Padé pedal delay) with the weights of ``hinf_weights``; then the two
    near-integrator poles −ω_b A of W1 are replaced by exact integrators, modes faster than
    ``residualise_above`` are residualised, and the stable part is balanced
    (``aw.bench.hinf.exact_integrators``).

    Parameters
    ----------
    linear : LinearBench
        The design model.
    settings : HinfSettings
        Weights and numerical settings.

    Returns
    -------
    BenchController
        With ``report`` keys ``controller_order``, ``controller_integrators``,
        ``controller_max_abs_pole_rad_s``, ``controller_min_abs_nonzero_pole_rad_s``,
        ``controller_stable_part_A_cond``, ``controller_max_abs_entry``,
        ``controller_residualised_modes``, ``closed_loop_order``, ``closed_loop_A_cond``,
        ``closed_loop_max_abs_eig_rad_s``, ``closed_loop_max_real_eig``,
        ``bandwidth_torque_rad_s``, ``bandwidth_speed_rad_s``
        (−3 dB of the diagonal tracking channels T_ii, ``control.bandwidth``),
        ``steady_state_error_max`` (max |S(0)|), ``gamma``, ``gamma_opt``.

    Raises
    ------
    UnstablePlantError
        The unsaturated closed loop is not Hurwitz.
    AWInputError
        Its largest |eigenvalue| exceeds ``max_closed_loop_pole``, or the design fails.
    """
    t0 = time.perf_counter()
    lb = linear
    W1, W2, Wd = hinf_weights(settings)
    G = control.ss(lb.A, lb.B, lb.C, np.zeros((2, 2)))
    des = hinf.mixed_sensitivity(G, W1, W2, Wd, gamma_factor=settings.gamma_factor)
    post = hinf.exact_integrators(des.K, n_integrators=2, slow=settings.slow,
                                  fast=settings.residualise_above)
    K = post.K
    Acl, _ = closed_loop_matrices(lb.A, lb.B, lb.C, *(np.asarray(M)
                                                      for M in (K.A, K.B, K.C, K.D)))
    eig_cl = check_hurwitz(Acl, "unsaturated closed loop (plant + H-infinity controller)",
                           UnstablePlantError)
    max_cl = float(np.max(np.abs(eig_cl)))
    if max_cl > settings.max_closed_loop_pole:
        raise AWInputError(f"closed loop has a pole of modulus {max_cl:.3g} rad/s, above "
                           f"{settings.max_closed_loop_pole} (fixed-step simulation)")
    T = hinf.tracking_loop(lb.A, lb.B, lb.C, K)
    # steady-state error to unit steps: I - T(0) = S(0)
    T0 = np.asarray(T.C) @ np.linalg.solve(-np.asarray(T.A), np.asarray(T.B))
    S0 = np.eye(2) - T0
    eig_k = np.linalg.eigvals(np.asarray(K.A))
    report = {
        "controller_order": int(K.nstates),
        "controller_integrators": post.n_integrators,
        "controller_max_abs_pole_rad_s": float(np.max(np.abs(eig_k))),
        "controller_min_abs_nonzero_pole_rad_s": float(np.min(np.abs(
            np.linalg.eigvals(np.asarray(post.stable_part.A))))),
        "controller_stable_part_A_cond": float(np.linalg.cond(np.asarray(post.stable_part.A))),
        "controller_max_abs_entry": float(max(np.max(np.abs(np.asarray(M)))
                                              for M in (K.A, K.B, K.C, K.D))),
        "controller_residualised_modes": post.n_residualised,
        "closed_loop_order": int(Acl.shape[0]),
        "closed_loop_A_cond": float(np.linalg.cond(Acl)),
        "closed_loop_max_abs_eig_rad_s": max_cl,
        "closed_loop_max_real_eig": float(np.max(eig_cl.real)),
        "bandwidth_torque_rad_s": float(control.bandwidth(T[0, 0], dbdrop=HALF_POWER_DB)),
        "bandwidth_speed_rad_s": float(control.bandwidth(T[1, 1], dbdrop=HALF_POWER_DB)),
        "steady_state_error_max": float(np.max(np.abs(S0))),
        "gamma": des.gamma,
        "gamma_opt": des.gamma_opt,
    }
    return BenchController(K=K, gamma=des.gamma, gamma_opt=des.gamma_opt,
                           n_residualised=post.n_residualised,
                           replaced_poles=post.replaced_poles, report=report,
                           design_seconds=time.perf_counter() - t0)
