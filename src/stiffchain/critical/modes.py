"""Linearised buckling of a straight chain: every eigen-force, its mode, shape and stability.

One front door, :func:`buckling`, with two methods:

``"structured"`` (default)
    the flexibility operator of :mod:`stiffchain.linalg.flexibility` and a Lanczos iteration:
    O(n) time and memory per requested mode, relative accuracy near machine precision
    even at millions of links.  All modes of a small chain come from the same operator
    formed densely.
``"dense"``
    the paper's Algorithm 1 as written: the eigenvalues ``lambda`` of ``B^{-1} A``
    (eq. 33-34), ``P = -1/lambda``; O(n^3) time and O(n^2) memory, kept as the
    reference.  For a free tip the same recipe is applied with ``B = K`` (no border).

Sign convention: a mode's ``load`` is the magnitude ``P > 0`` of the compressive tip
load; the tip force applied to the chain is ``(-P, tip_reaction)`` in the base frame,
so the linearised equilibrium reads ``K q = P C^T M C q + f_y S_0``.
"""

from __future__ import annotations

import bisect
import contextlib
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from stiffchain.errors import InputError
from stiffchain.linalg import compiled
from stiffchain.linalg.flexibility import (
    FlexibilityOperator,
    dense_flexibility,
    flexibility_operator,
    folded_roller_flexibility,
    folded_roller_operator,
    operator_of,
    suffix_sums,
)
from stiffchain.linalg.lanczos import largest_eigenpairs
from stiffchain.linalg.threads import blas_threads
from stiffchain.model.chain import Chain, require_rigid
from stiffchain.model.limits import DENSE_MAX_LINKS, MEMORY_LIMIT
from stiffchain.model.shapes import half_wave_runs, label_of_runs, sign_pattern
from stiffchain.results import SIGNS_SHOWN, Outcome, Status, deprecated_name

__all__ = [
    "BucklingMode",
    "BucklingResult",
    "Method",
    "buckling",
    "check_request",
    "critical_force",
    "mode_count",
]

FloatArray = NDArray[np.float64]
Method = Literal["structured", "dense"]
RESIDUAL_LIMIT = 1e-8  # relative error bound above which a mode counts as unresolved (UNCERTAIN)
DENSE_LIMIT = 200  # below this many reduced coordinates "structured" forms H densely
# above this spread of k and of L a long roller chain without a passive joint has its constraint
# solved (the folded operator), not projected through its unit normal, which then loses digits
FOLD_SPREAD = 1e6


