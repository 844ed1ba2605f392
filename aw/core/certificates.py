"""The certificates on a Lur'e loop ``aw.core.loop.LureLoop``: the circle criterion (11), the
robust condition (21) with its largest γ, the bisection that finds a certified figure, and the
agreement of a certified figure with its frequency-domain twin.

They take the Lur'e loop, not the anti-windup loop, so they serve the loop (16), the loop
closed through the UIO and any loop with a known actuator alike; ``aw.core.analysis`` turns
them into the figures of a given AW gain L.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aw.core.frequency import allowable_uncertainty_frequency
from aw.core.lmi import Certificate, LMIProblem, SolverOptions
from aw.core.lmi import conditions as lmis
from aw.core.loop import LureLoop
from aw.errors import AWInputError, LMIInfeasibleError

__all__ = ["AGREEMENT_RTOL", "AGREEMENT_RTOL_SCS", "GAMMA_SQ_CAP", "KAPPA_UNBOUNDED", "MULTIPLIERS",
           "Margin", "agreement", "agreement_rtol", "bisect_certified",
           "lure_allowable_uncertainty", "lure_circle_certificate", "lure_robust_certificate"]

#: γ² is capped here so that an (almost) unconstrained problem stays bounded.
GAMMA_SQ_CAP = 1e8
MULTIPLIERS = ("paper", "relaxed")


@dataclass(frozen=True)
class Margin:
    """A certified scalar and its certificate (``None`` when nothing could be certified)."""

    value: float
    certificate: Certificate | None
    note: str = ""

    @property
    def verified(self) -> bool:
        """Whether a certificate was found and passed its numpy re-check.

        Returns
        -------
        bool
            ``True`` when ``certificate`` is not ``None`` and verified.
        """
        return self.certificate is not None and self.certificate.verified


# ------------------------------------------------------------------- conditions on a LureLoop


def _circle_problem(lp: LureLoop, name: str, t: float | None, impose_x: bool,
                    relaxed: bool = False) -> LMIProblem:
    """The circle LMI (11) for the sector [0, K/t] (t a variable when ``None``), or for the
    sector [0, K] with the relaxed diagonal multiplier V (``relaxed``)."""
    prob = LMIProblem(name)
    prob.symmetric("X", lp.n)
    if relaxed:
        prob.vector("v", lp.m)
        prob.add("circle LMI of (14), relaxed multiplier",
                 lambda v, o: lmis.circle_lmi(lp, v.X, o.bmat, V=o.diag(v.v)))
        prob.bound(lambda v, d: [v.v >= d])
        prob.add("V = W^-1 > 0", lambda v, o: o.diag(v.v), ">0", imposed=False)
    elif t is None:
        prob.scalar("t")
        label = "circle LMI of (14), sector [0, K/t]"
        prob.add(label, lambda v, o: lmis.circle_lmi(lp, v.X, o.bmat, v.t))
        prob.bound(lambda v, d: [v.t >= d])
        prob.minimise(lambda v: v.t)
    else:
        prob.add(f"circle LMI of (14), sector [0, K/{t:.6g}]",
                 lambda v, o: lmis.circle_lmi(lp, v.X, o.bmat, t))
    prob.add("X > 0", lambda v, o: v.X, ">0", imposed=impose_x, strict=impose_x)
    return prob


def lure_circle_certificate(lp: LureLoop, *, name: str = "circle criterion (11)",
                            t: float = 1.0, impose_x: bool = False, escalate: bool = False,
                            relaxed: bool = False, options: SolverOptions | None = None,
                            ) -> Certificate | None:
    """Feasibility of the circle LMI (11) for the sector [0, K/t] of a Lur'e loop (or, with
    ``relaxed``, for [0, K] with a free diagonal multiplier): the re-checked certificate, or
    ``None`` when none was found (infeasible, or the re-check failed at every strictness
    tried). A certificate constructed from the Riccati equation is tried before the SDP.

    Parameters
    ----------
    lp : LureLoop
        The Lur'e loop (``AWLoop.lure(L)``, the loop with the UIO or with an actuator), best
        in balanced coordinates (``LureLoop.balanced``).
    name : str, optional
        The problem's name, shown in the certificate and in error messages.
    t : float, optional
        The sector is [0, K/t], i.e. κ = 1/t (default 1: the paper's sector [0, K]); not
        used with ``relaxed``.
    impose_x : bool, optional
        Impose X ≻ 0 in the SDP and re-check it at the strictness δ; by default X ≻ 0 is
        only re-checked at the rounding level (it follows from the LMI for a Hurwitz A).
    escalate : bool, optional
        Retry at larger strictness levels δ, 10δ, … when the re-check fails
        (``SolverOptions.attempts``); by default δ only.
    relaxed : bool, optional
        The sector [0, K] with a free diagonal multiplier ``V = W⁻¹ ≻ 0`` instead of t.
    options : SolverOptions or None, optional
        Solver settings (``None``: the defaults).

    Returns
    -------
    Certificate or None
        The numpy re-check of the LMIs at the solution, or ``None`` when none was found.
    """
    return _feasible(_circle_problem(lp, name, t, impose_x, relaxed), options, escalate)


def _feasible(prob: LMIProblem, options: SolverOptions | None, escalate: bool,
              ) -> Certificate | None:
    """A feasibility problem's certificate: constructed from the Riccati equation when that
    passes the re-check, else solved; ``None`` when neither gives one (infeasible, or the
    re-check failed at every strictness tried)."""
    built = prob.construct(options)  # None proves nothing
    if built is not None:
        return built.certificate
    try:
        return prob.solve(options, escalate=escalate).certificate
    except LMIInfeasibleError:  # includes CertificateError
        return None


def lure_allowable_uncertainty(lp: LureLoop, *, name: str, check_name: str,
                               multiplier: str = "paper", dscale: np.ndarray | None = None,
                               options: SolverOptions | None = None) -> Margin:
    """Largest γ with (21) feasible for a Lur'e loop: minimise γ_Δ = 1/γ² subject to
    ``aw.core.lmi.conditions.robust_lmi`` ≺ 0 and X ≻ 0 (γ² capped at ``GAMMA_SQ_CAP``).

    ``multiplier="relaxed"`` adds a free diagonal ``V = W⁻¹ ≻ 0`` on the sector term;
    ``dscale`` fixes diagonal D-scales ``S = D⁻¹`` of a diagonal Δ̃. Returns value 0 with no
    certificate when no γ > 0 is certified (the note says why).

    Parameters
    ----------
    lp : LureLoop
        The Lur'e loop with its uncertainty channel (m1 ≥ 1), best in balanced coordinates.
    name : str
        The problem's name, shown in the certificate and in error messages.
    check_name : str
        The name of the robust LMI of (22) in the certificate.
    multiplier : str, optional
        ``"paper"`` (default: the multiplier (20) with unit weights) or ``"relaxed"`` (a
        free diagonal weight on the sector term; needs ``lp.D22 = 0``).
    dscale : numpy.ndarray or None, optional
        Fixed diagonal D-scales ``S = D⁻¹ ≻ 0`` (m1 × m1) of a diagonal Δ̃; ``None``: S = I.
    options : SolverOptions or None, optional
        Solver settings (``None``: the defaults).

    Returns
    -------
    Margin
        γ, the largest certified bound on ‖Δ̃‖∞, with its certificate (value 0 and
        certificate ``None`` when nothing is certified; the note says why, or how γ was
        found).

    Raises
    ------
    AWInputError
        ``multiplier`` is neither ``"paper"`` nor ``"relaxed"``, or ``"relaxed"`` is asked
        for a loop with a feedthrough D22 ≠ 0.
    """
    if multiplier not in MULTIPLIERS:
        raise AWInputError(f"multiplier must be 'paper' or 'relaxed', got {multiplier!r}")
    relaxed = multiplier == "relaxed"
    if relaxed and np.any(lp.D22):
        raise AWInputError("the relaxed multiplier is not linear with a feedthrough D22 ≠ 0 "
                           "(robust_lmi with a free V); use multiplier='paper'")
    prob = LMIProblem(name)
    prob.symmetric("X", lp.n)
    prob.scalar("gamma_Delta")
    if relaxed:
        prob.vector("v", lp.m)
    prob.add(check_name, lambda v, o: lmis.robust_lmi(
        lp, v.X, v.gamma_Delta, o.bmat, o.diag(v.v) if relaxed else None, S=dscale))
    prob.add("X > 0", lambda v, o: v.X, ">0")
    prob.bound(lambda v, d: [v.gamma_Delta >= 1.0 / GAMMA_SQ_CAP])
    if relaxed:
        prob.bound(lambda v, d: [v.v >= d])
    prob.add("gamma_Delta > 0", lambda v, o: v.gamma_Delta, ">0", imposed=False, strict=False,
             scalar=True)
    if relaxed:
        prob.add("V = W^-1 > 0", lambda v, o: o.diag(v.v), ">0", imposed=False)
    prob.minimise(lambda v: v.gamma_Delta)
    try:
        sol = prob.solve(options)
    except LMIInfeasibleError as exc:  # includes a re-check failing at every strictness
        return Margin(0.0, None, note=str(exc))
    gdv = float(sol.values.gamma_Delta)
    m = Margin(float(1.0 / np.sqrt(gdv)) if gdv > 0 else 0.0, sol.certificate)
    if relaxed or dscale is not None:
        # with V (and S) fixed, (21) has an exact twin: certify just below it when the
        # optimisation stopped short (the figure is still an LMI's, V a valid multiplier).
        # An optimisation that escalated its strictness stops short by much: with S = I on
        # the distillation column under OpenBLAS's Sandybridge kernel it failed at δ = 1e-6
        # and 1e-5 and returned γ 2.7 % below the twin at δ = 1e-4.
        V = np.diag(np.asarray(sol.values.v, dtype=float)) if relaxed else None
        twin = allowable_uncertainty_frequency(
            lp, D=None if dscale is None else np.linalg.inv(dscale),
            W=None if V is None else np.linalg.inv(V)).value
        rtol = agreement_rtol(options)

        def at(g: float) -> Certificate | None:
            return lure_robust_certificate(lp, g, name=f"{name}, multiplier fixed",
                                           options=options, V=V, S=dscale)

        # the relaxed optimum is always probed (its V need not be the twin's best); a fixed S
        # only where the optimisation stopped short of its twin
        if relaxed and dscale is None or m.value < twin * (1.0 - rtol):
            near = _near_twin(at, twin, rtol)
            if near is not None and near.value > m.value:
                m = Margin(near.value, near.certificate,
                           note="certified with the optimisation's multiplier fixed, just "
                           "below its twin")
    return m


def lure_robust_certificate(lp: LureLoop, gamma: float, *, name: str,
                            options: SolverOptions | None = None, V: np.ndarray | None = None,
                            S: np.ndarray | None = None) -> Certificate | None:
    """Feasibility of (21) (``robust_lmi`` with the multiplier (20), or with the relaxed
    multiplier's V fixed) at the fixed γ, i.e. γ_Δ = 1/γ²: the re-checked certificate, or
    ``None`` when none was found.

    Parameters
    ----------
    lp : LureLoop
        The Lur'e loop with its uncertainty channel, best in balanced coordinates.
    gamma : float
        The bound γ > 0 on ‖Δ̃‖∞ to certify.
    name : str
        The problem's name, shown in the certificate and in error messages.
    options : SolverOptions or None, optional
        Solver settings (``None``: the defaults).
    V : numpy.ndarray or None, optional
        A fixed diagonal multiplier ``V = W⁻¹ ≻ 0`` (m × m) on the sector term; ``None``:
        V = I, the paper's multiplier (20).
    S : numpy.ndarray or None, optional
        Fixed diagonal D-scales ``S = D⁻¹ ≻ 0`` of a diagonal Δ̃ (m1 × m1); ``None``: S = I.

    Returns
    -------
    Certificate or None
        The numpy re-check of (21) at the solution, or ``None`` when none was found.
    """
    prob = LMIProblem(name)
    prob.symmetric("X", lp.n)
    what = ("" if V is None else ", relaxed multiplier V fixed") + (
        "" if S is None else ", D-scales fixed")
    prob.add(f"robust LMI of (22), L fixed{what}, gamma = {gamma:.6g}",
             lambda v, o: lmis.robust_lmi(lp, v.X, 1.0 / gamma**2, o.bmat, V, S=S))
    # X ≻ 0 follows from the (1, 1) block, A X + X Aᵀ ≺ 0 with A Hurwitz: re-checked at the
    # rounding level, as in the circle criterion (the SDP still imposes X ⪰ δI)
    prob.add("X > 0", lambda v, o: v.X, ">0", strict=False)
    return _feasible(prob, options, escalate=False)


def bisect_certified(feasible, good: float, bad: float, rtol: float, max_steps: int = 40,
                     ) -> tuple[float, Certificate | None]:
    """Bisection between a certified value ``good`` and a value ``bad`` not certified (or
    not yet tried): ``feasible(x)`` returns a certificate or ``None``. Returns the certified
    x nearest ``bad`` found (``good`` itself with ``None`` when nothing better was certified).

    Parameters
    ----------
    feasible : callable
        ``x -> Certificate | None``: a certificate when x is certified, else ``None``.
    good : float
        A value known to be certified (its certificate is not asked for again).
    bad : float
        A value not certified, or not yet tried; above ``good`` (a largest certified value
        is sought) or below it (a smallest one, e.g. t = 1/κ).
    rtol : float
        Stop when ``|bad − best| ≤ rtol · max(|bad|, |best|)``.
    max_steps : int, optional
        At most this many calls of ``feasible`` (default 40).

    Returns
    -------
    tuple of (float, Certificate or None)
        The best certified value and its certificate; ``(good, None)`` when no value tried
        was certified.

    Examples
    --------
    >>> x, cert = bisect_certified(lambda x: "cert" if x <= 2.0 else None, 1.0, 4.0, 1e-6)
    >>> round(x, 5), cert
    (2.0, 'cert')
    """
    best, cert = good, None
    for _ in range(max_steps):
        if abs(bad - best) <= rtol * max(abs(bad), abs(best)):
            break
        mid = 0.5 * (best + bad)
        c = feasible(mid)
        if c is None:
            bad = mid
        else:
            best, cert = mid, c
    return best, cert


# ------------------------------------------------------------------- the AW loop with L fixed


#: relative tolerance of the agreement of an LMI figure with its frequency-domain twin
AGREEMENT_RTOL = 1e-3
#: the same for SCS, a first-order solver imposing a 100 times larger strictness δ
AGREEMENT_RTOL_SCS = 1e-2


def agreement_rtol(options: SolverOptions | None) -> float:
    """The agreement tolerance of the solver in ``options``.

    Parameters
    ----------
    options : SolverOptions or None
        Solver settings (``None``: the defaults, Clarabel).

    Returns
    -------
    float
        ``AGREEMENT_RTOL_SCS`` for SCS, else ``AGREEMENT_RTOL``.

    Examples
    --------
    >>> agreement_rtol(None), agreement_rtol(SolverOptions("scs"))
    (0.001, 0.01)
    """
    return AGREEMENT_RTOL_SCS if options is not None and options.solver == "scs" \
        else AGREEMENT_RTOL
#: a certified κ above this counts as "unbounded" when the twin says sup λmax(KG + G*K) ≤ 0
KAPPA_UNBOUNDED = 1e5


def agreement(kappa: float, kappa_f: float, gamma: float, gamma_f: float, h2_bound: float,
              h2_norm: float, rtol: float = AGREEMENT_RTOL) -> dict[str, bool]:
    """Per figure: does the LMI value agree with its exact frequency-domain (or closed-form)
    twin to ``rtol``? κ* and γ against their KYP twins (an LMI value above the twin by more
    than the tolerance is as suspect as one below it); the H2 bound against ``h2norm`` (a
    bound, so ``h2_norm ≤ bound ≤ (1 + rtol) h2_norm``, with ``(1 − rtol) h2_norm`` accepted
    as the lower end). An unbounded twin κ* (``kappa_f = inf``) agrees with any certified
    κ ≥ ``KAPPA_UNBOUNDED``.

    Parameters
    ----------
    kappa, kappa_f : float
        The LMI's sector margin κ* and its twin.
    gamma, gamma_f : float
        The LMI's allowable uncertainty γ and its twin.
    h2_bound, h2_norm : float
        The certified H2 bound and the H2 norm it bounds.
    rtol : float, optional
        Relative tolerance (default ``AGREEMENT_RTOL``; ``agreement_rtol`` gives the
        solver's).

    Returns
    -------
    dict of str to bool
        Agreement per figure, keys ``"sector_margin"``, ``"gamma_margin"`` and
        ``"h2_bound"``.

    Examples
    --------
    >>> agreement(2.0, 2.0005, 0.5, 0.6, 1.0005, 1.0)
    {'sector_margin': True, 'gamma_margin': False, 'h2_bound': True}
    """
    if np.isinf(kappa_f):
        sector = bool(kappa >= KAPPA_UNBOUNDED)
    else:
        sector = bool(abs(kappa - kappa_f) <= rtol * max(abs(kappa_f), 1e-12))
    gam = bool(abs(gamma - gamma_f) <= rtol * max(abs(gamma_f), 1e-12))
    h2 = bool(h2_norm * (1 - rtol) <= h2_bound <= h2_norm * (1 + rtol) + 1e-12)
    return {"sector_margin": sector, "gamma_margin": gam, "h2_bound": h2}


#: how far below its exact twin a figure is certified first, relative to the agreement
#: tolerance (then the optimisation): 5e-5 for Clarabel. A closer rung fails more often, and
#: each failed rung costs a solve as large as the figure's optimisation; a farther one would
#: let two realisations of one loop report figures more than 1e-4 apart.
NEAR_TWIN = (5e-2,)


def _near_twin(certify, twin: float, rtol: float = AGREEMENT_RTOL) -> Margin | None:
    """Certify ``twin (1 − ρ)`` for ρ in ``rtol × NEAR_TWIN`` by one feasibility LMI each: the
    certified figure is the LMI's, re-checked; the twin (exact by the KYP lemma, an upper
    bound on what the LMI can certify) only says where to look. ``None`` when neither
    certifies."""
    if not (twin > 0):
        return None
    for rho in (f * rtol for f in NEAR_TWIN):
        value = twin * (1.0 - rho)
        cert = certify(value)
        if cert is not None:
            return Margin(value, cert, note=f"certified at its frequency twin × (1 − {rho:g})")
    return None


def _raise_toward(m: Margin, certify, target: float, rtol: float = AGREEMENT_RTOL) -> Margin:
    """A certified value more than ``AGREEMENT_RTOL`` below its exact twin ``target`` (the
    optimisation stopped early, or failed and returned 0) is raised by bisection over
    feasibility problems toward the twin, each re-checked; never lowered."""
    if not (target > 0 and m.value < target * (1 - rtol)):
        return m
    best, cert = bisect_certified(certify, m.value, target, rtol / 4)
    if cert is None:
        return m
    return Margin(best, cert, note="raised by bisection toward the frequency twin")
