"""The engine-bench study of Section VII: the three designs, their simulations and Table I.

One computation, one place: ``Study`` is a value built from a ``aw.bench.Bench`` and the
design settings; everything it computes is memoised on the object, so the chapter "Engine
test bench", the UIO chapter and ``python -m aw table1`` each ask one ``Study`` and two
studies of two benches live side by side in one process.

Designs (all on the linearised, scaled bench loop ``Bench.loop``):

* ``AW`` — eq. (14) with Qc = I, Rc = I;
* ``AW_QcRc`` — eq. (14) with the weights of the rules of Section IV, made operational as
  ``Study.weights``: Rc weights each actuator by how long it saturates, Qc each controller
  state by how far the saturated run's state departs from the unsaturated run's;
* ``AW_QcRc_DeltaAct`` — eq. (22) with the same weights and the α rule of
  ``Study.alpha_choice``: the most performance-weighted α on a fixed grid whose certified γ
  covers the actuator dynamics (31), ‖Δ̃_act‖∞; if no α on the grid does, the most robust one;
* ``AW_UIO`` — the robust gain with the plant input estimated by the UIO of Section VI
  (``Study.uio``): the smallest input-noise weight of a fixed grid for which the extended
  loop with the saturation is certified by the circle criterion.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import control
import numpy as np

from aw.bench import Bench
from aw.core.analysis import (
    ActuatorVerdict,
    Analysis,
    Margin,
    allowable_uncertainty,
    analyse,
    known_actuator,
)
from aw.core.channels import Channels
from aw.core.compensator import Compensator
from aw.core.frequency import allowable_uncertainty_frequency, sector_margin_frequency
from aw.core.lmi import SolverOptions
from aw.core.loop import AWLoop
from aw.core.structured import StructuredMargin, structured_margin
from aw.core.synthesis import Design, nominal_design, robust_design
from aw.core.uio import (
    UIO,
    design_uio,
    extended_loop,
    extended_loop_margin,
    extended_loop_stable_nominal,
)
from aw.errors import AWInputError, NonFiniteError, UnstablePlantError
from aw.sim import simulate
from aw.sim.traces import SimulationResult
from aw.study.weights import actuator_cover, bench_families, family_weight
from aw.study.windup import saturated

__all__ = [
    "ALPHA_GRID",
    "DESIGNS",
    "LABELS",
    "PAPER_TABLE_I",
    "UIO_NOISE_GRID",
    "WEIGHT_SEARCH_RC",
    "WEIGHT_SPAN",
    "AlphaChoice",
    "BenchUIO",
    "Study",
    "Weights",
    "WeightingTrial",
    "alpha_rule",
    "iae",
    "peak_to_peak",
]

#: Names of the three designs of Table I, in the paper's order.
DESIGNS = ("AW", "AW_QcRc", "AW_QcRc_DeltaAct")
#: Table I of the paper: allowable norm-bounded actuator uncertainty γ (the paper's values).
PAPER_TABLE_I = {"AW": 1.82, "AW_QcRc": 1.58, "AW_QcRc_DeltaAct": 2.21}
#: α2 values (α1 = 1) tried by the α rule, from performance-weighted to robust.
ALPHA_GRID = (1.0, 1e-1, 1e-2, 1e-3, 1e-4)
#: input-noise weights (process noise of the input channel, eq. 25) tried by the UIO rule.
UIO_NOISE_GRID = (1e4, 1e6, 1e8, 1e10)
#: weights of the Section-IV rule span [1, WEIGHT_SPAN].
WEIGHT_SPAN = 10.0
LABELS = {"y": ["shaft torque", "engine speed"], "u": ["pedal", "dynamometer"]}
#: the weightings C2 is also asked of (``Study.weighting_search``): Qc the identity or the
#: rule's, and Rc = diag(r_pedal, r_dyno) from no preference to either actuator weighted
#: a hundredfold (the rule's own span is tenfold)
WEIGHT_SEARCH_RC = ((1.0, 1.0), (100.0, 1.0), (1.0, 100.0))


def iae(result: SimulationResult) -> np.ndarray:
    """Integrated absolute tracking error ∫|r − y| dt per output (scaled units · s)."""
    return np.trapezoid(np.abs(result.r - result.y), result.t, axis=0)


def peak_to_peak(result: SimulationResult, output: int, last: float) -> float:
    """max − min of output ``output`` over the last ``last`` seconds (scaled units)."""
    sel = result.t >= result.t[-1] - last
    seg = result.y[sel, output]
    return float(seg.max() - seg.min())


@dataclass(frozen=True)
class Weights:
    """Qc, Rc chosen by the Section-IV rule, with the quantities they were computed from."""

    Qc: np.ndarray
    Rc: np.ndarray
    state_mismatch_rms: np.ndarray
    saturation_fraction: np.ndarray


@dataclass(frozen=True)
class WeightingTrial:
    """One weighting of C2's search: the nominal design (14) with it and its run."""

    Qc: str  # "identity" or "rule" (Section IV's)
    Rc: tuple[float, ...]
    iae: np.ndarray  # per output, on the weights profile (scaled units · s)
    verified: bool