@dataclass(frozen=True, eq=False)
class BucklingMode(Outcome):
    """One eigen-force of a straight chain and the equilibrium that branches off there.

    Attributes
    ----------
    load : float
        Magnitude ``P`` of the compressive tip load at which the mode appears; ``nan`` when
        the method returned no positive finite value for it.
    joint_angles : (n,)
        Mode shape in relative joint angles, unit Euclidean norm, sign fixed so that the
        first clearly non-zero entry is positive.
    tip_reaction : float
        Lateral tip force ``f_y`` of the mode at that scaling (0 for a free tip).
    energy_factor : float
        Rayleigh quotient ``sum k q^2 / sum L theta^2`` (eq. 39), computed from
        ``joint_angles``; it equals ``load`` up to the residual.
    shape : str
        Shape label (:mod:`stiffchain.model.shapes`); ``half_waves`` counts the half-waves.
    index : int
        Unstable directions of the post-buckling equilibrium near the bifurcation
        under a dead tip load (0 = stable): the modes below it plus its own direction
        when the bifurcation is subcritical; -1 (unknown) when ``load`` is ``nan``.  The
        same name and meaning as :attr:`stiffchain.results.Equilibrium.index`.
    postbuckling_slope : float
        Initial slope ``dP/d(delta_x)`` of the post-buckling branch (shortening
        ``delta_x``); positive = stable-symmetric (supercritical) bifurcation.
    residual : float
        Bound on the relative error of ``load``: the residual of the mode against the
        symmetric flexibility operator relative to its eigenvalue (for ``"dense"``, at
        least the eigenvalue's condition estimate too).  Above ``RESIDUAL_LIMIT`` the
        mode is unresolved.
    status : Status
        ``SUCCESS`` for a resolved mode; ``UNCERTAIN`` when ``load`` is ``nan`` or
        ``residual`` is above ``RESIDUAL_LIMIT`` (derived, not passed).
    message : str
        Says which (derived).
    """

    load: float
    joint_angles: FloatArray
    tip_reaction: float
    energy_factor: float
    shape: str
    half_waves: int
    index: int
    postbuckling_slope: float
    residual: float
    status: Status = field(init=False)
    message: str = field(init=False)

    def __post_init__(self) -> None:
        status, message = _mode_status(self.load, self.residual)
        object.__setattr__(self, "status", status)
        object.__setattr__(self, "message", message)

    def __repr__(self) -> str:
        """One line: load, shape, signs, stability, residual (the angles are left out)."""
        signs = self.sign_pattern
        signs = signs if len(signs) <= SIGNS_SHOWN else f"{signs[: SIGNS_SHOWN - 1]}…"
        return (
            f"BucklingMode(load={self.load:.6g}, shape={self.shape!r}, "
            f"signs={signs!r}, stable={self.stable}, "
            f"residual={self.residual:.2g}, status={int(self.status)})"
        )

    @property
    def force(self) -> float:
        """Deprecated name of :attr:`load` (``force`` is the tip force vector elsewhere)."""
        deprecated_name("BucklingMode", "force", "load")
        return self.load

    @property
    def stability_index(self) -> int:
        """Deprecated name of :attr:`index` (one name for the stability index everywhere)."""
        deprecated_name("BucklingMode", "stability_index", "index")
        return self.index

    @property
    def stable(self) -> bool:
        """Whether the equilibrium just after buckling into this mode is stable."""
        return self.index == 0

    @property
    def link_angles(self) -> FloatArray:
        """Mode shape in absolute link angles ``theta = cumsum(q)``."""
        return np.cumsum(self.joint_angles)

    @property
    def sign_pattern(self) -> str:
        """Signs of the joint angles, e.g. ``"+--+"`` (the paper's Table 3 naming, up to sign)."""
        return sign_pattern(self.joint_angles)

    def to_dict(self, *, per_joint: bool = True) -> dict[str, object]:
        """Plain-data form for the CLI's JSON output; ``per_joint=False`` leaves out angles and signs."""
        out: dict[str, object] = {
            "force": self.load,
            "energy_factor": self.energy_factor,
            "shape": self.shape,
            "half_waves": self.half_waves,
            "stable": self.stable,
            "stability_index": self.index,
            "postbuckling_slope": self.postbuckling_slope,
            "tip_reaction": self.tip_reaction,
            "residual": self.residual,
        }
        if per_joint:
            out["sign_pattern"] = self.sign_pattern
            out["joint_angles"] = self.joint_angles.tolist()
        return out


def _mode_status(load: float, residual: float) -> tuple[Status, str]:
    """A mode's ``status`` and ``message`` from its load and error bound (see :class:`BucklingMode`)."""
    if not math.isfinite(load):
        return Status.UNCERTAIN, "unresolved: no positive finite eigen-force"
    if not residual <= RESIDUAL_LIMIT:
        return Status.UNCERTAIN, f"unresolved: relative error bound {residual:.3g} above {RESIDUAL_LIMIT:g}"
    return Status.SUCCESS, "resolved"


def _new_mode(
    load: float,
    joint_angles: FloatArray,
    tip_reaction: float,
    energy_factor: float,
    shape: str,
    half_waves: int,
    index: int,
    postbuckling_slope: float,
    residual: float,
) -> BucklingMode:
    """``BucklingMode(...)`` of these fields without the dataclass's ``__init__``.

    The frozen ``__init__`` sets each field through ``object.__setattr__``: for the modes of a
    short chain that costs more than describing them.  The same fields, status and message.
    """
    status, message = _mode_status(load, residual)
    mode: BucklingMode = object.__new__(BucklingMode)
    mode.__dict__.update(
        {
            "load": load,
            "joint_angles": joint_angles,
            "tip_reaction": tip_reaction,
            "energy_factor": energy_factor,
            "shape": shape,
            "half_waves": half_waves,
            "index": index,
            "postbuckling_slope": postbuckling_slope,
            "residual": residual,
            "status": status,
            "message": message,
        }
    )
    return mode


