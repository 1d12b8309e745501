"""Stiffness allocation along a chain: the most critical force for a budget, and its robust variant.

The design variables are the joint stiffnesses ``k : (n,)``; the lengths and the tip stay as
given.  The budget is

.. math::  B(k) = \\sum_i c_i k_i^p,

with ``p = 1`` for a budget on total stiffness and ``p = 1/2`` for similar cross-sections
(material volume grows as the square root of the bending stiffness).  :func:`optimize_stiffness`
maximises the critical force ``P(k)`` at a fixed budget or, with ``target_force``, minimises the
budget that carries a required force.  Both are one problem: ``P`` is homogeneous of degree one
in ``k`` and ``B`` of degree ``p``, so ``P(k) / B(k)^{1/p}`` is scale free and the best design
for one budget, scaled, is the best for every budget and every target force.

``P(k) = min_theta sum k_i q_i^2 / theta^T M theta`` (the Rayleigh quotient of the straight
chain, minimised over the admissible modes) is a minimum of functions linear in ``k``, so it
is concave: for ``p >= 1`` the budget set is convex and a local maximum is the global one; for
``p < 1`` it is not, and several starts are tried.  The gradient is the analytic
``dP/dk_i = q_i^2 / theta^T M theta`` of :func:`~stiffchain.critical.force_sensitivities`.
Where the lowest eigen-forces coalesce at the optimum (a bimodal optimum, typical of columns
with a held tip) ``P`` has no gradient; the optimiser works on the bound formulation

.. math::  \\max_{k, t} \\; t \\quad \\text{s.t.} \\quad P_j(k) \\ge t \\;(j = 1..m), \\; B(k) = B_0,

which stays meaningful there, and every optimum is checked by perturbation: moving stiffness
from any joint to any other (at the same budget) must not raise the force.  The result says
whether the lowest modes coalesce.

:func:`robust_stiffness` maximises a low quantile of the critical force when the stiffnesses
and lengths vary within tolerances: a sample average approximation over fixed common random
numbers, with the batched critical forces and modes of
:func:`~stiffchain.critical.batch.batch_buckling` and the sample gradients from the same modes.
"""

from __future__ import annotations

import contextlib
import functools
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from typing import ParamSpec, TypeVar

import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from stiffchain.critical.batch import batch_buckling
from stiffchain.critical.modes import buckling, mode_count
from stiffchain.critical.sensitivity import force_sensitivities
from stiffchain.errors import InputError
from stiffchain.model.chain import Chain, as_scalar, as_vector, require_rigid
from stiffchain.results import Outcome, Status
from stiffchain.studies.executors import Executor, run_chunks
from stiffchain.studies.montecarlo import NORMAL_LIMIT, NORMAL_TRUNCATION

__all__ = [
    "COALESCE_GAP",
    "RobustDesign",
    "StiffnessDesign",
    "budget_of",
    "critical_force_gradient",
    "optimize_stiffness",
    "robust_stiffness",
]

FloatArray = NDArray[np.float64]
COALESCE_GAP = 1e-4  # relative gap below which the lowest eigen-forces count as coalesced
FLOOR_SMALL_P = 1e-6  # lowest k / k_uniform when p < 1 (the budget's gradient is infinite at 0)
PERTURBATION = 1e-3  # relative size of the transfers of the optimality check
IMPROVEMENT_LIMIT = 1e-8  # relative rise of the force under a transfer that disproves an optimum
PASSIVE = 1e-12  # k / k_uniform at which a joint is evaluated when the optimiser sets it to zero
BOUND_MODES = 3  # eigen-forces bounded from below in the bound formulation


Params = ParamSpec("Params")
Result = TypeVar("Result")


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """Run the block with one BLAS thread (``threadpoolctl``, when installed).

    The design loops solve many tiny problems (SLSQP's least-squares steps, small eigensolves),
    where a multi-threaded BLAS spends more on waking its threads than on the work: about four
    times the wall time of one thread on this project's two-core machines.
    """
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - the [dask] extra installs it
        yield
        return
    with threadpool_limits(limits=1, user_api="blas"):
        yield


def _single_threaded(function: Callable[Params, Result]) -> Callable[Params, Result]:
    @functools.wraps(function)
    def wrapped(*args: Params.args, **kwargs: Params.kwargs) -> Result:
        with one_blas_thread():
            return function(*args, **kwargs)

    return wrapped