@dataclass(frozen=True)
class AlphaChoice:
    """The α of the robust design and every design the rule tried."""

    alpha: tuple[float, float]
    covers_actuator: bool
    tried: tuple[tuple[float, float, float], ...]  # (α2, γ certified, γ_p)


@dataclass(frozen=True, eq=False)
class BenchUIO:
    """The bench's UIO, what the extended loop of Fig. 5 certifies, and the rule's trials."""

    uio: UIO
    circle_certified: bool
    margin: Margin
    margin_frequency: float
    tried: tuple[tuple[float, bool], ...]  # (input_noise, circle certified)


def alpha_rule(design_at: Callable[[tuple[float, float]], Design], grid: tuple[float, ...],
               target: float, *, most_robust_first: bool = False,
               ) -> tuple[AlphaChoice, Design]:
    """The α rule of the robust designs: α1 = 1 and the first α2 of ``grid`` (from the most
    performance-weighted to the most robust) whose design certifies γ > ``target``; if none
    does, the last grid point.

    For exact optima of the objective ``α1 γ_Δ + α2 γ_p`` the optimal γ_Δ does not increase
    as α2 falls (the two optimality inequalities at α2 > α2' add to
    ``(α2 − α2')(γ_p − γ_p') ≤ 0``, so γ_p ≤ γ_p', and then γ_Δ' ≤ γ_Δ): the last grid point
    certifies the largest γ. With ``most_robust_first`` it is solved first, and where it does
    not certify the target it is the choice at once (one design instead of the grid's; the
    others could certify more only by the solver's inaccuracy). ``tried`` lists the designs
    solved, in grid order.

    Parameters
    ----------
    design_at : callable
        ``(α1, α2) ↦ Design`` with ``gamma_certified`` (e.g. ``robust_design`` with the
        study's weights).
    grid : tuple of float
        The α2 values, most performance-weighted first (``ALPHA_GRID``).
    target : float
        The γ to certify (‖Δ̃_act‖∞ of eq. (31)).
    most_robust_first : bool, default False
        Solve the last grid point first (above).

    Returns
    -------
    (AlphaChoice, Design)
        The choice with every design tried, and the chosen design.
    """
    done: dict[float, Design] = {}

    def at(a2: float) -> Design:
        if a2 not in done:
            done[a2] = design_at((1.0, a2))
        return done[a2]

    def choice(a2: float, covers: bool) -> tuple[AlphaChoice, Design]:
        tried = tuple((a, float(done[a].gamma_certified), done[a].h2_bound)
                      for a in grid if a in done)
        return AlphaChoice((1.0, a2), covers, tried), done[a2]

    if most_robust_first and not at(grid[-1]).gamma_certified > target:
        return choice(grid[-1], False)
    for a2 in grid:
        if at(a2).gamma_certified > target:
            return choice(a2, True)
    return choice(grid[-1], False)