@dataclass(frozen=True, eq=False)
class BucklingResult(Outcome):
    """Modes of a straight chain, ordered by load, with the work it took.

    ``status`` is ``UNCERTAIN`` when a mode is unresolved (``message`` names it);
    ``operator_products`` counts the products with the flexibility operator and ``solver``
    names the eigensolver that ran.
    """

    chain: Chain
    method: str
    modes: tuple[BucklingMode, ...]
    total_modes: int
    status: Status = Status.SUCCESS
    message: str = "converged"
    operator_products: int = 0
    solver: str = field(default="")

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", Status(self.status))

    def __repr__(self) -> str:
        """One line: the chain's size, the modes found, the critical force, the status."""
        critical = f"{self.critical_force:.6g}" if self.modes else "none"
        return (
            f"BucklingResult(n={self.chain.n}, method={self.method!r}, modes={len(self.modes)} of "
            f"{self.total_modes}, critical_force={critical}, status={int(self.status)}, "
            f"message={self.message[:80]!r})"
        )

    @property
    def critical_force(self) -> float:
        """The smallest eigen-force: the buckling load."""
        return self.modes[0].load

    @property
    def forces(self) -> FloatArray:
        """Eigen-forces ``(modes,)`` in ascending order."""
        return np.array([m.load for m in self.modes])

    @property
    def max_residual(self) -> float:
        """Largest relative residual over the modes returned (``nan`` if any is ``nan``)."""
        return float(np.max([m.residual for m in self.modes]))

    def to_dict(self, *, include_chain: bool = True, per_joint: bool = True) -> dict[str, object]:
        """Plain-data form used by the CLI's JSON output.

        ``per_joint=False`` leaves out every per-joint and per-link array (the chain's lists
        and the modes' joint angles), which for a long chain are nearly all of the output;
        the chain is then described by its number of links, tip and total length.
        """
        out: dict[str, object] = {
            "critical_force": self.critical_force,
            "method": self.method,
            "solver": self.solver,
            "total_modes": self.total_modes,
            "max_residual": self.max_residual,
            "modes": [m.to_dict(per_joint=per_joint) for m in self.modes],
        }
        if include_chain:
            chain = self.chain
            described = (
                chain.to_dict()
                if per_joint
                else {"links": chain.n, "tip": chain.tip, "total_length": chain.total_length}
            )
            out = {"chain": described, **out}
        return out


def mode_count(chain: Chain) -> int:
    """Number of buckling modes of a straight chain: ``n - 1`` under a roller, ``n`` free."""
    return chain.n - 1 if chain.tip == "roller" else chain.n


def buckling(chain: Chain, *, modes: int | None = None, method: Method = "structured") -> BucklingResult:
    """Eigen-forces and modes of the straight ``chain`` under an axial tip load.

    Parameters
    ----------
    chain
        A straight chain (all ``initial_angles`` zero).
    modes
        How many of the lowest modes to return; default all of them.
    method
        ``"structured"`` (O(n) per mode) or ``"dense"`` (the paper's Algorithm 1).

    Examples
    --------
    The paper's four-link chain (section 4.2, Table 3):

    >>> result = buckling(Chain.uniform(4, length=1.0, stiffness=1.0))
    >>> [round(m.load, 4) for m in result.modes]
    [0.924, 2.3057, 3.5203]
    >>> [m.shape for m in result.modes]
    ['U', 'ZU', 'Z']
    """
    total = mode_count(chain) if isinstance(chain, Chain) else 0
    forces, angles, residuals, products, solver = _solve(chain, modes, method)
    modes = forces.size
    described = _describe_modes(chain, forces, angles, residuals)
    # a mode is unresolved when its force is not finite or its bound not at most the limit (nan too)
    bad = [number for number, mode in enumerate(described, 1) if mode.status]
    status, message = 0, "converged"
    if bad:
        status = 1
        named = f"mode{'s' if len(bad) > 1 else ''} {', '.join(map(str, bad))}"
        message = (
            f"{named} of {int(modes)} not resolved: relative error bound above {RESIDUAL_LIMIT:g} "
            f"(largest {np.nanmax(residuals):.3g})"
        )
        spread = _force_spread(chain)
        if spread > 1e8:
            message += (
                f"; the joint stiffnesses and link lengths span about {spread:.0e} in k/L, "
                "beyond what double precision resolves for the modes named"
            )
    result: BucklingResult = object.__new__(BucklingResult)  # (see _new_mode)
    result.__dict__.update(
        chain=chain,
        method=method,
        modes=described,
        total_modes=total,
        status=Status(status),
        message=message,
        operator_products=products,
        solver=solver,
    )
    return result


def critical_force(chain: Chain, *, method: Method = "structured") -> float:
    """The buckling load of the straight ``chain`` (smallest eigen-force).

    What ``buckling(chain, modes=1).critical_force`` gives (the same checks and operator) without
    the mode and its description, which for a short chain cost more than the force; within a few
    units in the last place, as a short chain's eigenvalue comes from LAPACK's driver without vectors.

    >>> round(critical_force(Chain.uniform(3, stiffness=1.0, base_stiffness=0.0)), 12)
    1.0
    """
    _, k_ref, l_ref = _checked(chain, 1, method)
    lengths, k, tip = chain.link_lengths, chain.joint_stiffness, chain.tip
    n = lengths.size  # the operator's dim is n or n - 1: both dense below DENSE_LIMIT links
    if method != "structured" or not _uses_dense_flexibility(
        n if n <= DENSE_LIMIT or tip == "free" or k.min() else n - 1, 1
    ):
        return float(_solve(chain, 1, method, with_modes=False)[0][0])
    # the eigenvalues alone, no mode, no residual (no status to report): LAPACK's driver without
    # vectors does half of eigh's work or less (n = 30 to 200) and rounds differently, buckling's
    # force to within a few units in the last place; in floats, no array made for one number
    top = float(_eigenvalues(dense_flexibility(lengths, k, tip, l_ref, k_ref))[-1])
    force = (1.0 / top if top else math.inf) * (k_ref / l_ref)
    return force if 0.0 < force < math.inf else math.nan  # (none is negative or infinite)


