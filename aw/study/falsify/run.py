"""The falsification run: actuators drawn inside and outside a certified set
(:func:`draw_actuators`, rejection sampling), each simulated in closed loop with the
saturation and judged by :func:`aw.study.oscillation.sustained_oscillation` (:class:`Trial`),
counted in a :class:`FalsificationResult` (:func:`falsify`).
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import ArrayLike

from aw.errors import AWInputError, NonFiniteError
from aw.sim.traces import SimulationResult
from aw.study.falsify.actuators import Actuator
from aw.study.falsify.samplers import Sampler
from aw.study.falsify.sets import ActuatorSet, KnownActuator
from aw.study.oscillation import OscillationVerdict, sustained_oscillation

__all__ = ["FalsificationResult", "Trial", "draw_actuators", "falsify"]


def draw_actuators(aset: ActuatorSet, n: int, *, inside: bool, rng: np.random.Generator,
                   m: int, samplers: Sequence[Sampler] | None = None,
                   max_tries: int | None = None) -> list[tuple[Actuator, float]]:
    """Rejection sampling: n actuators inside (or outside) a set, with their ratios.

    Each try picks one of the samplers uniformly, draws, and keeps the draw when
    ``aset.contains`` agrees with ``inside``.

    Parameters
    ----------
    aset : ActuatorSet
        The set.
    n : int
        How many (≥ 0).
    inside : bool
        Inside or outside.
    rng : numpy.random.Generator
        The seeded generator.
    m : int
        Channels per actuator.
    samplers : sequence of Sampler, optional
        Default ``aset.default_samplers(inside)``.
    max_tries : int, optional
        Give up after this many draws (default ``200 · n + 100``).

    Returns
    -------
    list of (Actuator, float)
        The actuators and ``aset.ratio`` of each. A :class:`KnownActuator` drawn inside
        returns the one actuator once, whatever n.

    Raises
    ------
    AWInputError
        The set is empty and inside draws are asked for, no sampler, or too few accepted
        draws within ``max_tries`` (pass samplers that fit the set).
    """
    if n < 0:
        raise AWInputError(f"draw_actuators: n must be ≥ 0, got {n}")
    if n == 0:
        return []
    if inside and aset.is_empty():
        raise AWInputError(f"draw_actuators: the set {aset.describe()} is empty")
    pool = tuple(samplers) if samplers is not None else aset.default_samplers(inside)
    if not pool:
        raise AWInputError(f"draw_actuators: no sampler for draws {'in' if inside else 'out'}"
                           f"side {aset.describe()}")
    if inside and isinstance(aset, KnownActuator) and samplers is None:
        return [(aset.actuator, aset.ratio(aset.actuator))]
    tries = 200 * n + 100 if max_tries is None else max_tries
    out: list[tuple[Actuator, float]] = []
    for _ in range(tries):
        act = pool[int(rng.integers(len(pool)))].draw(rng, m)
        ratio = aset.ratio(act)
        is_in = aset.contains(act)
        if is_in == inside:
            out.append((act, ratio))
            if len(out) == n:
                return out
    raise AWInputError(f"draw_actuators: only {len(out)} of {n} draws "
                       f"{'inside' if inside else 'outside'} {aset.describe()} in {tries} "
                       "tries; pass samplers that fit the set")


@dataclass(frozen=True, eq=False)
class Trial:
    """One simulated actuator.

    Attributes
    ----------
    index : int
        Position in the run (inside draws first).
    inside : bool
        Drawn inside the set (verified by the predicate).
    actuator : Actuator
        The actuator (kind, parameters, transfer functions).
    ratio : float
        The set's deviation ratio (< 1 or ≤ 1 inside).
    iae : tuple of float
        ∫|r − y| dt per output (``nan`` when diverged).
    tail_p2p : tuple of float
        max − min of each output over the oscillation test's last window.
    verdict : OscillationVerdict or None
        :func:`aw.study.oscillation.sustained_oscillation` of the run (``None`` when the simulation
        raised).
    diverged : bool
        Non-finite traces, a growing envelope, or the simulation raised.
    seconds : float
        Wall time of the simulation.
    error : str
        The simulation's exception, if any.
    """

    index: int
    inside: bool
    actuator: Actuator
    ratio: float
    iae: tuple[float, ...]
    tail_p2p: tuple[float, ...]
    verdict: OscillationVerdict | None
    diverged: bool
    seconds: float
    error: str = ""

    @property
    def oscillating(self) -> bool:
        """A sustained oscillation or a divergence (what falsifies a certificate)."""
        return self.diverged or (self.verdict is not None and self.verdict.detected)

    def as_dict(self) -> dict:
        """JSON-ready record."""
        def num(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        return {"index": self.index, "inside": self.inside, "actuator": self.actuator.as_dict(),
                "ratio": num(self.ratio), "iae": [num(v) for v in self.iae],
                "tail_p2p": [num(v) for v in self.tail_p2p], "oscillating": self.oscillating,
                "diverged": self.diverged, "seconds": self.seconds, "error": self.error,
                "verdict": self.verdict.as_dict() if self.verdict is not None else None}


@dataclass(frozen=True, eq=False)
class FalsificationResult:
    """All trials of one falsification run and their counts.

    Attributes
    ----------
    design : str
        The design's name (or ``"L"`` for a gain passed directly).
    set : dict
        ``ActuatorSet.describe()``.
    seed : int
        The generator's seed.
    trials : tuple of Trial
        Inside draws first, then outside.
    n_inside_requested, n_outside_requested : int
        What was asked for.
    note : str
        E.g. "the set is empty: no inside draws".
    """

    design: str
    set: dict
    seed: int
    trials: tuple[Trial, ...]
    n_inside_requested: int
    n_outside_requested: int
    note: str = ""
    profile: str = ""

    @property
    def inside(self) -> tuple[Trial, ...]:
        """The trials drawn inside the set."""
        return tuple(t for t in self.trials if t.inside)

    @property
    def outside(self) -> tuple[Trial, ...]:
        """The trials drawn outside the set."""
        return tuple(t for t in self.trials if not t.inside)

    @property
    def counterexamples(self) -> tuple[Trial, ...]:
        """Inside the set and oscillating or diverging: each one falsifies the certificate."""
        return tuple(t for t in self.inside if t.oscillating)

    @property
    def inside_oscillating(self) -> int:
        """How many inside trials oscillate or diverge (0 for a valid certificate)."""
        return len(self.counterexamples)

    @property
    def outside_oscillating(self) -> int:
        """How many outside trials oscillate or diverge (the certificate's conservatism)."""
        return sum(t.oscillating for t in self.outside)

    @property
    def falsified(self) -> bool:
        """Some actuator inside the set oscillates or diverges."""
        return self.inside_oscillating > 0

    @property
    def seconds_per_simulation(self) -> float:
        """Mean wall time of one simulation [s]."""
        return float(np.mean([t.seconds for t in self.trials])) if self.trials else math.nan

    def summary(self) -> dict:
        """Counts and cost, JSON-ready."""
        return {"design": self.design, "set": self.set, "seed": self.seed,
                "profile": self.profile,
                "inside": len(self.inside), "outside": len(self.outside),
                "inside_oscillating": self.inside_oscillating,
                "outside_oscillating": self.outside_oscillating,
                "falsified": self.falsified,
                "seconds_per_simulation": self.seconds_per_simulation, "note": self.note}

    def as_dict(self) -> dict:
        """The summary and every trial."""
        return {**self.summary(), "trials": [t.as_dict() for t in self.trials]}


SimulateFn = Callable[[np.ndarray | None, control.StateSpace], SimulationResult]


def _target(target: object, design: str | ArrayLike | None, profile: str
            ) -> tuple[SimulateFn, np.ndarray | None, str, int | None, dict]:
    if hasattr(target, "designs") and hasattr(target, "simulate") and hasattr(target, "loop"):
        if not isinstance(design, str):
            raise AWInputError("falsify: with a Study, design must be a design name, e.g. "
                               "'AW_QcRc_DeltaAct'")
        designs = target.designs  # type: ignore[attr-defined]
        if design not in designs:
            raise AWInputError(f"falsify: unknown design {design!r}; known: {sorted(designs)}")
        L = designs[design].L
        loop = target.loop  # type: ignore[attr-defined]
        osc: dict = {}
        sat = loop.saturation
        if sat is not None and np.all(np.isfinite(sat.upper - sat.lower)):
            osc["input_range"] = sat.upper - sat.lower

        def sim(gain: np.ndarray | None, act: control.StateSpace) -> SimulationResult:
            return target.simulate(gain, profile=profile, actuator=act)  # type: ignore[attr-defined]

        return sim, L, design, loop.m, osc
    if not callable(target):
        raise AWInputError("falsify: target must be an aw.study.Study or a callable "
                           "simulate(L, actuator) -> SimulationResult")
    L = None if design is None or isinstance(design, str) else np.asarray(design, dtype=float)
    name = design if isinstance(design, str) else "L"
    return target, L, name, None, {}  # type: ignore[return-value]


def falsify(target: object, design: str | ArrayLike | None, aset: ActuatorSet,
            n_inside: int, n_outside: int, seed: int, *, profile: str = "fig8",
            m: int | None = None, samplers_inside: Sequence[Sampler] | None = None,
            samplers_outside: Sequence[Sampler] | None = None,
            oscillation: dict | None = None,
            progress: Callable[[Trial], None] | None = None,
            only: Sequence[int] | None = None) -> FalsificationResult:
    """Simulate actuators drawn inside and outside a set; count the oscillating ones.

    Parameters
    ----------
    target : Study or callable
        An ``aw.study.Study`` (then every run is ``study.simulate(L, profile=profile,
        actuator=ss)`` on the nonlinear bench with saturation), or any callable
        ``simulate(L, actuator_statespace) -> SimulationResult``.
    design : str or array_like or None
        With a Study: the design's name (``study.designs[design].L``). With a callable: the
        gain L passed to it (a string is only a name, L is then ``None``).
    aset : ActuatorSet
        The certified set (:class:`NormBall`, :class:`WeightedSet`, :class:`KnownActuator`,
        :class:`LowpassFamily`).
    n_inside, n_outside : int
        Draws inside and outside (rejection sampling, :func:`draw_actuators`). Inside a
        :class:`KnownActuator` there is one actuator; inside an empty set none (noted).
    seed : int
        Seed of the ``numpy.random.Generator`` (inside draws first, then outside).
    profile : str
        The Study's reference profile.
    m : int, optional
        Channels per actuator; default the Study's loop or the set's channel count.
    samplers_inside, samplers_outside : sequence of Sampler, optional
        Default: the set's ``default_samplers``.
    oscillation : dict, optional
        Keyword arguments of :func:`aw.study.oscillation.sustained_oscillation` (e.g. ``window``
        for a loop slower than the bench). With a Study, ``input_range`` defaults to the
        saturation spans.
    progress : callable, optional
        Called with each finished Trial.
    only : sequence of int, optional
        Simulate only the trials of these indices (the draws are made as for the whole run,
        so trial k is the same actuator): one trial of a stored run recomputed.

    Returns
    -------
    FalsificationResult
        ``counterexamples`` (inside and oscillating) must be empty for a valid certificate.

    Raises
    ------
    AWInputError
        Unknown design, no channel count, a sampling failure (:func:`draw_actuators`).
    """
    sim, L, name, m_target, osc_defaults = _target(target, design, profile)
    m = m if m is not None else m_target if m_target is not None else aset.m
    if m is None:
        raise AWInputError("falsify: pass m (the number of actuator channels)")
    rng = np.random.default_rng(seed)
    note = ""
    if n_inside > 0 and aset.is_empty():
        ins: list[tuple[Actuator, float]] = []
        note = f"the set {aset.describe()} is empty: no inside draws"
    else:
        ins = draw_actuators(aset, n_inside, inside=True, rng=rng, m=m,
                             samplers=samplers_inside)
    outs = draw_actuators(aset, n_outside, inside=False, rng=rng, m=m,
                          samplers=samplers_outside)
    osc_kwargs = {**osc_defaults, **(oscillation or {})}
    trials = []
    for k, (act, ratio) in enumerate([*ins, *outs]):
        if only is not None and k not in only:
            continue
        trial = _run(sim, L, k, k < len(ins), act, ratio, osc_kwargs)
        trials.append(trial)
        if progress is not None:
            progress(trial)
    return FalsificationResult(name, aset.describe(), seed, tuple(trials), n_inside,
                               n_outside, note, profile)


def _run(sim: SimulateFn, L: np.ndarray | None, index: int, inside: bool, act: Actuator,
         ratio: float, osc_kwargs: dict) -> Trial:
    ss = act.statespace()
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # divergence is a result here
            res = sim(L, ss)
    except (ArithmeticError, NonFiniteError, np.linalg.LinAlgError) as exc:
        return Trial(index, inside, act, ratio, (), (), None, True,
                     time.perf_counter() - t0, f"{type(exc).__name__}: {exc}")
    seconds = time.perf_counter() - t0
    verdict = sustained_oscillation(res, **osc_kwargs)
    y, r = np.asarray(res.y, dtype=float), np.asarray(res.r, dtype=float)
    with np.errstate(invalid="ignore", over="ignore"):
        iae = np.trapezoid(np.abs(r - y), res.t, axis=0)
    p = y.shape[1]
    tail = verdict.tail_p2p("y") if verdict.channels else (math.nan,) * p
    return Trial(index, inside, act, ratio, tuple(float(v) for v in iae),
                 tuple(float(v) for v in tail), verdict, verdict.diverged, seconds)