def _spread(v: np.ndarray, span: float) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    top = v.max()
    return np.ones_like(v) if top <= 0 else 1.0 + (span - 1.0) * v / top


@dataclass(frozen=True, eq=False)
class Study:
    """The study of one bench under one set of design settings (memoised on the object).

    Parameters
    ----------
    bench : the engine test bench (``Bench.default()``: the shipped parameters).
    options : solver settings for every LMI of the study.
    alpha_grid, uio_noise_grid, weight_span : the design rules' settings.
    output_dt : sampling period of the simulated traces [s].
    weights_profile : the reference profile of the Section-IV weighting rule (Fig. 7's).
    actuator_profile : the reference profile of the runs with the actuator (Fig. 8's).
    certify_uio : require the LMI certificate of the circle criterion for the UIO loop the
        rule keeps (``False``: its exact frequency-domain twin decides alone — the sweep's
        setting, where a point must stay cheap).

    Examples
    --------
    >>> study = Study(Bench.default())          # doctest: +SKIP
    >>> study.table1()["rows"][0]["design"]     # doctest: +SKIP
    'AW'
    """

    bench: Bench
    options: SolverOptions = field(default_factory=SolverOptions)
    alpha_grid: tuple[float, ...] = ALPHA_GRID
    uio_noise_grid: tuple[float, ...] = UIO_NOISE_GRID
    weight_span: float = WEIGHT_SPAN
    output_dt: float = 0.002
    weights_profile: str = "fig7"
    actuator_profile: str = "fig8"
    certify_uio: bool = True

    @cached_property
    def _runs(self) -> dict:
        return {}

    @property
    def loop(self) -> AWLoop:
        """The loop of eq. (9) for the linearised bench (scaled deviation coordinates)."""
        return self.bench.loop

    def simulate(self, L: np.ndarray | None, *, profile: str = "fig7",
                 actuator: bool | control.StateSpace = False, saturated: bool = True,
                 linear: bool = False, estimator: control.StateSpace | None = None,
                 compensator: Compensator | None = None) -> SimulationResult:
        """Simulate the nonlinear bench (eq. 29, pedal dead time, saturation 30) in closed
        loop with the bench's controller.

        ``L``: AW gain (``None``: no AW); ``actuator``: ``True`` inserts Δ_act of eq. (31)
        (Fig. 4), a ``control.StateSpace`` (m × m) inserts that actuator instead;
        ``saturated=False``: the unconstrained reference — no limit anywhere on the input
        path: no saturation, and the torque map continued past its pedal grid by its own
        rule (``ScaledBench.unlimited``); ``linear=True`` (with ``saturated=False``): the
        linearised bench instead, the loop of eq. (9) with the pedal dead time;
        ``estimator``: the UIO of Section VI in place of the measured plant input;
        ``compensator``: a dynamic AW compensator (``aw.core.compensator.Compensator``) in
        place of the gain (``L`` must then be ``None``; ``x_c`` holds its states after the
        controller's).
        """
        if linear and saturated:
            raise AWInputError("the linearised bench is simulated without saturation: "
                               "linear=True needs saturated=False")
        key = (None if L is None else np.asarray(L, dtype=float).tobytes(), profile,
               actuator if isinstance(actuator, bool) else id(actuator), saturated, linear,
               None if estimator is None else id(estimator),
               None if compensator is None else id(compensator))
        if key in self._runs:  # the same run asked twice (e.g. by the weighting rule)
            return self._runs[key][0]
        plant = self.bench.scaled if saturated else self.bench.scaled.unlimited()
        ref = self.bench.reference_profile(profile)
        if isinstance(actuator, control.StateSpace):
            act = actuator
        else:
            act = self.bench.actuator_uncertainty if actuator else None
        run = simulate(self.loop, L, plant=None if linear else plant, saturated=saturated,
                       reference=ref,
                       duration=ref.duration, actuator=act,
                       delay=np.array(plant.input_delays), estimator=estimator,
                       compensator=compensator, output_dt=self.output_dt, labels=LABELS)
        # the objects keyed by id are kept alive with the run, so an id is never reused
        self._runs[key] = (run, actuator, estimator, compensator)
        return run

    @cached_property
    def base_design(self) -> Design:
        """The unweighted nominal design AW (needed by the weighting rule)."""
        return nominal_design(self.loop, options=self.options)

    @cached_property
    def weights(self) -> Weights:
        """Weights by the rules of Section IV, computed from simulations of the AW design.

        "High values in Rc are chosen for the critical actuators": r_j = 1 + 9 s_j / max s,
        with s_j the fraction of time actuator j saturates with AW (Qc = Rc = I) on the
        Figure-7 profile. "The values in Qc weight the controller-state errors considered
        more critical; to find them, the difference between the linear unsaturated and the
        nonlinear saturated controller states is considered": q_i = 1 + 9 e_i / max e, with
        e_i the RMS difference of controller state i between the unconstrained run and the
        saturated run with AW.
        """
        sat_run = self.simulate(self.base_design.L, profile=self.weights_profile)
        free_run = self.simulate(None, profile=self.weights_profile, saturated=False)
        if not np.all(np.isfinite(free_run.x_c)):
            bad = free_run.t[~np.all(np.isfinite(free_run.x_c), axis=1)]
            raise NonFiniteError(
                f"the unconstrained run of profile '{self.weights_profile}' (no limit on the "
                f"input path) diverges at t = {bad[0]:.3g} s: the Section IV weighting rule "
                "measures the controller states against it and has no reference")
        mismatch = np.sqrt(np.mean((free_run.x_c - sat_run.x_c) ** 2, axis=0))
        fraction = np.mean(saturated(sat_run), axis=0)
        return Weights(np.diag(_spread(mismatch, self.weight_span)),
                       np.diag(_spread(fraction, self.weight_span)), mismatch, fraction)

    @cached_property
    def alpha_choice(self) -> tuple[AlphaChoice, Design]:
        """α1 = 1 and the largest α2 of the grid whose robust design certifies
        γ > ‖Δ̃_act‖∞ of eq. (31); if none does, the last (most robust) grid point
        (``alpha_rule``, every grid point tried in turn)."""
        w = self.weights
        return alpha_rule(lambda a: robust_design(self.loop, w.Qc, w.Rc, alpha=a,
                                                  options=self.options),
                          self.alpha_grid, float(self.bench.delta_tilde_norm[1]))

    @cached_property
    def designs(self) -> dict[str, Design]:
        """The three designs of Table I (see the module docstring)."""
        w = self.weights
        return {"AW": self.base_design,
                "AW_QcRc": nominal_design(self.loop, w.Qc, w.Rc, options=self.options),
                "AW_QcRc_DeltaAct": self.alpha_choice[1]}

    @cached_property
    def weighting_search(self) -> tuple[WeightingTrial, ...]:
        """The nominal design (14) for every weighting of a small grid, each simulated on
        the weights profile: Qc the identity or the Section-IV rule's, Rc each of
        ``WEIGHT_SEARCH_RC``. C2 asks whether *the rule's* weighting improves the shaft
        torque; this asks whether *any* of these does (``aw.study.claims.claim_C2`` on each)."""
        trials = []
        n = self.loop.n_controller
        for qc_name, Qc in (("identity", np.eye(n)), ("rule", self.weights.Qc)):
            for rc in WEIGHT_SEARCH_RC:
                d = self.base_design if qc_name == "identity" and set(rc) == {1.0} else \
                    nominal_design(self.loop, Qc, np.diag(rc), options=self.options)
                run = self.simulate(d.L, profile=self.weights_profile)
                trials.append(WeightingTrial(qc_name, tuple(rc), iae(run), bool(d.verified)))
        return tuple(trials)

    @cached_property
    def analyses(self) -> dict[str, Analysis]:
        """``aw.core.analysis.analyse`` of each design (Table I's γ is ``gamma_margin``)."""
        return {name: analyse(self.loop, d.L, d.Qc, d.Rc, relaxed=True, options=self.options)
                for name, d in self.designs.items()}

    @cached_property
    def uio(self) -> BenchUIO:
        """The UIO for the robust bench design: the smallest grid weight for which the
        saturated loop with the UIO (Fig. 5, no actuator uncertainty) is certified by the
        circle criterion (11); the largest weight if none is. Also the allowable uncertainty
        of the extended loop (multiplier 20) by LMI and by its frequency-domain twin."""
        loop = self.loop
        L = self.designs["AW_QcRc_DeltaAct"].L
        tried = []
        uio, ok = None, False
        for noise in self.uio_noise_grid:
            uio = design_uio(loop.Ap, loop.Bp, loop.Cp, input_noise=noise)
            try:
                ext = extended_loop(loop, L, uio)
            except UnstablePlantError:  # the unsaturated loop with this observer is unstable
                tried.append((noise, False))
                continue
            # the KYP twin decides the circle criterion exactly and without a solver; the
            # LMI certificate is then required for the weight the rule keeps
            ok = sector_margin_frequency(ext).value > 1.0 and (not self.certify_uio or (
                extended_loop_stable_nominal(loop, L, uio, options=self.options) is not None))
            tried.append((noise, ok))
            if ok:
                break
        assert uio is not None
        try:
            twin = allowable_uncertainty_frequency(extended_loop(loop, L, uio)).value
        except UnstablePlantError as exc:
            return BenchUIO(uio, False, Margin(0.0, None, note=str(exc)), 0.0, tuple(tried))
        if twin > 0.0 and self.certify_uio:
            margin = extended_loop_margin(loop, L, uio, options=self.options)
        elif twin > 0.0:
            margin = Margin(0.0, None, note="not certified (certify_uio=False); the "
                            "frequency-domain twin gives the value")
        else:  # N(ω) ⊀ 0 at some ω: (21) is infeasible for every γ > 0 (KYP lemma)
            margin = Margin(0.0, None, note="the frequency-domain twin of (21) is 0: no γ > 0 "
                            "can be certified with multiplier (20)")
        return BenchUIO(uio, ok, margin, twin, tuple(tried))

    @cached_property
    def uio_estimator(self) -> control.StateSpace:
        """The observer (26) of ``uio`` as a system y → û_p (one object, so runs memoise)."""
        return self.uio.uio.estimator()

    @cached_property
    def uio_runs(self) -> tuple[SimulationResult, SimulationResult]:
        """Figure-8 runs of the robust gain with the measured plant input and with the UIO."""
        L = self.designs["AW_QcRc_DeltaAct"].L
        measured = self.simulate(L, actuator=True, profile=self.actuator_profile)
        with_uio = self.simulate(L, actuator=True, profile=self.actuator_profile,
                                 estimator=self.uio_estimator)
        return measured, with_uio

    @property
    def uio_iae_ratio(self) -> float:
        """Total IAE of AW_UIO over that of the robust design with measured input (Fig. 8)."""
        measured, with_uio = self.uio_runs
        return float(iae(with_uio).sum() / iae(measured).sum())

    # ------------------------------------------------ how much can a static gain certify?

    @cached_property
    def actuator_channels(self) -> Channels:
        """The actuator of eq. (31) as per-channel transfer functions."""
        u = self.bench.actuator_dynamics
        return Channels(tuple(((wn * wn,), (1.0, 2.0 * z * wn, wn * wn)) for wn, z in
                              ((u.wn_alpha, u.zeta_alpha), (u.wn_TD, u.zeta_TD))))

    @cached_property
    def family_weight(self) -> Channels:
        """The weight W = diag(W_i) fitted to cover the bench's actuator families
        (``aw.study.weights.family_weight`` of the bounds in the parameter file)."""
        return family_weight(bench_families(self.bench.raw))

    @cached_property
    def actuator_cover_ratio(self) -> float:
        """``max_i max_ω |Δ̃_i(jω)| / |W_i(jω)|`` of (31): (31) lies in the weighted class
        ``{I + δ W : ‖δ‖∞ < k}`` iff the certified k exceeds it."""
        return max(actuator_cover(self.actuator_channels.channel(i),
                                  self.family_weight.channel(i)).worst
                   for i in range(self.actuator_channels.m))

    @cached_property
    def known_actuator(self) -> dict[str, ActuatorVerdict]:
        """Each design with the actuator (31) itself in the loop (Fig. 4)."""
        return {name: known_actuator(self.loop, d.L, self.bench.actuator_uncertainty,
                                     options=self.options)
                for name, d in self.designs.items()}

    @cached_property
    def structured(self) -> dict[str, StructuredMargin]:
        """Each design's γ for a diagonal Δ̃ (one block per actuator), D-scaled."""
        return {name: structured_margin(self.loop, d.L, options=self.options)
                for name, d in self.designs.items()}

    @cached_property
    def weighted(self) -> dict[str, Margin]:
        """Each design's certified k for ``Δ_act = I + δ W`` with the family weight, under
        the relaxed multiplier (the unit weights of (20) certify nothing for the nominal
        designs, book appendix :ref:`app-multiplier`)."""
        W = self.family_weight.statespace()
        return {name: allowable_uncertainty(self.loop, d.L, weight=W, multiplier="relaxed",
                                            options=self.options)
                for name, d in self.designs.items()}

    @cached_property
    def weighted_design(self) -> Design:
        """The robust design (22) against the weighted class (Section-IV weights, the α of
        AW_QcRc_DeltaAct): does a static L certify a class containing (31)?"""
        w = self.weights
        return robust_design(self.loop, w.Qc, w.Rc, alpha=self.alpha_choice[0].alpha,
                             weight=self.family_weight.statespace(), options=self.options)

    def table1(self) -> dict:
        """Table I: allowable ‖Δ̃_act‖∞ of each design (ours and the paper's), in the JSON
        shape of ``python -m aw table1 --json``."""
        designs, analyses = self.designs, self.analyses
        rows = []
        for name in DESIGNS:
            a = analyses[name]
            rows.append({"design": name, "L": designs[name].L.tolist(),
                         "gamma_margin": a.gamma_margin.value,
                         "gamma_margin_frequency": a.gamma_margin_frequency,
                         "gamma_margin_relaxed": a.gamma_margin_relaxed.value
                         if a.gamma_margin_relaxed else None,
                         "h2_bound": designs[name].h2_bound,
                         "sector_margin": a.sector_margin.value,
                         "circle_certified": a.circle_certified,
                         "verified": bool(designs[name].verified and a.circle_certified),
                         "paper_gamma": PAPER_TABLE_I[name],
                         "known_actuator": self.known_actuator[name].as_dict(),
                         "structured_gamma": self.structured[name].value,
                         "weighted": {"k": self.weighted[name].value,
                                      "covers_actuator": self.weighted[name].value
                                      > self.actuator_cover_ratio,
                                      "weight": self.family_weight.as_json()["channels"]}})
        u = self.uio
        uio = {"L_uio": u.uio.L_uio.tolist(),
               "observer_poles": [[float(z.real), float(z.imag)] for z in u.uio.poles],
               "input_noise": u.uio.input_noise,
               "extended_loop_verified": u.circle_certified,
               "extended_loop_gamma_margin": u.margin.value,
               "extended_loop_gamma_margin_frequency": u.margin_frequency,
               "iae_ratio_vs_measured": self.uio_iae_ratio}
        wd = self.weighted_design
        weighted_design = {"L": wd.L.tolist(), "k": wd.gamma_certified,
                           "covers_actuator": wd.gamma_certified > self.actuator_cover_ratio,
                           "h2_bound": wd.h2_bound,
                           "weight": self.family_weight.as_json()["channels"]}
        return {"system": self.bench.system, "rows": rows, "weighted_design": weighted_design,
                "actuator_cover_ratio": self.actuator_cover_ratio,
                "actuator_uncertainty_hinf": self.bench.delta_tilde_norm[1],
                "robust_alpha": list(self.alpha_choice[0].alpha), "uio": uio}