def budget_of(joint_stiffness: ArrayLike, budget_exponent: float, weights: ArrayLike | None = None) -> float:
    """``sum_i c_i k_i^p`` (``weights`` ``c`` default ones).

    >>> budget_of([1.0, 4.0], 0.5)
    3.0
    """
    k = np.asarray(joint_stiffness, dtype=float)
    c = np.ones_like(k) if weights is None else np.asarray(weights, dtype=float)
    return float(np.sum(c * k**budget_exponent))


def critical_force_gradient(chain: Chain) -> tuple[float, FloatArray]:
    """The critical force of the straight ``chain`` and its gradient ``dP/dk : (n,)``.

    The gradient is exact where the critical force is simple (see
    :func:`~stiffchain.critical.force_sensitivities`).

    >>> force, gradient = critical_force_gradient(Chain.uniform(3, base_stiffness=0.0))
    >>> round(force, 12), np.round(gradient, 12).tolist()
    (1.0, [0.5, 0.5, 0.5])
    """
    (s,) = force_sensitivities(chain, modes=1)
    return s.load, s.d_stiffness


@dataclass(frozen=True, eq=False)
class StiffnessDesign(Outcome):
    """The best stiffness allocation for a budget (or the least budget for a force).

    Attributes
    ----------
    chain : Chain
        The optimised chain (the given lengths and tip, the optimal ``joint_stiffness``).
    joint_stiffness : (n,)
        The optimal stiffnesses ``k``.
    critical_force : float
        Its critical force ``P`` (equal to ``target_force`` when one was given).
    budget : float
        ``sum c k^p`` of the design: the given budget, or the least one for ``target_force``.
    budget_exponent : float
        ``p``.
    weights : (n,)
        ``c``.
    target_force : float or None
        The required force, when the budget was minimised.
    uniform_stiffness : float
        The stiffness of every joint of the uniform design of the same budget.
    uniform_force : float
        The critical force of that uniform design.
    gain : float
        ``critical_force / uniform_force`` at the same budget (``>= 1`` at an optimum).
    uniform_budget : float
        The budget a uniform design needs for the same critical force (``budget * gain^p``).
    forces : (m,)
        The lowest eigen-forces of the design, ascending.
    coalesced : int
        How many of them lie within :data:`COALESCE_GAP` of the critical force (1: simple).
    stationarity : float
        For a simple optimum, the largest relative gap between ``dP/dk_i`` and the budget's
        gradient scaled by the multiplier over joints above their bound (0 at a KKT point);
        ``nan`` where the modes coalesce (no gradient).
    improvement : float
        The largest relative rise of ``P`` found by the perturbation check (``<= 0`` at a
        local maximum).
    iterations : int
        Optimiser iterations (all starts).
    starts : int
        Starting designs tried.
    status, message
        ``SUCCESS`` when the optimiser converged and the perturbation check passed;
        ``UNCERTAIN`` otherwise (``message`` says which).
    """

    chain: Chain
    joint_stiffness: FloatArray
    critical_force: float
    budget: float
    budget_exponent: float
    weights: FloatArray
    target_force: float | None
    uniform_stiffness: float
    uniform_force: float
    gain: float
    uniform_budget: float
    forces: FloatArray
    coalesced: int
    stationarity: float
    improvement: float
    iterations: int
    starts: int
    status: Status
    message: str

    def __repr__(self) -> str:
        """One line: the force, the gain, the budget, coalescence, status."""
        return (
            f"StiffnessDesign(n={self.chain.n}, critical_force={self.critical_force:.6g}, "
            f"gain={self.gain:.6g}, budget={self.budget:.6g}, p={self.budget_exponent:g}, "
            f"coalesced={self.coalesced}, status={int(self.status)})"
        )

    def to_dict(self) -> dict[str, object]:
        """Plain data for JSON output."""
        return {
            "joint_stiffness": self.joint_stiffness.tolist(),
            "critical_force": self.critical_force,
            "budget": self.budget,
            "budget_exponent": self.budget_exponent,
            "weights": self.weights.tolist(),
            "target_force": self.target_force,
            "uniform_stiffness": self.uniform_stiffness,
            "uniform_force": self.uniform_force,
            "gain": self.gain,
            "uniform_budget": self.uniform_budget,
            "forces": self.forces.tolist(),
            "coalesced": self.coalesced,
            "stationarity": self.stationarity,
            "improvement": self.improvement,
            "iterations": self.iterations,
            "starts": self.starts,
            "status": int(self.status),
            "message": self.message,
        }