def _solve(chain: Chain, modes: int | None, method: str, *, with_modes: bool = True) -> _Solved:
    """Check the request, solve in the chain's own units; forces in the user's (``nan``: none)."""
    modes, k_ref, l_ref = _checked(chain, modes, method)
    if method == "structured":  # the arrays in those units (the operator's own pass), without a new Chain
        forces, angles, residuals, products, solver = _structured_arrays(
            chain.link_lengths, chain.joint_stiffness, chain.tip, modes, with_modes, (l_ref, k_ref)
        )
    else:
        forces, angles, residuals, products, solver = _METHODS[method](chain.in_units(l_ref, k_ref), modes)
    if forces.size == 1:  # no eigen-force is negative or infinite (one force: in floats, the same product)
        force = float(forces[0]) * (k_ref / l_ref)
        forces = np.array([force if 0.0 < force < math.inf else math.nan])
    else:
        forces = forces * (k_ref / l_ref)
        if not all(0.0 < force < math.inf for force in forces.tolist()):  # (a list: no numpy calls)
            forces[~(np.isfinite(forces) & (forces > 0))] = np.nan  # (comparisons with nan raise no flag)
    return forces, angles, residuals, products, solver


def _checked(chain: Chain, modes: int | None, method: str) -> tuple[int, float, float]:
    """Check the request; the number of modes, and the units ``k_ref``, ``l_ref`` to solve it in."""
    if not isinstance(chain, Chain):
        raise InputError("chain", chain, "must be a stiffchain.Chain")
    require_rigid(chain, "buckling")
    if not chain.is_straight:
        raise InputError(
            "initial_angles",
            chain.initial_angles.tolist(),
            "linearised buckling needs a straight chain; follow the path of a non-straight one instead",
        )
    total = mode_count(chain)
    if modes is None:
        modes = total
    if isinstance(modes, bool) or not isinstance(modes, (int, np.integer)) or not 1 <= modes <= total:
        raise InputError("modes", modes, f"must be a whole number from 1 to {total} for this chain")
    if method not in _METHODS:
        raise InputError("method", method, f"must be one of {', '.join(_METHODS)}")
    check_request(chain.n, int(modes), method)
    # the problem is homogeneous (P scales as k/L, the mode shapes not at all): solve it in
    # units of the stiffest joint and the mean link, so that no method depends on the units
    lengths = chain.link_lengths  # (its sum as Chain.total_length takes it, without the cache's lookups)
    return int(modes), float(_largest(chain.joint_stiffness)), float(_sum(lengths)) / lengths.size


# --- the two methods -------------------------------------------------------------------

_Solved = tuple[FloatArray, FloatArray, FloatArray, int, str]


def _uses_dense_flexibility(dim: int, modes: int) -> bool:
    return dim <= DENSE_LIMIT or modes > dim // 2


def check_request(links: int, modes: int, method: str) -> None:
    """Refuse, from the sizes alone and before anything is allocated, a request too big to serve.

    ``"dense"`` is limited in ``links`` (O(n^3) time, see :data:`~stiffchain.model.limits.DENSE_MAX_LINKS`);
    both methods by the memory of their working arrays (:data:`~stiffchain.model.limits.MEMORY_LIMIT`).
    """
    if method == "dense" and links > DENSE_MAX_LINKS:
        raise InputError(
            "method",
            method,
            f"the paper's algorithm solves a non-symmetric eigenproblem in O(n^3) time and O(n^2) memory and "
            f"serves at most {DENSE_MAX_LINKS} links (this chain has {links}); use method='structured'",
        )
    if method == "dense":
        need = 6.0 * 8 * (links + 1) ** 2
    elif _uses_dense_flexibility(links, modes):
        need = 3.0 * 8 * links**2
    else:
        need = 8.0 * links * min(links, max(4 * modes + 20, 40))
    if need > MEMORY_LIMIT:
        raise InputError(
            "modes",
            modes,
            f"{modes} modes of a {links}-link chain by the {method} method need about "
            f"{need / 1e9:.0f} GB of memory (limit {MEMORY_LIMIT / 1e9:g} GB); ask for fewer modes",
        )


