"""The critical load factor of a straight chain under loads along its axis (tip load and gravity).

A straight chain along the base's x axis, loaded by a dead tip force along the axis and by
gravity along the axis on its link, joint and tip masses, carries in link ``j`` the
compression ``lam N_j`` at load factor ``lam``, ``N_j = -W_j[0]`` with ``W_j`` the link load
of :meth:`~stiffchain.mechanics.loading.LoadCase.link_loads` (``N_j < 0``: tension).  Its
second variation in absolute angles ``theta`` is

.. math::  \\delta^2 V = x^T (K_\\theta - \\lambda G) x, \\qquad
           K_\\theta = D^T K D, \\quad G = \\mathrm{diag}(\\ell_j N_j),

on the tip condition's lateral rows: none (free), ``sum_j l_j x_j = 0`` (roller on the axis,
pinned), and also ``x_n = 0`` (clamped); the pin's axial row vanishes on the straight chain.
The critical load factor is the smallest positive ``lam`` at which the restricted
``K_theta - lam G`` becomes singular.

The eigenproblem is solved in the flexibility form of :mod:`stiffchain.linalg.flexibility`,
with ``diag(L) P`` replaced by ``G``: joint angles ``q = R z`` meeting the lateral rows and
``H = R^T C^T G C R`` with eigenvalues ``mu = 1 / lam``.  ``G`` may be indefinite (links in
tension), so ``H`` is too; its largest positive eigenvalues are wanted.  A product with
``H`` is two cumulative sums: O(n) per product, no dense ``n x n`` matrix above
``DENSE_LIMIT`` reduced coordinates.

Axial (prismatic) springs ``a_j`` shorten the loaded links before they buckle: at load
factor ``lam`` link ``j`` is ``l_j = L_j - c_j / a_j`` long (``c_j`` its compression) and
eliminating the extension leaves the same second variation with ``G = diag(c_j l_j)`` and
the lateral rows written with ``l_j``.  The critical factor then solves the scalar equation
``mu_1(lam) = 1``, for a roller or free tip the fixed point ``lam = lam_cr(l(lam))``
(:func:`critical_load_factor` iterates it, then refines by secant steps and checks the
bracket).  A pinned or clamped tip with axial springs holds the chain's length, so the pin
carries the axial reaction ``R(lam)`` that keeps ``sum_j l_j`` at the held point: a dead tip
force there goes into the support and compresses no link.  A rigid chain held at both ends is
statically indeterminate along its axis (its reaction depends on the links' axial compliance, any
self-stress is an equilibrium): it is refused, naming ``axial_stiffness``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from stiffchain.errors import InputError
from stiffchain.linalg.flexibility import suffix_sums
from stiffchain.linalg.lanczos import inner, largest_eigenpairs, no_convergence_error
from stiffchain.model.chain import Chain
from stiffchain.results import Outcome, Status

__all__ = [
    "DENSE_LIMIT",
    "RESIDUAL_LIMIT",
    "LoadFactorMode",
    "LoadFactorResult",
    "axial_compression",
    "critical_load_factor",
]

FloatArray = NDArray[np.float64]


class LoadCase(Protocol):
    """What is read of a :class:`stiffchain.mechanics.loading.LoadCase` (a sibling layer: not imported)."""

    @property
    def tip(self) -> str: ...
    @property
    def force(self) -> FloatArray: ...
    @property
    def gravity(self) -> FloatArray: ...
    @property
    def moment(self) -> float: ...
    @property
    def point(self) -> FloatArray | None: ...
    @property
    def roller_angle(self) -> float: ...
    @property
    def tip_angle(self) -> float | None: ...
    def link_loads(self, n: int) -> FloatArray: ...
    def held_point(self, chain: Chain) -> FloatArray: ...
    def held_angle(self, chain: Chain) -> float: ...


RESIDUAL_LIMIT = 1e-8  # relative error bound of a load factor above which it is UNCERTAIN
DENSE_LIMIT = 200  # up to this many reduced coordinates H is formed densely (all modes at once)
STRAIGHT_TOLERANCE = 1e-12  # relative size of a transverse load, roller tilt or point offset taken as zero
FIXED_POINT_STEPS = 60  # fixed-point and secant steps of the axial-spring load factor
FIXED_POINT_TOLERANCE = 1e-14  # relative change of the load factor that ends them
CHECK_POINTS = 6  # load factors below the root at which mode 1 is checked to be still stable
SCAN_POINTS = 32  # load factors scanned when the fixed point does not converge
BRACKET = 1e-8  # relative half-width of the bracket that confirms a root
BASIS_MAX = 200  # Lanczos vectors at most (links in tension widen the spectrum below the wanted end)
BASIS_MEMORY = 20_000_000  # numbers the Lanczos basis may hold (160 MB)
NORM_STEPS = 8  # power steps that estimate ||H|| for a long chain
POSITIVE = 1e3 * np.finfo(float).eps  # an eigenvalue below this times the largest |mu| counts as zero


@dataclass(frozen=True, eq=False)
class LoadFactorMode(Outcome):
    """One critical load factor of a straight chain and its buckling mode.

    Attributes
    ----------
    load_factor : float
        ``lam``: the factor on all the case's loads at which the mode appears; ``inf``
        when the loads never buckle the chain into it (no positive eigenvalue).
    link_angles : (n,)
        Mode in absolute link angles ``theta``, unit Euclidean norm, first clearly non-zero
        entry positive (``nan`` where ``load_factor`` is not finite).
    joint_angles : (n,)
        The same mode in relative joint angles ``q``, unit Euclidean norm, same sign.
    residual : float
        Bound on the relative error of ``load_factor``: ``||H z - mu z|| / (|mu| ||z||)`` of
        the flexibility operator at the critical lengths, at least the rounding floor.
    iterations : int
        Eigen-solves the load factor took (1 for an axially rigid chain).
    lengths : (n,)
        Link lengths at the critical load factor (the given lengths when rigid).
    status, message
        ``SUCCESS`` when resolved; ``UNCERTAIN`` when the residual is above
        ``RESIDUAL_LIMIT`` or the axial-spring root could not be confirmed (``message`` says).
    """

    load_factor: float
    link_angles: FloatArray
    joint_angles: FloatArray
    residual: float
    iterations: int
    lengths: FloatArray
    status: Status = Status.SUCCESS
    message: str = "resolved"

    def __repr__(self) -> str:
        """One line: load factor, residual, status."""
        return (
            f"LoadFactorMode(load_factor={self.load_factor:.10g}, residual={self.residual:.2g}, "
            f"iterations={self.iterations}, status={int(self.status)})"
        )

    def to_dict(self, *, per_joint: bool = True) -> dict[str, object]:
        """Plain data for JSON (``per_joint=False`` leaves out the mode's angles)."""
        out: dict[str, object] = {
            "load_factor": self.load_factor,
            "residual": self.residual,
            "iterations": self.iterations,
            "status": int(self.status),
            "message": self.message,
        }
        if per_joint:
            out["link_angles"] = self.link_angles.tolist()
            out["joint_angles"] = self.joint_angles.tolist()
        return out


@dataclass(frozen=True, eq=False)
class LoadFactorResult(Outcome):
    """Critical load factors of a straight chain under one load case, lowest first.

    ``compression`` is the compression each link really carries at ``lam = 1`` (negative:
    tension): ``N_j`` of the dead loads (:func:`axial_compression`) plus, for a pinned or
    clamped tip, the held tip's axial reaction at ``lam = 1`` (the support takes a tip force
    applied there).  With a held tip the reaction is not proportional to ``lam`` when the tip
    is held short of (or beyond) the chain's length; ``modes[i].lengths`` are at the critical
    factor.
    """

    chain: Chain
    case: LoadCase
    modes: tuple[LoadFactorMode, ...]
    compression: FloatArray
    total_modes: int
    solver: str
    status: Status = Status.SUCCESS
    message: str = "converged"
    operator_products: int = field(default=0)

    def __repr__(self) -> str:
        """One line: size, critical load factor, status."""
        return (
            f"LoadFactorResult(n={self.chain.n}, tip={self.case.tip!r}, modes={len(self.modes)} of "
            f"{self.total_modes}, critical_load_factor={self.critical_load_factor:.10g}, "
            f"status={int(self.status)}, message={self.message[:80]!r})"
        )

    @property
    def critical_load_factor(self) -> float:
        """The smallest positive load factor at which the straight chain loses stability."""
        return self.modes[0].load_factor

    @property
    def load_factors(self) -> FloatArray:
        """Load factors ``(modes,)`` in ascending order (``inf`` for modes the loads never reach)."""
        return np.array([m.load_factor for m in self.modes])

    @property
    def max_residual(self) -> float:
        """Largest relative residual over the modes."""
        return float(np.max([m.residual for m in self.modes]))

    def to_dict(self, *, per_joint: bool = True) -> dict[str, object]:
        """Plain data for the CLI's JSON (non-finite numbers are written ``null`` by the CLI)."""
        out: dict[str, object] = {
            "critical_load_factor": self.critical_load_factor,
            "load_factors": self.load_factors.tolist(),
            "solver": self.solver,
            "total_modes": self.total_modes,
            "max_residual": self.max_residual,
            "status": int(self.status),
            "message": self.message,
            "modes": [m.to_dict(per_joint=per_joint) for m in self.modes],
        }
        if per_joint:
            out["compression"] = self.compression.tolist()
        return out


# --- the front door --------------------------------------------------------------------


def critical_load_factor(chain: Chain, case: LoadCase, *, modes: int = 1) -> LoadFactorResult:
    """The lowest critical load factors of the straight ``chain`` under the axial loads of ``case``.

    Parameters
    ----------
    chain
        A straight chain (all ``initial_angles`` zero), possibly with axial springs.
    case
        Dead loads along the chain's axis: a tip force ``(fx, 0)`` and/or gravity ``(gx, 0)``
        on the link, joint and tip masses; no moment.  Its tip condition (free, roller on the
        axis, pinned or clamped at a point on the axis, clamped with ``tip_angle = 0``) is the
        one used, not ``chain.tip``.  A pinned or clamped tip needs axial springs
        (``chain.axial_stiffness``): with rigid links the axial reaction of the held tip is
        statically indeterminate, and so is the load factor.
    modes
        How many of the lowest load factors (and modes) to return.

    Returns
    -------
    LoadFactorResult
        With ``critical_load_factor`` the smallest positive ``lam`` (``inf`` if the loads
        never buckle the chain).

    Examples
    --------
    A tip load alone: ``lam_cr = P_cr / P`` (the three-link chain with a pinned base
    buckles at ``P_cr = k / L = 1``):

    >>> from stiffchain.mechanics.loading import LoadCase
    >>> chain = Chain.uniform(3, stiffness=1.0, base_stiffness=0.0)
    >>> case = LoadCase("roller", force=(-0.25, 0.0), point=(3.0, 0.0))
    >>> round(critical_load_factor(chain, case).critical_load_factor, 12)
    4.0
    """
    if not isinstance(chain, Chain):
        raise InputError("chain", chain, "must be a stiffchain.Chain")
    dead = axial_compression(chain, case)
    if case.tip in ("pinned", "clamped") and chain.axially_rigid:
        raise InputError(
            "axial_stiffness",
            "inf (rigid links)",
            "a rigid chain held at both ends is statically indeterminate along its axis: give axial "
            "springs (axial_stiffness), or a roller tip for a load the tip itself carries",
        )
    rows = _lateral_rows(case.tip)
    total = chain.n - rows
    if isinstance(modes, bool) or not isinstance(modes, (int, np.integer)) or not 1 <= modes <= total:
        raise InputError("modes", modes, f"must be a whole number from 1 to {total} for this chain and tip")
    _check_not_a_mechanism(chain, rows)
    problem = _Problem(chain, case.tip, dead, _held_force(case), _held_length(chain, case))
    found = [problem.mode(i) for i in range(int(modes))] if problem.axial else problem.rigid(int(modes))
    unresolved = [i + 1 for i, m in enumerate(found) if not m.success]
    status, message = Status.SUCCESS, "converged"
    if unresolved:
        status = Status.UNCERTAIN
        message = "; ".join(f"mode {i}: {found[i - 1].message}" for i in unresolved)
    return LoadFactorResult(
        chain=chain,
        case=case,
        modes=tuple(found),
        compression=problem.loads_at(1.0)[0],
        total_modes=total,
        solver=problem.solver,
        status=status,
        message=message,
        operator_products=problem.products,
    )


def axial_compression(chain: Chain, case: LoadCase) -> FloatArray:
    """``N_j = -W_j[0]``: the compression of each link at load factor 1, after checking the case.

    Raises :class:`~stiffchain.errors.InputError` naming the argument when the chain is not
    straight or the case is not an axial load on it (a moment, a transverse force or
    gravity, a tilted roller, a held point off the axis, a clamp at an angle).
    """
    if not np.all(chain.initial_angles == 0.0):
        raise InputError(
            "initial_angles",
            chain.initial_angles.tolist() if chain.n <= 8 else "[...]",
            "the critical load factor from the linearised problem needs a straight chain",
        )
    base = float(getattr(chain, "base_angle", 0.0))
    if base != 0.0:
        raise InputError("base_angle", base, "the straight chain must lie along the base's x axis")
    loads = np.asarray(case.link_loads(chain.n), dtype=float)
    force = np.asarray(case.force, dtype=float)
    gravity = np.asarray(case.gravity, dtype=float)
    length = chain.total_length
    scale = max(float(np.abs(loads).max()), np.finfo(float).tiny)
    if float(case.moment) != 0.0:
        raise InputError(
            "moment", float(case.moment), "a tip moment bends the straight chain: not an axial load"
        )
    if abs(force[1]) > STRAIGHT_TOLERANCE * max(abs(force[0]), scale):
        raise InputError(
            "force", force.tolist(), "must lie along the chain's axis (fy = 0) for a straight chain"
        )
    if abs(gravity[1]) > STRAIGHT_TOLERANCE * max(abs(gravity[0]), np.finfo(float).tiny):
        raise InputError(
            "gravity", gravity.tolist(), "must lie along the chain's axis (gy = 0) for a straight chain"
        )
    tip = case.tip
    point = np.asarray(case.held_point(chain), dtype=float)  # default: the unloaded tip
    if tip == "roller" and abs(np.sin(float(case.roller_angle))) > STRAIGHT_TOLERANCE:
        raise InputError(
            "roller_angle", float(case.roller_angle), "the roller must run along the chain's axis (angle 0)"
        )
    if tip in ("roller", "pinned", "clamped") and abs(point[1]) > STRAIGHT_TOLERANCE * length:
        raise InputError("point", point.tolist(), "must lie on the chain's axis (y = 0) for a straight chain")
    if tip == "clamped" and abs(case.held_angle(chain)) > STRAIGHT_TOLERANCE:
        raise InputError("tip_angle", case.held_angle(chain), "a straight chain is clamped at angle 0")
    out: FloatArray = -loads[:, 0].copy()
    out.setflags(write=False)
    return out


# --- the structured eigen-solve ----------------------------------------------------------


def _lateral_rows(tip: str) -> int:
    return {"free": 0, "roller": 1, "pinned": 1, "clamped": 2}[tip]


def _row_vectors(tip: str, lengths: FloatArray) -> FloatArray:
    """The lateral rows ``(m, n)`` in joint angles ``q``: ``S0(l)`` (tip y) and ``1`` (theta_n)."""
    rows = [suffix_sums(lengths)] if tip != "free" else []
    if tip == "clamped":
        rows.append(np.ones_like(lengths))
    return np.array(rows).reshape(len(rows), lengths.size)


def _check_not_a_mechanism(chain: Chain, rows: int) -> None:
    passive = np.flatnonzero(chain.joint_stiffness == 0)
    if passive.size == 0:
        return
    b = _row_vectors({0: "free", 1: "roller", 2: "clamped"}[rows], chain.link_lengths)
    if passive.size > rows or np.linalg.matrix_rank(b[:, passive]) < passive.size:
        raise InputError(
            "joint_stiffness",
            chain.joint_stiffness.tolist() if chain.n <= 8 else "[...]",
            f"joints {', '.join(str(p + 1) for p in passive)} are passive: with this tip the chain "
            "is a mechanism",
        )


@dataclass(frozen=True, eq=False)
class _Flexibility:
    """``H = R^T C^T diag(w) C R`` on reduced coordinates ``z`` (``q = R z`` meets the rows).

    ``q_A = S (I - Q Q^T) z`` on the elastic joints (``S = K_A^{-1/2}``), the passive joints
    from the rows, ``q_P = T q_A``; ``Q`` spans the rows left after the passive ones are solved.
    """

    weights: FloatArray
    active: NDArray[np.intp]
    passive: NDArray[np.intp]
    scale: FloatArray
    solve_passive: FloatArray  # T (p, |A|)
    basis: FloatArray  # Q (|A|, r)

    @property
    def dim(self) -> int:
        return int(self.active.size)

    def _project(self, z: FloatArray) -> FloatArray:
        q = self.basis
        return z - q @ (q.T @ z) if q.shape[1] else z

    def _col(self, v: FloatArray, z: FloatArray) -> FloatArray:
        return v if z.ndim == 1 else v[:, None]

    def to_joint_angles(self, z: FloatArray) -> FloatArray:
        qa = self._project(z) * self._col(self.scale, z)
        out = np.empty((self.weights.size, *z.shape[1:]))
        out[self.active] = qa
        if self.passive.size:
            out[self.passive] = self.solve_passive @ qa
        return out

    def transposed(self, y: FloatArray) -> FloatArray:
        ya = y[self.active]
        if self.passive.size:
            ya = ya + self.solve_passive.T @ y[self.passive]
        return self._project(ya * self._col(self.scale, y))

    def matvec(self, z: FloatArray) -> FloatArray:
        work = np.cumsum(self.to_joint_angles(z), axis=0)  # theta = C q
        work *= self._col(self.weights, work)
        return self.transposed(suffix_sums(work))  # R^T C^T G theta


def _flexibility(k: FloatArray, weights: FloatArray, rows: FloatArray) -> _Flexibility:
    passive = np.flatnonzero(k == 0)
    active = np.flatnonzero(k != 0)
    scale = 1.0 / np.sqrt(k[active])
    b_active, b_passive = rows[:, active], rows[:, passive]
    if passive.size:
        # B_A q_A + B_P q_P = 0: q_P = -B_P^+ B_A q_A, and what the passive joints cannot meet
        # stays a constraint on q_A (the rows orthogonal to range(B_P))
        u, _, _ = np.linalg.svd(b_passive, full_matrices=True)
        solve = np.asarray(-np.linalg.lstsq(b_passive, b_active, rcond=None)[0], dtype=float)
        left = u[:, passive.size :].T @ b_active
    else:
        solve = np.zeros((0, active.size))
        left = b_active
    if left.shape[0]:
        basis, _ = np.linalg.qr((left * scale).T)
    else:
        basis = np.zeros((active.size, 0))
    return _Flexibility(weights, active, passive, scale, solve, basis)


@dataclass(frozen=True, eq=False)
class _Eigen:
    values: FloatArray  # mu, descending
    joint_angles: FloatArray  # (n, modes)
    residuals: FloatArray
    products: int
    solver: str
    scale: float  # about ||H||: what an eigenvalue is compared with to count as zero


def _norm_estimate(op: _Flexibility, steps: int = NORM_STEPS) -> float:
    """About ``||H||`` from below: power steps on the semidefinite ``R^T C^T |G| C R`` (``>= ||H||``)."""
    absolute = _Flexibility(np.abs(op.weights), op.active, op.passive, op.scale, op.solve_passive, op.basis)
    v = np.random.default_rng(0).standard_normal(op.dim)
    estimate = 0.0
    for _ in range(steps):
        v /= np.sqrt(inner(v, v))
        w = absolute.matvec(v)
        estimate = inner(v, w)
        v = w
    return estimate


def _basis_limit(dim: int, modes: int) -> int:
    """Lanczos vectors kept: more than the buckling default (a wide negative spectrum slows it), within
    ``BASIS_MEMORY`` numbers."""
    return int(min(dim, max(4 * modes + 20, min(BASIS_MAX, BASIS_MEMORY // dim))))


def _largest(op: _Flexibility, modes: int) -> _Eigen:
    """The ``modes`` largest eigenvalues of ``H`` with their modes in ``q`` and error bounds."""
    dim = op.dim
    if dim <= DENSE_LIMIT or modes > dim // 2:
        h = op.matvec(np.eye(dim))
        h = 0.5 * (h + h.T)
        values, vectors = np.linalg.eigh(h)
        spread = float(np.max(np.abs(values))) if dim else 0.0
        order = np.argsort(values)[::-1][:modes]
        values, vectors = values[order], vectors[:, order]
        scale = np.maximum(np.abs(values), np.finfo(float).tiny)
        residuals = np.linalg.norm(h @ vectors - vectors * values, axis=0) / scale
        products, solver = dim, "dense symmetric flexibility"
    else:
        try:
            found = largest_eigenpairs(op.matvec, dim, modes, max_basis=_basis_limit(dim, modes))
        except no_convergence_error():  # links in tension far beyond the compressed ones: say so
            nan = np.full(modes, np.nan)
            return _Eigen(
                nan,
                np.full((op.weights.size, modes), np.nan),
                np.full(modes, np.inf),
                0,
                "arpack (not converged)",
                np.nan,
            )
        values, vectors, residuals = found.values, found.vectors, found.residuals
        products, solver = found.matvecs + NORM_STEPS, f"{found.method} on the loaded flexibility operator"
        spread = max(_norm_estimate(op), float(np.max(np.abs(values))))
    with np.errstate(divide="ignore", invalid="ignore"):
        floor = np.finfo(float).eps * spread / np.abs(values)
    return _Eigen(values, op.to_joint_angles(vectors), np.maximum(residuals, floor), products, solver, spread)


def _unit_mode(q: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``(theta, q)`` of one mode, each of unit norm, the sign fixed by the first clear entry of ``q``."""
    norm = np.sqrt(inner(q, q))
    if not norm > 0:
        nan = np.full(q.size, np.nan)
        return nan, nan
    q = q / norm
    first = int(np.argmax(np.abs(q) > 1e-8 * np.max(np.abs(q))))
    q = q if q[first] > 0 else -q
    theta = np.cumsum(q)
    return theta / np.sqrt(inner(theta, theta)), q


def _held_length(chain: Chain, case: LoadCase) -> float | None:
    """The tip's held x for a pinned or clamped chain with axial springs, else ``None``."""
    if case.tip in ("pinned", "clamped") and not chain.axially_rigid:
        return float(np.asarray(case.held_point(chain), dtype=float)[0])
    return None


def _held_force(case: LoadCase) -> float:
    """The compression a dead tip force adds to every link, ``-fx`` (what a held tip's support takes)."""
    return -float(np.asarray(case.force, dtype=float)[0])


class _Problem:
    """One straight chain under one axial load pattern: eigen-solves at any load factor.

    The links' compression at load factor ``lam`` is ``lam * rate + prestress``: ``rate = N``
    and no prestress for a free or roller tip; for a held tip with axial springs ``rate`` is
    ``N`` less its ``1/a``-weighted mean (the reaction growing with the loads; the tip force,
    the same in every link, drops out exactly) and ``prestress`` the compression that holding
    the tip short of the chain's length puts in (zero within rounding of that length).
    """

    def __init__(
        self, chain: Chain, tip: str, compression: FloatArray, tip_force: float, held: float | None
    ) -> None:
        self.chain, self.tip, self.held = chain, tip, held
        self.flexibility = 1.0 / chain.axial_stiffness  # 0 where rigid
        self.axial = not chain.axially_rigid
        self.rate, self.prestress = compression, 0.0
        if held is not None:
            f = self.flexibility
            weight = compression - tip_force  # the gravity share; exactly 0 without gravity
            self.rate = weight - inner(weight, f) / f.sum()
            shortening = float(chain.link_lengths.sum()) - held
            if abs(shortening) > STRAIGHT_TOLERANCE * chain.total_length:
                self.prestress = shortening / float(f.sum())
        self.products = 0
        self.steps = 0
        self.solver = ""

    # compression and lengths at load factor lam ------------------------------------------

    def loads_at(self, lam: float) -> tuple[FloatArray, FloatArray]:
        """``(c, l)``: the links' compressions and lengths at load factor ``lam``."""
        c = lam * self.rate + self.prestress
        return c, self.chain.link_lengths - c * self.flexibility

    def collapse(self) -> float:
        """The smallest load factor at which a link's length reaches zero (``inf`` if none)."""
        l0 = self.loads_at(0.0)[1]
        slope = self.loads_at(1.0)[1] - l0
        with np.errstate(divide="ignore", invalid="ignore"):
            at = np.where(slope < 0, -l0 / slope, np.inf)
        return float(at.min())

    def solve(self, weights: FloatArray, lengths: FloatArray, modes: int) -> _Eigen:
        op = _flexibility(self.chain.joint_stiffness, weights, _row_vectors(self.tip, lengths))
        found = _largest(op, modes)
        self.products += found.products
        self.solver = found.solver
        return found

    def mu(self, lam: float, i: int) -> tuple[float, _Eigen, FloatArray]:
        """The ``i``-th largest eigenvalue of ``H`` at load factor ``lam`` (1 at a critical factor)."""
        self.steps += 1
        c, lengths = self.loads_at(lam)
        found = self.solve(c * lengths, lengths, i + 1)
        return float(found.values[i]), found, lengths

    # the two cases -------------------------------------------------------------------------

    def rigid(self, modes: int) -> list[LoadFactorMode]:
        """An axially rigid chain: ``G`` does not depend on ``lam``, so ``lam_i = 1 / mu_i``."""
        lengths = self.chain.link_lengths
        found = self.solve(self.rate * lengths, lengths, modes)
        top = max(found.scale, np.finfo(float).tiny)
        out = []
        for i in range(modes):
            mu = float(found.values[i])
            if np.isnan(mu):
                nan = np.full(self.chain.n, np.nan)
                why = f"unresolved: the eigensolver ({found.solver}) did not converge"
                out.append(LoadFactorMode(np.nan, nan, nan, np.inf, 1, lengths, Status.UNCERTAIN, why))
                continue
            if not mu > POSITIVE * top:  # no compression left for this mode: it never buckles
                nan = np.full(self.chain.n, np.nan)
                why = "no positive eigenvalue: these loads never buckle the chain into this mode"
                out.append(LoadFactorMode(np.inf, nan, nan, 0.0, 1, lengths, message=why))
                continue
            theta, q = _unit_mode(found.joint_angles[:, i])
            residual = float(found.residuals[i])
            status, message = Status.SUCCESS, "resolved"
            if not residual <= RESIDUAL_LIMIT:
                status = Status.UNCERTAIN
                message = f"unresolved: relative error bound {residual:.3g} above {RESIDUAL_LIMIT:g}"
            out.append(LoadFactorMode(1.0 / mu, theta, q, residual, 1, lengths, status, message))
        return out

    def mode(self, i: int) -> LoadFactorMode:
        """Mode ``i`` with axial springs: the smallest ``lam > 0`` with ``mu_i(lam) = 1``."""
        self.steps = 0
        limit = self.collapse()
        c0, c1 = self.loads_at(0.0)[0], self.loads_at(1.0)[0]
        slack = 1e-12 * max(float(np.max(np.abs(self.rate))), abs(self.prestress), np.finfo(float).tiny)
        if np.all(c0 <= slack) and np.all(c1 - c0 <= slack):  # compressed at no load factor
            nan = np.full(self.chain.n, np.nan)
            why = "no link is compressed: these loads never buckle the chain"
            self.solver = self.solver or "none (no link is compressed)"
            return LoadFactorMode(np.inf, nan, nan, 0.0, 0, self.chain.link_lengths, message=why)
        if self.held is not None and self.mu(0.0, i)[0] >= 1.0:
            return self._result(0.0, i, "the held tip's axial reaction makes the unloaded chain critical")
        lam = self._fixed_point(i, limit)
        if lam is None:
            lam = self._scan(i, limit)
        if lam is None:
            nan = np.full(self.chain.n, np.nan)
            if np.isfinite(limit):
                why = f"no critical load factor before a link's length vanishes at lam = {limit:.6g}"
                return LoadFactorMode(
                    np.inf, nan, nan, 0.0, self.steps, self.chain.link_lengths, Status.UNCERTAIN, why
                )
            why = "no positive eigenvalue at any load factor scanned"
            return LoadFactorMode(
                np.inf, nan, nan, 0.0, self.steps, self.chain.link_lengths, Status.UNCERTAIN, why
            )
        return self._result(lam, i, self._confirm(lam, i) if i == 0 else "")

    def excess(self, lam: float, i: int) -> float:
        """``mu_i(lam) - 1``: negative below the critical load factor of mode ``i``."""
        return self.mu(lam, i)[0] - 1.0

    def _result(self, lam: float, i: int, why: str) -> LoadFactorMode:
        mu, found, lengths = self.mu(lam, i)
        theta, q = _unit_mode(found.joint_angles[:, i])
        # the eigen-solve's bound on mu, and how far mu is from 1 (mu grows about like lam)
        residual = max(float(found.residuals[i]), abs(mu - 1.0))
        status, message = Status.SUCCESS, "resolved"
        if why:
            status, message = Status.UNCERTAIN, why
        elif not residual <= RESIDUAL_LIMIT:
            status = Status.UNCERTAIN
            message = f"unresolved: relative error bound {residual:.3g} above {RESIDUAL_LIMIT:g}"
        return LoadFactorMode(lam, theta, q, residual, self.steps, lengths, status, message)

    def _fixed_point(self, i: int, limit: float) -> float | None:
        """``lam <- lam / mu_i(lam)`` from the rigid estimate, then secant steps on ``mu_i - 1``."""
        lengths = self.chain.link_lengths
        first = self.solve(self.rate * lengths, lengths, i + 1)
        self.steps += 1
        if not first.values[i] > 0:
            return None
        lam = 1.0 / float(first.values[i])
        previous: tuple[float, float] | None = None
        for _ in range(FIXED_POINT_STEPS):
            if not 0.0 < lam < limit:
                return None
            mu = self.mu(lam, i)[0]
            if not mu > 0:
                return None
            g = mu - 1.0
            if previous is not None and g != previous[1]:
                new = lam - g * (lam - previous[0]) / (g - previous[1])  # secant
            else:
                new = lam / mu  # the fixed point lam = lam_cr(l(lam))
            previous = (lam, g)
            if abs(new - lam) <= FIXED_POINT_TOLERANCE * abs(lam):
                return float(new)
            lam = float(new)
        return None

    def _scan(self, i: int, limit: float) -> float | None:
        """The first sign change of ``mu_i - 1`` on a grid below ``limit``, refined by brentq."""
        if not np.isfinite(limit):
            return None
        from scipy.optimize import brentq  # here: importing scipy.optimize costs 0.2 s at start-up

        before, lower = -1.0, 0.0
        for lam in limit * np.linspace(0.0, 1.0, SCAN_POINTS + 1)[1:-1]:
            value = self.excess(float(lam), i)
            if value >= 0.0 > before:
                root = brentq(
                    self.excess, lower, float(lam), args=(i,), xtol=1e-15 * lam, rtol=4 * np.finfo(float).eps
                )
                return float(root)
            before, lower = value, float(lam)
        return None

    def _confirm(self, lam: float, i: int) -> str:
        """Empty when ``mu_i - 1`` changes sign at ``lam`` and is negative below it, else why not."""
        below, above = self.excess(lam * (1 - BRACKET), i), self.excess(lam * (1 + BRACKET), i)
        if not below < 0.0 < above:
            return f"the root lam = {lam:.10g} is not bracketed (mu - 1 = {below:.3g}, {above:.3g})"
        for t in np.linspace(0.0, lam, CHECK_POINTS + 1)[1:-1]:
            if self.excess(float(t), i) >= 0.0:
                return f"the chain is already critical at lam = {t:.6g} below the root {lam:.10g}"
        return ""
