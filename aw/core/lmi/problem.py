"""One LMI problem abstraction: every synthesis, analysis and observer problem of the package
is stated as an ``LMIProblem`` — variables, inequalities registered once, an objective — and
``LMIProblem.solve`` does the rest in one place:

1. each registered inequality is imposed on the cvxpy variables with the strictness δ
   (``F ⪯ −δ I``, ``F ⪰ δ I``, ``f ≥ δ``);
2. the SDP is solved (``SolverOptions``: Clarabel or SCS);
3. the same builders are evaluated in numpy at the returned values and each block's extreme
   eigenvalue is re-checked against its margin (``aw.core.lmi.certificate``);
4. when the re-check fails, δ is raised ×10 and the problem solved again, up to
   ``SolverOptions.attempts`` levels (with SCS, each level is first re-solved with tighter
   tolerances);
5. the result carries the ``Certificate``.

A solver's status "infeasible" raises ``InfeasibleStatusError``, whose ``certify()`` computes
a Farkas certificate of infeasibility on demand and re-checks it in numpy
(``LMIProblem.certify_infeasible``, ``aw.core.lmi.farkas``): the status alone proves nothing.

``LMIProblem.construct`` is the solver-free route for a feasibility problem in one symmetric
variable whose LMI has the dual KYP shape: X from a Riccati equation (``aw.core.lmi.riccati``),
re-checked by the same numpy checks (step 3).

A builder takes ``(v, ops)``: ``v`` holds the variables by name (cvxpy variables while
solving, numpy arrays while re-checking) and ``ops`` the operations that differ between the
two (``ops.bmat`` is ``cvxpy.bmat`` or ``numpy.block``; ``ops.trace``, ``ops.diag``), so the
inequality that is verified is the one that was imposed. A solver's status is never taken as
proof (book appendix, :ref:`app-balancing`).

Examples
--------
>>> import numpy as np
>>> prob = LMIProblem("Lyapunov")
>>> prob.symmetric("P", 1)
>>> prob.add("A'P + PA < 0", lambda v, ops: ops.bmat([[-2.0 * v.P]]))
>>> prob.add("P > I", lambda v, ops: v.P - np.eye(1), ">0")
>>> sol = prob.solve()
>>> sol.certificate.verified, bool(sol.values.P[0, 0] > 1)
(True, True)
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from types import SimpleNamespace

import cvxpy as cp
import numpy as np

from aw.core.linalg import sym
from aw.core.lmi.cache import SolveCache, data_key
from aw.core.lmi.certificate import Certificate, LMICheck, check_matrix, check_scalar
from aw.core.lmi.farkas import InfeasibilityCertificate, farkas_certificate
from aw.core.lmi.inequality import CVXPY_OPS, NUMPY_OPS, Builder, Inequality
from aw.core.lmi.options import SolverOptions
from aw.core.lmi.riccati import dual_kyp_form, riccati_solution
from aw.errors import CertificateError, InfeasibleStatusError, NumericalTroubleError

__all__ = ["CVXPY_OPS", "NUMPY_OPS", "Inequality", "LMIProblem", "Solution"]

_INFEASIBLE = {cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE, cp.UNBOUNDED, cp.UNBOUNDED_INACCURATE}
_SCS_SETTINGS = {"eps_abs": 1e-7, "eps_rel": 1e-7, "max_iters": 200_000}
#: SCS re-solves a problem whose certificate failed with these before δ is raised: a design is
#: not discarded by a re-check that a more accurate solve would pass
_SCS_TIGHT = {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iters": 400_000}

#: Clarabel's KKT systems, whose PSD cones make them dense, factorised by its supernodal
#: ``faer`` solver instead of the default ``qdldl``: the same iterates to the solver's
#: accuracy, the solve about twice as fast on the bench's designs (26 states: 0.47 s against
#: 0.94 s for (22)); one thread, so that a result does not depend on the thread schedule
_CLARABEL_SETTINGS = {"direct_solve_method": "faer", "max_threads": 1}

#: what to try when the solver cannot decide
_TRY = "try the other solver (--solver) or a better scaled model"



@dataclass(frozen=True)
class Solution:
    """A solved and re-checked LMI problem: the variables' values and the certificate."""

    values: SimpleNamespace
    certificate: Certificate

    @property
    def verified(self) -> bool:
        """Whether the certificate verified.

        Returns
        -------
        bool
            ``certificate.verified``.
        """
        return self.certificate.verified