def _spread(lengths: FloatArray, k: FloatArray) -> float:
    """``(k_max / k_min) (L_max / L_min)`` of a chain without a passive joint (units cancel)."""
    return float((_largest(k) / np.minimum.reduce(k)) * (_largest(lengths) / np.minimum.reduce(lengths)))


def _force_spread(chain: Chain) -> float:
    """Ratio of the largest to the smallest ``k/L`` scale in the chain (1 for a uniform chain)."""
    k = chain.joint_stiffness[chain.joint_stiffness > 0]
    lengths = chain.link_lengths
    return float((k.max() / k.min()) * (lengths.max() / lengths.min()))


_largest = np.maximum.reduce  # ndarray.max without its Python wrapper (a tenth of a 10-link solve's glue)
_sum = np.add.reduce  # ndarray.sum the same way
_EPS, _TINY = float(np.finfo(float).eps), float(np.finfo(float).tiny)
_SQUARE_SAFE = 1e150  # below this a vector of up to 1e6 entries has a finite sum of squares
_NO_FLAGS_TO_IGNORE = contextlib.nullcontext()
_RECIPROCAL_SAFE = 1e307  # a quotient below this is finite (the largest float is 1.8e308)
_QUOTIENT_SAFE = 1e304  # the same for a quotient that may grow by sqrt(n) <= 1e3 (a norm of n entries)
_NO_MODES = np.empty((0, 0))  # critical_force asks for no mode shapes

# what np.linalg.eigvalsh and eigh call (see _eigenvalues); None (the public wrappers) if numpy moves them
_LAPACK_GUFUNCS = getattr(np.linalg, "_umath_linalg", None)
_eigvalsh_lower: Callable[..., FloatArray] | None = getattr(_LAPACK_GUFUNCS, "eigvalsh_lo", None)
_eigh_lower: Callable[..., tuple[FloatArray, FloatArray]] | None = getattr(_LAPACK_GUFUNCS, "eigh_lo", None)


def _structured(chain: Chain, modes: int) -> _Solved:
    return _structured_arrays(chain.link_lengths, chain.joint_stiffness, chain.tip, modes, True)


def _structured_arrays(
    lengths: FloatArray,
    k: FloatArray,
    tip: str,
    modes: int,
    with_modes: bool,
    units: tuple[float, float] = (1.0, 1.0),
) -> _Solved:
    op = operator_of(lengths, k, tip, *units)
    dim = op.dim
    to_joint_angles: Callable[[FloatArray], FloatArray] = op.to_joint_angles
    if _uses_dense_flexibility(dim, modes):
        if op.normal is None:
            h = op.dense()
        else:  # a roller without a passive joint: the constraint solved, not projected (see there)
            h, to_joint_angles = folded_roller_flexibility(lengths, k, *units)
        values, vectors = _eigenpairs(h)  # ascending
        values, vectors = values[::-1][:modes], vectors[:, ::-1][:, :modes]
        # relative to each mode's own eigenvalue: |d lambda| <= ||r||, so this bounds the
        # relative error of its force (high modes of chains with a huge force range show it)
        magnitudes = np.abs(values)
        scale = np.maximum(magnitudes, _TINY)
        misfit = h @ vectors - vectors * values
        largest = float(_largest(np.abs(misfit), axis=None))
        # a tiny eigenvalue's quotient may overflow: its mode is flagged (an infinite bound), silently
        with _overflow_ignored(float(np.minimum.reduce(scale)), largest):
            if largest < _SQUARE_SAFE:
                residuals = np.sqrt(_column_dots(misfit, misfit)) / scale
            else:  # entries whose squares overflow (k and L over tens of decades): the norms scaled
                misfit /= largest
                residuals = np.sqrt(_column_dots(misfit, misfit)) * largest / scale
        products, solver = dim, "dense symmetric flexibility"
    elif op.normal is not None and _spread(lengths, k) > FOLD_SPREAD:
        # the constraint solved, not projected, as above, in O(n) products (numpy's, both kernel settings)
        folded = folded_roller_operator(lengths, k, *units)
        to_joint_angles = folded.to_joint_angles
        with blas_threads(1, dim):
            found = largest_eigenpairs(folded.matvec, folded.dim, modes, guess=folded.start_guess())
        values, vectors, residuals = found.values, found.vectors, found.residuals
        magnitudes = np.abs(values)
        products, solver = found.matvecs, f"{found.method} on the folded flexibility operator"
    else:
        kernels = compiled.load(dim)
        with blas_threads(1, dim):  # the O(n) passes and small products: one thread is faster
            found = largest_eigenpairs(
                op.matvec,
                dim,
                modes,
                product=None if kernels is None else op.fused_product(kernels),
                fused=None if kernels is None else op.fused_steps(kernels),
                guess=op.start_guess(),
            )
        values, vectors, residuals = found.values, found.vectors, found.residuals
        magnitudes = np.abs(values)
        products, solver = found.matvecs, f"{found.method} on the flexibility operator"
        if kernels is not None:
            solver += " (compiled kernels)"
    # the rounding floor of any symmetric eigen-solve, |d mu| ~ eps ||H|| = eps mu_max: the
    # computed residual cannot see it, and it dominates the high modes of huge force ranges
    with _flags_ignored(values.tolist()):
        floor = _EPS * abs(float(values[0])) / magnitudes
        forces = 1.0 / values
    # one mode as a vector: the 1-D operator path is several times faster than broadcasting
    if not with_modes:
        angles = _NO_MODES
    elif modes == 1:
        angles = to_joint_angles(vectors[:, 0])[:, None]
    else:
        angles = to_joint_angles(vectors)
    return forces, angles, np.maximum(residuals, floor), products, solver