# --- the problem in scaled variables ---------------------------------------------------
#
# x = k / k_u (k_u the uniform design's stiffness), b(x) = sum c x^p / sum c = 1 on the budget,
# f_j(x) = P_j(x) / P_1(ones) the eigen-forces in units of the uniform design's critical force.


@dataclass(frozen=True)
class _Problem:
    chain: Chain  # the lengths and tip; stiffness in units of k_u
    p: float
    c: FloatArray
    floor: FloatArray
    modes: int
    force_unit: float  # critical force of x = ones

    def budget(self, x: FloatArray) -> float:
        return float(np.sum(self.c * x**self.p) / self.c.sum())

    def budget_gradient(self, x: FloatArray) -> FloatArray:
        grad: FloatArray = self.p * self.c * x ** (self.p - 1.0) / self.c.sum()
        return grad

    def on_budget(self, x: FloatArray) -> FloatArray:
        """``x`` scaled onto ``b = 1`` (exact, by homogeneity)."""
        scaled: FloatArray = x * self.budget(x) ** (-1.0 / self.p)
        return scaled

    def eigen(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Forces ``(m,)`` and their gradients ``(m, n)``, in units of ``force_unit``."""
        # a joint at exactly zero may make a mechanism (P = 0): evaluate it as nearly passive
        chain = replace(self.chain, joint_stiffness=np.maximum(x, PASSIVE))
        sens = force_sensitivities(chain, result=buckling(chain, modes=self.modes))
        forces = np.array([s.load for s in sens]) / self.force_unit
        grads = np.array([s.d_stiffness for s in sens]) / self.force_unit
        return forces, grads

    def force(self, x: FloatArray) -> float:
        return float(self.eigen(x)[0][0])


def _check_design_inputs(
    chain: Chain, budget_exponent: float, weights: ArrayLike | None
) -> tuple[float, FloatArray]:
    if not isinstance(chain, Chain):
        raise InputError("chain", chain, "must be a stiffchain.Chain")
    require_rigid(chain, "optimize_stiffness")
    if not chain.is_straight:
        raise InputError(
            "initial_angles", chain.initial_angles.tolist(), "the design is for a straight chain's buckling"
        )
    p = as_scalar("budget_exponent", budget_exponent)
    if not p > 0:
        raise InputError("budget_exponent", budget_exponent, "must be positive (1/2: similar sections)")
    c = (
        np.ones(chain.n)
        if weights is None
        else as_vector("weights", weights, chain.n, positive=True, per="joint")
    )
    return p, np.asarray(c, dtype=float)


def _problem(
    chain: Chain, p: float, c: FloatArray, budget: float, min_stiffness: float
) -> tuple[_Problem, float]:
    k_u = (budget / c.sum()) ** (1.0 / p)
    floor_value = max(min_stiffness / k_u, FLOOR_SMALL_P if p < 1 else 0.0)
    if floor_value >= 1.0:
        raise InputError(
            "min_stiffness", min_stiffness, "leaves no room: it is at least the uniform design's"
        )
    unit = replace(chain, joint_stiffness=np.ones(chain.n))
    m = min(BOUND_MODES, mode_count(chain))
    force_unit = buckling(unit, modes=1).critical_force
    problem = _Problem(unit, p, c, np.full(chain.n, floor_value), m, force_unit)
    return problem, k_u


def _slsqp(problem: _Problem, x0: FloatArray, max_iterations: int) -> tuple[FloatArray, bool, int, str]:
    """The bound formulation from ``x0``: returns ``x`` on the budget, converged, iterations, message."""
    n = x0.size
    cache: dict[bytes, tuple[FloatArray, FloatArray]] = {}

    def eigen(z: FloatArray) -> tuple[FloatArray, FloatArray]:
        key = z[:n].tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = problem.eigen(z[:n])
        return cache[key]

    def bound(z: FloatArray) -> FloatArray:
        result: FloatArray = eigen(z)[0] - z[n]
        return result

    def bound_jac(z: FloatArray) -> FloatArray:
        grads = eigen(z)[1]
        return np.hstack([grads, -np.ones((grads.shape[0], 1))])

    def objective(z: FloatArray) -> float:
        return -float(z[n])

    def objective_grad(z: FloatArray) -> FloatArray:
        g = np.zeros(n + 1)
        g[n] = -1.0
        return g

    upper = (problem.c.sum() / problem.c) ** (1.0 / problem.p)
    bounds = [(float(lo), float(hi)) for lo, hi in zip(problem.floor, upper, strict=True)] + [(None, None)]
    z0 = np.append(x0, 0.999 * problem.force(x0))
    solution = scipy.optimize.minimize(
        objective,
        z0,
        jac=objective_grad,
        method="SLSQP",
        bounds=bounds,
        constraints=[
            {"type": "ineq", "fun": bound, "jac": bound_jac},
            {
                "type": "eq",
                "fun": lambda z: problem.budget(z[:n]) - 1.0,
                "jac": lambda z: np.append(problem.budget_gradient(z[:n]), 0.0),
            },
        ],
        options={"ftol": 1e-14, "maxiter": max_iterations},
    )
    x = problem.on_budget(np.maximum(solution.x[:n], np.maximum(problem.floor, PASSIVE)))
    return x, bool(solution.success), int(solution.nit), str(solution.message)


def _transfers(n: int, rng: np.random.Generator) -> FloatArray:
    """Directions that move stiffness between joints: every pair for short chains, else random."""
    if n == 1:
        return np.zeros((0, 1))
    if n <= 12:
        rows = []
        for i in range(n):
            for j in range(n):
                if i != j:
                    d = np.zeros(n)
                    d[i], d[j] = 1.0, -1.0
                    rows.append(d)
        pairs = np.array(rows)
    else:
        pairs = np.zeros((0, n))
    extra = rng.standard_normal((max(8, 2 * n) if n > 12 else 4, n))
    return np.vstack([pairs, extra])


def _perturbation_check(problem: _Problem, x: FloatArray, force: float) -> float:
    """The largest relative rise of the force over transfers of stiffness at the same budget.

    0 when no transfer is possible (one joint, or every move blocked by a bound).
    """
    best = 0.0 if x.size == 1 else -math.inf
    scale = PERTURBATION * float(np.mean(x))
    for d in _transfers(x.size, np.random.default_rng(0)):
        trial = problem.on_budget(np.maximum(x + scale * d, np.maximum(problem.floor, PASSIVE)))
        if np.array_equal(trial, x) or (trial < problem.floor * (1.0 - 1e-12)).any():
            continue  # no move, or one the bounds forbid (rescaled onto the budget below a floor)
        best = max(best, problem.force(trial) / force - 1.0)
    return best if math.isfinite(best) else 0.0


def _stationarity(problem: _Problem, x: FloatArray, grads: FloatArray) -> float:
    """Relative KKT gap of a simple optimum over the joints above their bound."""
    free = x > problem.floor * (1.0 + 1e-9) + 1e-300
    if not free.any():
        return 0.0
    g, h = grads[0], problem.budget_gradient(x)
    multiplier = float(np.dot(g[free], h[free]) / np.dot(h[free], h[free]))
    gap = np.abs(g - multiplier * h) / np.abs(g).max()
    # a joint held at its bound may have dP/dk below the multiplier's price, not above
    held_ok = ~free & (g <= multiplier * h)
    return float(np.max(np.where(free | ~held_ok, gap, 0.0)))


def _one_start(args: tuple[_Problem, FloatArray, int]) -> tuple[FloatArray, bool, int, str]:
    problem, x0, max_iterations = args
    x, converged, iterations, message = _slsqp(problem, x0, max_iterations)
    # a coalesced optimum may stall the line search: polish from the best transfer found
    for _ in range(3):
        force = problem.force(x)
        rise = _perturbation_check(problem, x, force)
        if rise <= IMPROVEMENT_LIMIT:
            break
        x, converged, more, message = _slsqp(problem, x, max_iterations)
        iterations += more
    return x, converged, iterations, message


@_single_threaded
def optimize_stiffness(
    chain: Chain,
    *,
    budget_exponent: float = 1.0,
    budget: float | None = None,
    target_force: float | None = None,
    weights: ArrayLike | None = None,
    min_stiffness: float = 0.0,
    starts: int | None = None,
    rng: int | np.random.Generator | None = 0,
    max_iterations: int = 200,
    executor: Executor | None = None,
) -> StiffnessDesign:
    """The stiffness allocation with the largest critical force for a budget ``sum c k^p``.

    Parameters
    ----------
    chain
        A straight rigid-link chain: its lengths and tip are kept, its stiffnesses give the
        default budget and one starting design.
    budget_exponent
        ``p > 0``: 1 for a budget on total stiffness, 1/2 for similar cross-sections.
    budget
        ``B = sum c k^p``; default the chain's own.
    target_force
        Minimise the budget that carries this critical force instead (``budget`` then unused).
    weights
        ``c : (n,)``, positive; default ones.
    min_stiffness
        Smallest stiffness allowed at any joint (default 0: a passive joint is allowed where the
        tip condition allows one; for ``p < 1`` at least ``1e-6`` of the uniform design's).
    starts
        Starting designs: the uniform one, the chain's own, then random ones; default 1 for
        ``p >= 1`` (a concave problem) and 4 for ``p < 1``.
    rng
        Seed or ``numpy.random.Generator`` of the random starts.
    max_iterations
        SLSQP iterations per start.
    executor
        Runs the starts (see :mod:`stiffchain.studies.executors`); serial without one.  Workers
        run one BLAS thread, so the optimum may differ from a serial run in the last digits.

    Returns
    -------
    StiffnessDesign

    Examples
    --------
    A free two-link cantilever with unit links and unit total stiffness: the optimum puts 60 %
    of it at the base, and buckles at 0.2 against 0.19098 for equal springs:

    >>> design = optimize_stiffness(Chain.uniform(2, stiffness=0.5, tip="free"))
    >>> np.round(design.joint_stiffness, 6).tolist(), round(design.critical_force, 9)
    ([0.6, 0.4], 0.2)
    """
    p, c = _check_design_inputs(chain, budget_exponent, weights)
    if target_force is not None:
        target = as_scalar("target_force", target_force)
        if not target > 0:
            raise InputError("target_force", target_force, "must be a positive force")
    if budget is None:
        budget_value = budget_of(chain.joint_stiffness, p, c)
    else:
        budget_value = as_scalar("budget", budget)
        if not budget_value > 0:
            raise InputError("budget", budget, "must be positive")
    min_k = as_scalar("min_stiffness", min_stiffness)
    if min_k < 0:
        raise InputError("min_stiffness", min_stiffness, "must be zero or positive")
    if starts is None:
        starts = 1 if p >= 1 else 4
    if isinstance(starts, bool) or not isinstance(starts, int) or starts < 1:
        raise InputError("starts", starts, "must be a whole number >= 1")
    problem, k_u = _problem(chain, p, c, budget_value, min_k)
    generator = np.random.default_rng(rng)
    initial = [np.ones(chain.n)]
    own = chain.joint_stiffness / k_u
    if problem.budget(own) > 0 and not np.allclose(own, 1.0):
        initial.append(problem.on_budget(np.maximum(own, problem.floor + 1e-3)))
    while len(initial) < starts:
        initial.append(problem.on_budget(generator.dirichlet(np.ones(chain.n)) * chain.n + 0.05))
    initial = initial[:starts]
    if chain.n == 1:  # the budget fixes the one stiffness
        runs = [(np.ones(1), True, 0, "one joint: the budget fixes it")]
    else:
        runs = run_chunks(_one_start, [(problem, x0, max_iterations) for x0 in initial], executor)
    values = [problem.force(x) for x, *_ in runs]
    best = int(np.argmax(values))
    x, converged, _, solver_message = runs[best]
    iterations = sum(r[2] for r in runs)
    forces, grads = problem.eigen(x)
    force = float(forces[0])
    coalesced = int(np.count_nonzero(forces <= force * (1.0 + COALESCE_GAP)))
    rise = _perturbation_check(problem, x, force)
    stationarity = _stationarity(problem, x, grads) if coalesced == 1 else math.nan
    gain = force  # in units of the uniform design's force at the same budget
    scale = 1.0
    if target_force is not None:
        scale = target / (force * problem.force_unit * k_u)  # k scales, P with it
    k = x * k_u * scale
    design_budget = budget_value * scale**p
    critical = force * problem.force_unit * k_u * scale
    notes = []
    if rise > IMPROVEMENT_LIMIT:
        notes.append(f"a transfer of stiffness raises the force by {rise:.2g} (relative): not an optimum")
    if not converged and rise > IMPROVEMENT_LIMIT:
        notes.append(f"SLSQP: {solver_message}")
    if gain < 1.0 - 1e-12:
        notes.append(f"the design is below the uniform one (gain {gain:.12g})")
    if coalesced > 1:
        what = (
            f"the lowest {coalesced} eigen-forces coalesce at the optimum (a multimodal optimum: no gradient)"
        )
    else:
        what = "a simple critical force at the optimum"
    scope = "global (concave problem)" if p >= 1 else f"the best local maximum of {starts} starts (p < 1)"
    held = np.flatnonzero(x <= np.maximum(problem.floor, PASSIVE) * (1.0 + 1e-6)) + 1
    if held.size:
        joints = ", ".join(map(str, held))
        what += f"; joint{'s' if held.size > 1 else ''} {joints} at the lower bound"
        what += " (passive)" if not problem.floor.any() else " (min_stiffness, or 1e-6 of uniform for p < 1)"
    status = Status.UNCERTAIN if notes else Status.SUCCESS
    message = "; ".join(notes) if notes else f"optimum checked by perturbation, {scope}; {what}"
    if notes:
        message += f"; {what}"
    optimum = replace(chain, joint_stiffness=k)
    if not problem.floor.any() and (x <= PASSIVE * (1.0 + 1e-9)).any():
        # a joint the optimiser emptied is passive: report 0, not the evaluation floor
        with contextlib.suppress(InputError):
            optimum = replace(chain, joint_stiffness=np.where(x <= PASSIVE * (1.0 + 1e-9), 0.0, k))
            critical = buckling(optimum, modes=1).critical_force
            design_budget = budget_of(optimum.joint_stiffness, p, c)
    return StiffnessDesign(
        chain=optimum,
        joint_stiffness=np.asarray(optimum.joint_stiffness),
        critical_force=float(critical),
        budget=float(design_budget),
        budget_exponent=p,
        weights=c,
        target_force=None if target_force is None else target,
        uniform_stiffness=float(k_u * scale),
        uniform_force=float(problem.force_unit * k_u * scale),
        gain=float(gain),
        uniform_budget=float(design_budget * gain**p),
        forces=forces * problem.force_unit * k_u * scale,
        coalesced=coalesced,
        stationarity=stationarity,
        improvement=float(rise),
        iterations=iterations,
        starts=len(initial),
        status=status,
        message=message,
    )


# --- the robust variant ------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class RobustDesign(Outcome):
    """The stiffness allocation that maximises a low quantile of the critical force.

    Attributes
    ----------
    chain : Chain
        The robust design (the given lengths and tip).
    joint_stiffness : (n,)
    probability : float
        The quantile maximised (e.g. 0.05).
    quantile_force : float
        That quantile of the critical force of the design over the fixed samples.
    nominal_force : float
        The design's critical force at nominal values.
    uniform_quantile : float
        The same quantile of the uniform design of the same budget (same samples).
    deterministic_quantile : float
        The same quantile of the deterministic optimum (:func:`optimize_stiffness`).
    gain : float
        ``quantile_force / uniform_quantile``.
    budget, budget_exponent : float
    samples : int
        Common random numbers drawn (per parameter and joint).
    iterations : int
    status, message
    """

    chain: Chain
    joint_stiffness: FloatArray
    probability: float
    quantile_force: float
    nominal_force: float
    uniform_quantile: float
    deterministic_quantile: float
    gain: float
    budget: float
    budget_exponent: float
    samples: int
    iterations: int
    status: Status
    message: str

    def __repr__(self) -> str:
        """One line: the quantile, its gain over the uniform design, the status."""
        return (
            f"RobustDesign(n={self.chain.n}, quantile {self.probability:g}: {self.quantile_force:.6g}, "
            f"gain={self.gain:.6g}, nominal={self.nominal_force:.6g}, status={int(self.status)})"
        )

    def to_dict(self) -> dict[str, object]:
        """Plain data for JSON output."""
        return {
            "joint_stiffness": self.joint_stiffness.tolist(),
            "probability": self.probability,
            "quantile_force": self.quantile_force,
            "nominal_force": self.nominal_force,
            "uniform_quantile": self.uniform_quantile,
            "deterministic_quantile": self.deterministic_quantile,
            "gain": self.gain,
            "budget": self.budget,
            "budget_exponent": self.budget_exponent,
            "samples": self.samples,
            "iterations": self.iterations,
            "status": int(self.status),
            "message": self.message,
        }


@dataclass(frozen=True)
class _Samples:
    """Common random numbers: relative factors of every stiffness and length, ``(S, n)``."""

    stiffness: FloatArray
    lengths: FloatArray
    tip: str
    window: int  # order statistics averaged on each side of the quantile's

    def quantile_and_gradient(self, k: FloatArray, probability: float) -> tuple[float, FloatArray, float]:
        """Smoothed quantile (mean of the order statistics around it), its gradient, raw quantile."""
        ks = k[None, :] * self.stiffness
        result = batch_buckling(self.lengths, ks, tip=self.tip, modes=1, vectors=True)
        forces = result.forces[:, 0]
        assert result.joint_angles is not None
        q = result.joint_angles[:, 0, :]
        theta = np.cumsum(q, axis=1)
        norm = np.sum(self.lengths * theta**2, axis=1)
        grads = q**2 / norm[:, None] * self.stiffness  # dP_s/dk through k_s = k * factor
        forces = np.where(np.isfinite(forces), forces, 0.0)
        order = np.argsort(forces, kind="stable")
        rank = _rank(forces.size, probability)
        window = order[max(0, rank - self.window) : rank + self.window + 1]
        return float(forces[window].mean()), grads[window].mean(axis=0), float(forces[order[rank]])


def _rank(samples: int, probability: float) -> int:
    """0-based order statistic of the empirical ``probability`` quantile (the lower one)."""
    return min(samples - 1, max(0, math.ceil(probability * samples) - 1))


def _draw(rng: np.random.Generator, samples: int, n: int, tolerance: float, distribution: str) -> FloatArray:
    """Factors ``1 + tol e`` as in :mod:`stiffchain.studies.montecarlo` (normal scores cut at 5 sd)."""
    if distribution == "normal":
        z = np.clip(rng.standard_normal((samples, n)), -NORMAL_TRUNCATION, NORMAL_TRUNCATION)
    else:
        z = rng.uniform(-1.0, 1.0, (samples, n))
    factors: FloatArray = 1.0 + tolerance * z
    return factors


@_single_threaded
def robust_stiffness(
    chain: Chain,
    *,
    stiffness_tolerance: float,
    length_tolerance: float = 0.0,
    probability: float = 0.05,
    budget_exponent: float = 1.0,
    budget: float | None = None,
    weights: ArrayLike | None = None,
    distribution: str = "normal",
    samples: int = 2000,
    rng: int | np.random.Generator | None = 0,
    max_iterations: int = 100,
) -> RobustDesign:
    """The allocation that maximises the ``probability`` quantile of the critical force under tolerances.

    Every joint stiffness and link length is multiplied by ``1 + tol * Z`` with ``Z`` standard
    normal cut at 5 standard deviations (``tol`` the relative standard deviation, below 0.2) or
    uniform on ``[-1, 1]`` (``tol`` the relative half-width, below 1), independent per joint and
    link, as in :func:`~stiffchain.studies.montecarlo.monte_carlo`.  The samples
    are drawn once (common random numbers), so the objective is a deterministic function of the
    design; it is the mean of the ``2 w + 1`` order statistics around the quantile's
    (``w = samples // 200``), whose gradient is the mean of those samples' analytic gradients.
    The result reports the raw empirical quantile.

    Examples
    --------
    >>> robust = robust_stiffness(Chain.uniform(3, tip="free"), stiffness_tolerance=0.1, samples=400)
    >>> bool(robust.gain > 1.0), bool(robust.quantile_force >= robust.deterministic_quantile)
    (True, True)
    """
    p, c = _check_design_inputs(chain, budget_exponent, weights)
    if distribution not in ("normal", "uniform"):
        raise InputError("distribution", distribution, "must be normal or uniform")
    limit = NORMAL_LIMIT if distribution == "normal" else 1.0
    for name, value in (("stiffness_tolerance", stiffness_tolerance), ("length_tolerance", length_tolerance)):
        number = as_scalar(name, value)
        if not 0.0 <= number < limit:
            raise InputError(
                name,
                value,
                f"must be a relative tolerance in [0, {limit:g}) ({distribution})",
            )
    prob = as_scalar("probability", probability)
    if not 0.0 < prob < 0.5:
        raise InputError("probability", probability, "must be a low quantile in (0, 0.5)")
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 10:
        raise InputError("samples", samples, "must be a whole number >= 10")
    budget_value = budget_of(chain.joint_stiffness, p, c) if budget is None else as_scalar("budget", budget)
    if not budget_value > 0:
        raise InputError("budget", budget, "must be positive")
    generator = np.random.default_rng(rng)
    crn = _Samples(
        _draw(generator, samples, chain.n, float(stiffness_tolerance), distribution),
        chain.link_lengths[None, :]
        * _draw(generator, samples, chain.n, float(length_tolerance), distribution),
        chain.tip,
        max(1, samples // 200),
    )
    problem, k_u = _problem(chain, p, c, budget_value, 0.0)
    deterministic = optimize_stiffness(chain, budget_exponent=p, budget=budget_value, weights=c)
    x_det = deterministic.joint_stiffness / k_u
    n = chain.n

    def smooth(x: FloatArray) -> tuple[float, FloatArray]:
        value, grad, _ = crn.quantile_and_gradient(np.maximum(x, PASSIVE), prob)
        return value, grad

    def objective(x: FloatArray) -> tuple[float, FloatArray]:
        value, grad = smooth(x)
        return -value, -grad

    upper = (c.sum() / c) ** (1.0 / p)
    floor = np.maximum(problem.floor, 1e-6)
    best_x, best_value, iterations, best_converged = x_det, -math.inf, 0, True
    for x0 in (x_det, np.ones(n)):
        solution = scipy.optimize.minimize(
            objective,
            np.maximum(x0, floor),
            jac=True,
            method="SLSQP",
            bounds=list(zip(floor, upper, strict=True)),
            constraints=[
                {
                    "type": "eq",
                    "fun": lambda x: problem.budget(x) - 1.0,
                    "jac": problem.budget_gradient,
                }
            ],
            options={"ftol": 1e-12, "maxiter": max_iterations},
        )
        iterations += int(solution.nit)
        x = problem.on_budget(np.clip(solution.x, floor, None))
        value = crn.quantile_and_gradient(x, prob)[2]
        if value > best_value:
            best_x, best_value, best_converged = x, value, bool(solution.success)
    det_quantile = crn.quantile_and_gradient(x_det, prob)[2]
    if det_quantile >= best_value:  # never report a robust design worse than the deterministic one
        best_x, best_value, best_converged = x_det, det_quantile, True
    uniform_quantile = crn.quantile_and_gradient(np.ones(n), prob)[2]
    k = best_x * k_u
    robust = replace(chain, joint_stiffness=k)
    nominal = buckling(robust, modes=1).critical_force
    bad_rows = int(np.count_nonzero(batch_buckling(crn.lengths, k * crn.stiffness, tip=chain.tip).row_status))
    notes = (
        [] if deterministic.success else [f"the deterministic optimum is uncertain: {deterministic.message}"]
    )
    if not best_converged:
        notes.append("SLSQP did not converge on the sampled quantile")
    if bad_rows:
        notes.append(f"{bad_rows} of {samples} samples unresolved (counted as force 0)")
    message = (
        "; ".join(notes)
        if notes
        else (
            "best of two SLSQP starts (deterministic optimum, uniform) on the smoothed quantile of fixed "
            "samples; a local answer of a sampled problem"
        )
    )
    return RobustDesign(
        chain=robust,
        joint_stiffness=np.asarray(robust.joint_stiffness),
        probability=prob,
        quantile_force=best_value * k_u,
        nominal_force=float(nominal),
        uniform_quantile=uniform_quantile * k_u,
        deterministic_quantile=det_quantile * k_u,
        gain=best_value / uniform_quantile,
        budget=budget_value,
        budget_exponent=p,
        samples=samples,
        iterations=iterations,
        status=Status.UNCERTAIN if notes else Status.SUCCESS,
        message=message,
    )