def _run_solver(prob: cp.Problem, options: SolverOptions, settings: dict) -> None:
    """Compile ``prob``, solve its conic data (or read the result of the same data back from
    ``options.cache``) and unpack the result into the problem's variables — what
    ``prob.solve`` does, in cvxpy's documented three steps."""
    solver = cp.CLARABEL if options.solver == "clarabel" else cp.SCS
    data, chain, inverse = prob.get_problem_data(solver, solver_opts=settings)
    store = None if options.cache is None else SolveCache(options.cache)
    key = None if store is None else data_key(data, options.solver, settings)
    raw = None if store is None else store.load(key)
    if raw is None:
        raw = chain.solve_via_data(prob, data, False, False, settings)
        if store is not None:
            store.store(key, raw)
    prob.unpack_results(raw, chain, inverse)


class LMIProblem:
    """An LMI problem stated once: variables, inequalities, bounds and an objective.

    Parameters
    ----------
    name : the problem's name in certificates and messages, e.g. ``"nominal AW design (14)"``.
    """

    def __init__(self, name: str) -> None:
        self.name = name
        self._vars = SimpleNamespace()
        # inequalities and plain bounds, in the order they are imposed
        self._items: list[Inequality | Callable[[SimpleNamespace, float], list]] = []
        self._objective: Callable[[SimpleNamespace], object] | None = None
        self._sense = "min"

    # ------------------------------------------------------------------ statement

    def _new(self, name: str, var: cp.Variable) -> cp.Variable:
        if hasattr(self._vars, name):
            raise ValueError(f"{self.name}: variable {name!r} declared twice")
        setattr(self._vars, name, var)
        return var

    def symmetric(self, name: str, n: int) -> None:
        """Declare a symmetric n × n variable.

        Parameters
        ----------
        name : str
            The variable's name: ``v.<name>`` in builders, objectives and the solution's
            ``values``.
        n : int
            Its size.

        Raises
        ------
        ValueError
            A variable of that name is declared already.
        """
        self._new(name, cp.Variable((n, n), symmetric=True, name=name))

    def matrix(self, name: str, shape: tuple[int, int]) -> None:
        """Declare a full matrix variable.

        Parameters
        ----------
        name : str
            The variable's name: ``v.<name>`` in builders, objectives and the solution's
            ``values``.
        shape : tuple of int
            Its ``(rows, columns)``.

        Raises
        ------
        ValueError
            A variable of that name is declared already.
        """
        self._new(name, cp.Variable(shape, name=name))

    def vector(self, name: str, k: int) -> None:
        """Declare a vector variable of k entries.

        Parameters
        ----------
        name : str
            The variable's name: ``v.<name>`` in builders, objectives and the solution's
            ``values``.
        k : int
            Its number of entries (a 1-D variable of shape ``(k,)``).

        Raises
        ------
        ValueError
            A variable of that name is declared already.
        """
        self._new(name, cp.Variable(k, name=name))

    def scalar(self, name: str) -> None:
        """Declare a scalar variable.

        Parameters
        ----------
        name : str
            The variable's name: ``v.<name>`` in builders, objectives and the solution's
            ``values`` (a 0-d array there).

        Raises
        ------
        ValueError
            A variable of that name is declared already.
        """
        self._new(name, cp.Variable(name=name))

    @property
    def variables(self) -> SimpleNamespace:
        """The cvxpy variables by name (for objectives written by the caller).

        Returns
        -------
        types.SimpleNamespace
            One ``cvxpy.Variable`` per declared name (the problem's own, not a copy).
        """
        return self._vars

    @property
    def inequalities(self) -> tuple[Inequality, ...]:
        """The registered inequalities, in order (plain bounds left out).

        Returns
        -------
        tuple of Inequality
            Imposed and re-checked-only ones alike, in the order of ``add``.
        """
        return tuple(q for q in self._items if isinstance(q, Inequality))

    @property
    def bound_count(self) -> int:
        """How many plain constraints (``bound``) are registered.

        Returns
        -------
        int
            The number of ``bound`` builders (not of the constraints each returns).
        """
        return sum(not isinstance(q, Inequality) for q in self._items)

    def add(self, name: str, builder: Builder, sense: str = "<0", *, imposed: bool = True,
            strict: bool = True, scalar: bool = False) -> None:
        """Register an inequality (see ``Inequality``).

        Parameters
        ----------
        name : str
            Shown in the certificate and in error messages.
        builder : callable
            ``(v, ops) -> F``: the matrix (or, for ``scalar=True``, the scalar) from the
            variables ``v`` and the operations ``ops`` (``CVXPY_OPS`` or ``NUMPY_OPS``).
        sense : str, optional
            ``"<0"`` (default) for ``F ≺ 0``, ``">0"`` for ``F ≻ 0``.
        imposed : bool, optional
            Impose it with the strictness δ (default); ``False`` only re-checks it (an
            inequality implied by the others).
        strict : bool, optional
            Re-check it against the margin of δ (default); ``False`` against the rounding
            level only.
        scalar : bool, optional
            ``F`` is a scalar (imposed ``f ≥ δ`` or ``f ≤ −δ``); default ``False``.

        Raises
        ------
        ValueError
            ``sense`` is neither ``"<0"`` nor ``">0"``.
        """
        if sense not in ("<0", ">0"):
            raise ValueError(f"sense must be '<0' or '>0', got {sense!r}")
        self._items.append(Inequality(name, builder, sense, imposed, strict, scalar))

    def bound(self, builder: Callable[[SimpleNamespace, float], list]) -> None:
        """A plain constraint that is not part of the certificate (a cap that keeps the
        problem bounded, a positivity imposed elementwise): ``builder(v, δ) -> [constraints]``,
        in order among the registered inequalities.

        A problem with a bound is never ``construct``-ed, and a certificate of
        infeasibility leaves its bounds out (``InfeasibilityCertificate.bounds``).

        Parameters
        ----------
        builder : callable
            ``(v, δ) -> list``: cvxpy constraints on the variables ``v`` for the strictness
            δ in force; not re-checked in numpy.
        """
        self._items.append(builder)

    def minimise(self, objective: Callable[[SimpleNamespace], object]) -> None:
        """The objective ``v -> expression`` (omit for a feasibility problem).

        Parameters
        ----------
        objective : callable
            ``v -> expression``: a scalar cvxpy expression of the variables ``v``, to be
            minimised; a later call replaces an earlier one.
        """
        self._objective = objective

    # ------------------------------------------------------------------ solution

    def _constraints(self, delta: float) -> list:
        v = self._vars
        out: list = []
        for ineq in self._items:
            if not isinstance(ineq, Inequality):
                out.extend(ineq(v, delta))
                continue
            if not ineq.imposed:
                continue
            F = ineq.builder(v, CVXPY_OPS)
            if ineq.scalar:
                out.append(F >= delta if ineq.sense == ">0" else F <= -delta)
            else:
                eye = delta * np.eye(F.shape[0])
                out.append(sym(F) << -eye if ineq.sense == "<0" else sym(F) >> eye)
        return out

    def _values(self) -> SimpleNamespace:
        vals = SimpleNamespace()
        for key, var in vars(self._vars).items():
            if var.value is None:  # a solver's failure: it reported success
                raise NumericalTroubleError(f"{self.name}: solver returned no value for "
                                            f"{key}; {_TRY}")
            setattr(vals, key, np.array(var.value, dtype=float))
        return vals

    def _checks(self, vals: SimpleNamespace, delta: float, skip: tuple[str, ...] = (),
                ) -> list[LMICheck]:
        checks = []
        for ineq in self._items:
            if not isinstance(ineq, Inequality) or ineq.name in skip:
                continue
            F = ineq.builder(vals, NUMPY_OPS)
            d = delta if ineq.strict else 0.0
            if ineq.scalar:
                checks.append(check_scalar(ineq.name, float(F), ineq.sense, d))
            else:
                checks.append(check_matrix(ineq.name, F, ineq.sense, d))
        return checks

    def _solve_once(self, options: SolverOptions, delta: float, tight: bool = False,
                    ) -> tuple[str, float]:
        objective = cp.Minimize(0) if self._objective is None else cp.Minimize(
            self._objective(self._vars))
        with warnings.catch_warnings():
            # an "inaccurate" status is kept in the certificate; the numpy re-check decides
            warnings.simplefilter("ignore")
            try:
                prob = cp.Problem(objective, self._constraints(delta))
            except (ValueError, OverflowError) as exc:
                raise NumericalTroubleError(
                    f"{self.name}: the problem's data are not finite ({exc}); rescale the "
                    "model or the weights") from None
            kwargs = ((_SCS_TIGHT if tight else _SCS_SETTINGS) if options.solver == "scs"
                      else _CLARABEL_SETTINGS)
            t0 = time.perf_counter()
            try:
                _run_solver(prob, options, kwargs)
            except (KeyboardInterrupt, SystemExit):
                raise
            except cp.error.SolverError as exc:
                raise NumericalTroubleError(f"{self.name}: solver {options.solver} failed "
                                            f"({exc}); {_TRY}") from None
            except ValueError as exc:  # cvxpy: "Problem data contains NaN or Inf"
                raise NumericalTroubleError(f"{self.name}: {exc}; {_TRY}") from None
            except BaseException as exc:  # noqa: BLE001 — a Rust panic inside the solver
                raise NumericalTroubleError(
                    f"{self.name}: solver {options.solver} crashed "
                    f"({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})"
                    f"; {_TRY}") from None
        elapsed = time.perf_counter() - t0
        status = prob.status
        if status in (cp.INFEASIBLE, cp.UNBOUNDED):
            # a status, not a proof: the certificate of infeasibility is computed on demand
            raise InfeasibleStatusError(
                f"{self.name}: infeasible (solver {options.solver}, status '{status}')",
                problem=self.name, solver=options.solver, status=str(status),
                certify=lambda: self.certify_infeasible(options))
        if status in _INFEASIBLE or status is None or status == cp.SOLVER_ERROR:
            raise NumericalTroubleError(f"{self.name}: solver {options.solver} could not "
                                        f"decide (status '{status}'); {_TRY}")
        return str(status), elapsed

    def construct(self, options: SolverOptions | None = None, *, minimal: bool = False,
                  ) -> Solution | None:
        """A verified solution built without a solver, or ``None``.

        Applies to a feasibility problem (no objective, no plain bounds) in one symmetric
        variable X with one imposed ``≺ 0`` inequality of the dual KYP shape of
        ``aw.core.lmi.riccati`` (any other inequality only re-checked or ``X ≻ 0``): X is built
        from the Riccati equation of ``F(X) + εI ⪯ 0`` and re-checked at the strictness
        ``options.constructed_delta`` (no allowance for a solver's inaccuracy: 1e-8 unless
        one is given) by the same numpy checks as a solver's X (certificate solver
        ``"riccati"``, status ``"constructed"``). ``None`` — not applicable, or no X passed
        the re-check — proves nothing; solve the SDP then.

        Parameters
        ----------
        options : SolverOptions, optional
            Only its ``constructed_delta`` is used (default ``SolverOptions()``).
        minimal : bool, optional
            Ask for the least X that passes (for a figure computed from X that grows with
            it, as the H2 bound of the Gramian form) instead of one deep inside (default).

        Returns
        -------
        Solution or None
            The verified solution, or ``None`` (not applicable, or no X passed).

        Examples
        --------
        >>> prob = LMIProblem("circle criterion")
        >>> prob.symmetric("X", 1)
        >>> prob.add("F(X) < 0", lambda v, o: o.bmat([[-2.0 * v.X, 1.0 + v.X],
        ...                                           [1.0 + v.X, -4.0 * np.eye(1)]]))
        >>> sol = prob.construct()
        >>> sol.certificate.solver, sol.certificate.status, sol.verified
        ('riccati', 'constructed', True)
        """
        options = SolverOptions() if options is None else options
        names = list(vars(self._vars))
        if self._objective is not None or len(names) != 1:
            return None
        var = getattr(self._vars, names[0])
        if var.ndim != 2 or var.shape[0] != var.shape[1] or not var.attributes.get("symmetric"):
            return None
        lmis = [q for q in self._items if isinstance(q, Inequality) and q.imposed
                and not q.scalar and q.sense == "<0"]
        if len(lmis) != 1 or any(not isinstance(q, Inequality) for q in self._items):
            return None
        n, key, builder = var.shape[0], names[0], lmis[0].builder

        def values(X: np.ndarray) -> SimpleNamespace:
            return SimpleNamespace(**{key: X})

        t0 = time.perf_counter()
        form = dual_kyp_form(lambda X: builder(values(X), NUMPY_OPS), n)
        if form is None:
            return None
        delta = options.constructed_delta
        checks: list[LMICheck] = []

        def accept(X: np.ndarray) -> bool:
            checks[:] = self._checks(values(X), delta)
            return all(c.passed for c in checks)

        X = riccati_solution(form, accept, floor=delta / 5,  # twice the margin δ/10
                             minimal=minimal)
        if X is None:
            return None
        cert = Certificate(self.name, "riccati", "constructed", time.perf_counter() - t0,
                           delta, tuple(checks))
        return Solution(values(X), cert.require())

    def recheck(self, values: SimpleNamespace, options: SolverOptions | None = None, *,
                source: str = "recheck", elapsed: float | None = None,
                skip: tuple[str, ...] = ()) -> Solution | None:
        """The numpy re-check of every inequality at ``values`` found elsewhere (by another
        problem's solve), as a solver's values are re-checked: the certificate, or ``None``.

        Parameters
        ----------
        values : types.SimpleNamespace
            A value for each variable of the problem, by name.
        options : SolverOptions, optional
            Its strictness ``delta`` is the margin of the check (default
            ``SolverOptions()``).
        source : str, optional
            What found the values, recorded as the certificate's solver (default
            ``"recheck"``; ``"kyp"`` for the frequency route of ``aw.core.kyp``).
        elapsed : float, optional
            The time spent finding the values, added to the re-check's in the certificate's
            ``solve_time`` (default: the re-check's alone).
        skip : tuple of str, optional
            Names of inequalities certified elsewhere, left out of this re-check (their
            variables need no value; default: none).

        Returns
        -------
        Solution or None
            The values with their verified certificate (solver ``source``, status
            ``"given"``), or ``None`` when an inequality fails its check.

        Examples
        --------
        >>> import numpy as np
        >>> prob = LMIProblem("Lyapunov")
        >>> prob.symmetric("X", 1)
        >>> prob.add("A X + X A' < 0", lambda v, o: -2.0 * v.X)
        >>> prob.add("X > 0", lambda v, o: v.X, ">0")
        >>> from types import SimpleNamespace
        >>> prob.recheck(SimpleNamespace(X=np.eye(1))) is not None
        True
        >>> prob.recheck(SimpleNamespace(X=-np.eye(1))) is None
        True
        """
        options = SolverOptions() if options is None else options
        t0 = time.perf_counter()
        checks = tuple(self._checks(values, options.delta, skip))
        if not all(c.passed for c in checks):
            return None
        cert = Certificate(self.name, source, "given",
                           time.perf_counter() - t0 + (elapsed or 0.0),
                           options.delta, checks)
        return Solution(values, cert.require())

    def certify_infeasible(self, options: SolverOptions | None = None,
                           ) -> InfeasibilityCertificate:
        """A certificate of infeasibility of the imposed inequalities (theorem of
        alternatives), re-checked in numpy: ``aw.core.lmi.farkas.farkas_certificate``. Look at
        ``accepted`` — a candidate that does not re-check proves nothing.

        Parameters
        ----------
        options : SolverOptions, optional
            Its solver solves the margin problem (default ``SolverOptions()``).

        Returns
        -------
        InfeasibilityCertificate
            The candidate and its re-check (``accepted``, else its ``reason``); a solver's
            failure gives a candidate that is not accepted, not an exception.
        """
        return farkas_certificate(self, options)

    def solve(self, options: SolverOptions | None = None, *, escalate: bool = True,
              ) -> Solution:
        """Solve, re-check in numpy, escalate δ when the re-check or the solver fails.

        At the optimum an LMI sits on its margin ``−δ I``; interior-point accuracy is
        relative to the size of the variables, so for large variables the re-check can miss
        by a little, and near a degenerate optimum the solver itself can fail (which of
        those happens can depend on the BLAS kernel's rounding). A larger δ moves the
        solution inside, at the price of a slightly more conservative figure (the
        certificate records the δ used). A failed re-check or a failed solve is retried; a
        status "infeasible" is not: an infeasible problem stays infeasible with a larger δ.

        Parameters
        ----------
        options : SolverOptions, optional
            Solver settings (default ``SolverOptions()``).
        escalate : bool, optional
            Try δ, 10δ, … up to ``options.attempts`` levels (default); ``False``: δ only.

        Returns
        -------
        Solution
            The values and their verified certificate.

        Raises
        ------
        InfeasibleStatusError
            (An ``LMIInfeasibleError``.) The solver reports infeasibility; not a proof
            until its ``certify()`` returns a certificate.
        NumericalTroubleError
            (A subclass.) Every strictness tried failed, the last because the solver
            failed or its status was inaccurate.
        CertificateError
            (A subclass of that.) Every strictness tried failed, the last because the
            numpy re-check failed.
        """
        options = SolverOptions() if options is None else options
        attempts = options.attempts if escalate else 1
        last: NumericalTroubleError | None = None
        tries = [(k, False) for k in range(attempts)]
        if options.solver == "scs" and escalate:  # a tighter solve at each δ before raising it
            tries = [(k, tight) for k in range(attempts) for tight in (False, True)]
        for k, tight in tries:
            delta = options.delta * 10.0**k
            try:
                status, elapsed = self._solve_once(options, delta, tight)
                vals = self._values()
            except InfeasibleStatusError:
                raise  # infeasible stays infeasible with a larger δ
            except NumericalTroubleError as exc:
                # the solver failed at this strictness (near a degenerate optimum an
                # interior-point method can lose its way): a larger δ gives it a wider
                # interior, as for a failed re-check
                last = exc
                continue
            cert = Certificate(self.name, options.solver, status, elapsed, delta,
                               tuple(self._checks(vals, delta)))
            try:
                return Solution(vals, cert.require())
            except CertificateError as exc:
                last = exc
        assert last is not None
        raise last