def _flags_ignored(divisors: list[float]) -> contextlib.AbstractContextManager[object]:
    """``np.errstate`` ignoring division by zero, overflow and invalid results, where ``divisors`` may
    raise them (the modes with such eigenvalues are flagged: their residual bound is above the limit).

    Finite, non-zero entries raise none as divisors of one, nor of eps times the largest, unless
    one is that far below it (``_RECIPROCAL_SAFE``): then a context that does nothing
    (``np.errstate`` costs more than a short chain's divisions).
    """
    if 0.0 in divisors or not all(map(math.isfinite, divisors)):
        return np.errstate(divide="ignore", over="ignore", invalid="ignore")
    sizes = list(map(abs, divisors))
    if min(sizes) * _RECIPROCAL_SAFE < max(max(sizes) * _EPS, 1.0):
        return np.errstate(divide="ignore", over="ignore", invalid="ignore")
    return _NO_FLAGS_TO_IGNORE


def _overflow_ignored(divisor: float, dividend: float) -> contextlib.AbstractContextManager[object]:
    """``np.errstate`` ignoring overflow where quotients of up to ``dividend`` (times ``sqrt(n)``) by
    ``divisor`` or more may overflow; else a context that does nothing (see :func:`_flags_ignored`)."""
    if divisor * _QUOTIENT_SAFE < max(dividend, 1.0):
        return np.errstate(over="ignore")
    return _NO_FLAGS_TO_IGNORE


def _eigenvalues(h: FloatArray) -> FloatArray:
    """``np.linalg.eigvalsh(h)``, the same numbers from the same LAPACK gufunc, called directly.

    The wrapper's ``np.errstate`` (which turns a failed convergence into ``LinAlgError``) costs
    more than a 10-link chain's eigenvalues.  A finite symmetric matrix converges in practice
    (were it not to, the values would come back nan with a warning, reported as unresolved);
    a matrix with an entry that is not finite goes through the wrapper.
    """
    if _eigvalsh_lower is not None and np.isfinite(h).all():
        return _eigvalsh_lower(h, signature="d->d")
    return np.asarray(np.linalg.eigvalsh(h), dtype=float)


def _eigenpairs(h: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``np.linalg.eigh(h)`` the same way as :func:`_eigenvalues`."""
    if _eigh_lower is not None and np.isfinite(h).all():
        return _eigh_lower(h, signature="d->dd")
    values, vectors = np.linalg.eigh(h)
    return values, vectors


def paper_matrices(chain: Chain) -> tuple[FloatArray, FloatArray]:
    """The paper's ``A`` and ``B`` (eq. 28 and 33) for a roller tip; ``(S_1, K)`` for a free tip."""
    lengths = chain.link_lengths
    s0 = suffix_sums(lengths)
    idx = np.arange(chain.n)
    s1 = -s0[np.maximum.outer(idx, idx)]
    k = np.diag(chain.joint_stiffness)
    if chain.tip == "free":
        return s1, k
    n = chain.n
    a = np.zeros((n + 1, n + 1))
    a[:n, :n] = s1
    b = np.zeros((n + 1, n + 1))
    b[:n, :n] = k
    b[:n, n] = s0
    b[n, :n] = s0
    return a, b


def _dense(chain: Chain, modes: int) -> _Solved:
    import scipy.linalg  # here, not at the top: a start-up that never runs "dense" skips it

    a, b = paper_matrices(chain)
    m = np.linalg.solve(b, a)
    lam, left, right = scipy.linalg.eig(m, left=True, right=True)
    lam_real = lam.real
    # a roller chain's pencil has exactly two zero eigenvalues (the border): drop the
    # eigenvalues of smallest magnitude by count, not by a threshold, so that very high
    # modes (tiny |lambda|) of chains with a huge force range are kept
    keep = np.argsort(np.abs(lam_real))[lam_real.size - mode_count(chain) :]
    order = keep[np.argsort(lam_real[keep])][:modes]  # most negative first
    lam_sel = lam_real[order]
    v = right[:, order].real
    with np.errstate(divide="ignore", invalid="ignore"):
        forces = -1.0 / lam_sel
        # a priori: |d lambda| <~ eps ||M|| kappa, kappa = 1 / |y^H x| for unit left/right vectors
        # (||M||_2 <= sqrt(||M||_1 ||M||_inf)); a zero or tiny lambda has no relative accuracy
        kappa = 1.0 / np.abs(np.sum(left[:, order].conj() * right[:, order], axis=0))
        norm_m = np.sqrt(np.linalg.norm(m, 1) * np.linalg.norm(m, np.inf))
        conditioned = np.finfo(float).eps * norm_m * kappa / np.abs(lam_sel)
        # a posteriori: the mode checked against the symmetric flexibility operator
        checked = _flexibility_residuals(flexibility_operator(chain), v[: chain.n], 1.0 / forces)
    residuals = np.where(np.isnan(checked), np.inf, np.maximum(conditioned, checked))
    return forces, v[: chain.n], residuals, a.shape[0], "numpy eig of B^-1 A"


def _flexibility_residuals(op: FlexibilityOperator, angles: FloatArray, values: FloatArray) -> FloatArray:
    """``||H z - mu z|| / (|mu| ||z||)`` for the modes ``q = R z`` (columns of ``angles``).

    ``H`` is symmetric, so an eigenvalue lies within ``||H z - mu z|| / ||z||`` of ``mu``:
    the number bounds the relative error of ``mu = 1/P``, hence of ``P``, whatever the
    method that produced the mode.
    """
    z = op.from_joint_angles(angles)
    norms = np.linalg.norm(z, axis=0)
    return np.asarray(np.linalg.norm(op.matvec(z) - z * values, axis=0) / (np.abs(values) * norms))


_METHODS: dict[str, Callable[[Chain, int], _Solved]] = {"structured": _structured, "dense": _dense}


# --- describing a mode -----------------------------------------------------------------


def _describe_modes(
    chain: Chain, forces: FloatArray, angles: FloatArray, residuals: FloatArray
) -> tuple[BucklingMode, ...]:
    lengths, k = chain.link_lengths, chain.joint_stiffness
    roller = chain.tip == "roller"
    kernels = compiled.load(chain.n) if forces.size == 1 else None
    if kernels is not None:
        q = np.array(angles, dtype=float, order="F")  # normalised in place, column by column
        s0 = kernels["suffix_sums"](lengths) if roller else np.empty(0)
        lateral = np.empty((chain.n, 1))
        sums = kernels["mode_sums"](q[:, 0], lengths, k, float(forces[0]), roller, s0, lateral[:, 0])
        one = [float(x) for x in sums]  # the sums of the one mode, as the lists below
        s0_s0 = one[3]
        mtheta, kqq, s0_kq, s0_tail, w_theta2, w_theta3 = ([one[i]] for i in (0, 1, 2, 4, 5, 6))
    else:
        q = _normalised(angles)  # (n, modes)
        theta = q.cumsum(axis=0)
        weighted = lengths[:, None] * theta
        lateral = weighted.cumsum(axis=0)
        kq = k[:, None] * q
        theta2 = theta * theta
        mtheta, kqq = _column_dots(weighted, theta).tolist(), _column_dots(kq, q).tolist()
        w_theta2, w_theta3 = (
            _column_dots(weighted, theta2).tolist(),
            _column_dots(weighted * theta, theta2).tolist(),
        )
        if roller:
            s0 = suffix_sums(lengths)
            s0_kq, s0_s0 = (s0 @ kq).tolist(), float(s0 @ s0)
            # sum_i s0_i sum_{j >= i} L_j theta_j = sum_j L_j theta_j sum_{i <= j} s0_i
            s0_tail = (s0.cumsum() @ weighted).tolist()
    if roller:
        lateral = lateral[:-1]
    listed, bounds = forces.tolist(), residuals.tolist()
    finite = [math.isfinite(force) for force in listed]
    if kernels is not None:
        runs = [kernels["half_wave_runs"](lateral[:, 0], 1e-9).tolist()]
    elif all(finite):
        runs = _half_wave_runs_of_columns(lateral)
    else:  # an unresolved mode's deflection may not be finite: the general rule, mode by mode
        runs = [half_wave_runs(lateral[:, i]) for i in range(len(listed))]
    # forces ascend (nan aside): the modes below one are counted by bisection, not pairwise
    ascending = all(a <= b for a, b in itertools.pairwise(listed))
    # floats, one mode at a time: the operations numpy would apply across the modes, in the same
    # order (the same numbers), without a call per operation
    if roller:  # least-squares reaction from K q = P C^T M C q + f_y S0
        reactions = [(a - force * b) / s0_s0 for a, b, force in zip(s0_kq, s0_tail, listed, strict=True)]
    else:
        reactions = [0.0] * len(listed)
    out = []
    for i, (
        force,
        reaction,
        cubic,
        quartic_sum,
        mass,
        energy,
        angles_i,
        runs_i,
        bound,
        resolved,
    ) in enumerate(
        zip(listed, reactions, w_theta2, w_theta3, mtheta, kqq, q.T, runs, bounds, finite, strict=True)
    ):
        # fourth-order coefficient of the energy along the mode (symmetric bifurcation)
        quartic = reaction * cubic / 6.0 + force * quartic_sum / 24.0
        if mass != 0:
            squared = mass * mass
            factor = energy / mass
            slope = 8.0 * quartic / squared if squared else _quotient(8.0 * quartic, squared)
        else:  # (an unresolved mode)
            factor = slope = math.nan
        if resolved:
            below = force * (1.0 - 1e-9)
            lower = (
                bisect.bisect_left(listed, below, 0, i)
                if ascending
                else sum(1 for f in listed[:i] if f < below)
            )
            index = lower + (1 if quartic < 0 else 0)
        else:
            index = -1
        out.append(
            _new_mode(
                force,
                angles_i,
                reaction,
                factor,
                label_of_runs(runs_i) if resolved else "unresolved",
                len(runs_i),
                index,
                slope,
                bound,
            )
        )
    return tuple(out)


def _quotient(numerator: float, denominator: float) -> float:
    """``numerator / denominator`` as numpy divides floats: a zero denominator gives +-inf or nan."""
    if denominator:
        return numerator / denominator
    if numerator == 0 or math.isnan(numerator):
        return math.nan
    return math.copysign(math.inf, numerator) * math.copysign(1.0, denominator)


def _half_wave_runs_of_columns(lateral: FloatArray) -> list[list[int]]:
    """:func:`stiffchain.model.shapes.half_wave_runs` (the same rule) of every finite column at once.

    Runs of all columns in one pass of array operations: one call per mode costs more than
    its arithmetic for the modes of a short chain, and a Python loop more for a long one.
    """
    y = lateral.T  # (modes, nodes): a column's nodes are then contiguous
    magnitude = np.abs(y)
    kept = magnitude > 1e-9 * _largest(magnitude, axis=1, initial=0.0, keepdims=True)
    column, _ = kept.nonzero()
    if not column.size:
        return [[] for _ in range(y.shape[0])]
    # a run ends where the sign or the column changes: both in one key, 2 column + (y > 0)
    key = column * 2
    key += y[kept] > 0
    change = key[1:] != key[:-1]
    starts = [0, *(change.nonzero()[0] + 1).tolist()]
    ends = [*starts[1:], key.size]
    columns = column.tolist()  # (read at the starts in the loop: no array made of the list)
    runs: list[list[int]] = [[] for _ in range(y.shape[0])]
    for start, end in zip(starts, ends, strict=True):
        runs[columns[start]].append(end - start)
    return runs


def _column_dots(a: FloatArray, b: FloatArray) -> FloatArray:
    """``sum_i a_ij b_ij`` for every column ``j`` (numpy's own loop: see ``lanczos.inner``)."""
    out: FloatArray = _einsum("ij,ij->j", a, b)
    return out


# what np.einsum calls without ``optimize`` (the same loop, without the dispatch), if numpy keeps it
_einsum: Callable[..., FloatArray] = getattr(
    getattr(getattr(np, "_core", None), "_multiarray_umath", None), "c_einsum", np.einsum
)


def _normalised(q: FloatArray) -> FloatArray:
    """Columns of ``q`` scaled to unit norm, signed so that the first clearly non-zero entry is positive.

    A column without joint angles (a spurious mode of the dense method) comes back zero.
    """
    norms = np.sqrt(_column_dots(q, q))
    every = _flags_ignored(norms.tolist()) is _NO_FLAGS_TO_IGNORE  # every norm finite and non-zero
    with _NO_FLAGS_TO_IGNORE if every else np.errstate(divide="ignore", invalid="ignore"):
        q = q / norms
    magnitude = np.abs(q)
    first = (magnitude > 1e-8 * _largest(magnitude, axis=0)).argmax(axis=0)
    picked = q[first, np.arange(q.shape[1])]
    if every:  # then no entry picked is zero (nor nan): its sign is +-1 as np.where would give it
        q *= np.copysign(1.0, picked)
        return q
    return np.where(norms > 0, q * np.where(picked > 0, 1.0, -1.0), 0.0)
