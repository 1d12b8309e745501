"""The one stability classification of an equilibrium, O(n): index and smallest reduced eigenvalue.

Everything works in absolute link angles ``theta`` (the metric of the eigenvalues:
radians of link rotation), on the tridiagonal Hessian ``H`` of the Lagrangian and the
constraint rows ``B`` of a :class:`~stiffchain.mechanics.loading.Potential`.

The **index** of an equilibrium is the number of negative eigenvalues of the reduced
Hessian ``Z^T H Z`` (``Z`` an orthonormal basis of the null space of ``B``), counted by
Sylvester's law of inertia on the bordered matrix
(:func:`stiffchain.linalg.bordered.reduced_count`).  No eigen-decomposition.

**The one neutral threshold.** Reduced eigenvalues above ``-NEUTRAL * scale`` count as
zero (neutral: a bifurcation point itself, or rounding), not unstable, where ``scale`` is
:func:`~stiffchain.linalg.bordered.matrix_scale` of ``H``: its largest entry, of the order
of the largest joint stiffness plus the largest ``|F| L``.  Under ``k -> c k`` (and the
loads with it) every eigenvalue and the scale grow by ``c``; under ``L -> c L`` with the
force scaled by ``1/c`` the Hessian in ``theta`` is unchanged.  So the classification is
invariant to the units of stiffness and length.

The **smallest reduced eigenvalue** is found by interlacing plus a secular equation
(:func:`~stiffchain.linalg.bordered.reduced_eigenvalue`), or by Rayleigh-quotient iteration
from a nearby eigenvector (a path's previous point).

A straight chain held at a point does not move its tip along its axis to first order: the
tip rows that vanish (:func:`stiffchain.mechanics.loading.live_rows`, the one rule) are
left out of the constraint set on which the energy is tested.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from stiffchain.errors import ConvergenceError
from stiffchain.linalg.bordered import (
    bordered_solve,
    matrix_scale,
    reduced_count,
    reduced_eigenpair_near,
    reduced_eigenvalue,
)
from stiffchain.mechanics.loading import (
    LegacyLoading,
    Potential,
    active_rows,
    constraint_rows,
    lagrangian_hessian,
)
from stiffchain.mechanics.stiffness import tangent_stiffness
from stiffchain.model.chain import Chain

__all__ = [
    "NEUTRAL",
    "Stability",
    "StabilityReport",
    "classify",
    "classify_matrix",
    "stability",
]

FloatArray = NDArray[np.float64]
NEUTRAL = 1e-11  # reduced eigenvalues above -NEUTRAL * matrix_scale(H) are neutral, not unstable
VERIFY_RELATIVE = 2e-9  # margin (relative to mu) above which a verified smallest eigenvalue proves index 0
VERIFY_SCALE = 2e-10  # the same margin relative to the Hessian's scale
INVERSE_SHIFT = 1e-6  # inverse iteration starts a shift this far (relative) below the eigenvalue


@dataclass(frozen=True, eq=False)
class Stability:
    """The classification of one equilibrium.

    Attributes
    ----------
    index : int
        Negative reduced eigenvalues below ``-threshold`` (0 = stable).
    min_eigenvalue : float
        Smallest reduced eigenvalue in the metric of ``theta`` (``nan`` if not computed or
        when no direction is left free).
    eigenvector : (n,) or None
        Its unit eigenvector (in ``theta``) when Rayleigh-quotient iteration found it.
    threshold : float
        The neutral threshold used: ``NEUTRAL * matrix_scale(H)``.
    """

    index: int
    min_eigenvalue: float
    eigenvector: FloatArray | None
    threshold: float

    @property
    def stable(self) -> bool:
        return self.index == 0


def classify_matrix(
    d: FloatArray,
    e: FloatArray,
    b: FloatArray,
    *,
    eigenvalue: bool = True,
    guess: FloatArray | None = None,
) -> Stability:
    """Index and smallest reduced eigenvalue of ``Z^T T Z`` (``T`` tridiagonal, ``B`` full row rank).

    Parameters
    ----------
    d, e : (n,), (n-1,)
        The Hessian of the Lagrangian.
    b : (m, n)
        The constraint rows that constrain (see :func:`active_rows`).
    eigenvalue
        Compute the smallest reduced eigenvalue (``nan`` otherwise).
    guess : (n,), optional
        A nearby eigenvector (a path's previous point): Rayleigh-quotient iteration from it
        is cheaper; the full bracketing is the fallback.
    """
    n = d.size
    mu, vector = float("nan"), None
    verified = False  # True when no reduced eigenvalue lies below mu (minus a margin)
    if eigenvalue and n > b.shape[0]:
        near = reduced_eigenpair_near(d, e, b, guess) if guess is not None else None
        if near is None:
            mu = reduced_eigenvalue(d, e, b, 1)
            if n > 2:
                near = reduced_eigenpair_near(d, e, b, _inverse_start(d, e, b, mu))
        if near is not None:
            mu, vector = near
            verified = True
    scale = matrix_scale(d, e)
    neutral = NEUTRAL * scale  # eigenvalues above -neutral count as zero, not unstable
    margin = VERIFY_RELATIVE * abs(mu) + VERIFY_SCALE * scale
    # a verified smallest eigenvalue above the margin proves the index is 0 (no count needed)
    index = 0 if verified and mu - margin > -neutral else reduced_count(d, e, b, -neutral)
    return Stability(index, mu, vector, neutral)


def classify(
    potential: Potential,
    theta: FloatArray,
    nu: FloatArray,
    *,
    eigenvalue: bool = True,
    guess: FloatArray | None = None,
) -> Stability:
    """Stability of the equilibrium ``(theta, nu)`` of ``potential`` on its constraint set.

    Examples
    --------
    The three-link chain with a pinned base buckles at ``P = k/L``:

    >>> from stiffchain.mechanics.loading import LoadCase
    >>> chain = Chain.uniform(3, stiffness=1.0, base_stiffness=0.0)
    >>> case = LoadCase("roller", force=(-1.1, 0.0), point=(3.0, 0.0))
    >>> classify(Potential(chain, case), np.zeros(3), np.zeros(1)).index
    1
    """
    d, e = potential.hessian(theta, nu)
    b = potential.constraint_rows(theta, nu)
    corner = potential.corner(theta)
    if corner.any():
        # axial springs under a held tip: the inertia of the bordered matrix with its corner;
        # the reduced eigenvalue of the angles alone is not this problem's (nan)
        neutral = NEUTRAL * matrix_scale(d, e)
        return Stability(reduced_count(d, e, b, -neutral, corner), float("nan"), None, neutral)
    b = active_rows(b, float(np.max(potential.chain.link_lengths)), potential.case.constraint_count)
    return classify_matrix(d, e, b, eigenvalue=eigenvalue, guess=guess)


@dataclass(frozen=True, eq=False)
class StabilityReport:
    """Stability of one equilibrium (the classification and the tangent stiffness).

    Attributes
    ----------
    index : int
        Negative eigenvalues of the reduced Hessian (0 = stable); eigenvalues within
        ``NEUTRAL * |H|`` of zero (a bifurcation point itself) are neutral, not counted.
    min_eigenvalue : float
        Smallest reduced-Hessian eigenvalue (metric of ``theta``).
    tangent_stiffness : float
        ``d f_x / d x`` at fixed ``y``; ``inf`` for a straight chain, which cannot
        shorten to first order.
    eigenvector : (n,) or None
        Unit eigenvector (in ``theta``) of ``min_eigenvalue`` when the Rayleigh-quotient
        path found it (a warm start for the next point of a path).
    """

    index: int
    min_eigenvalue: float
    tangent_stiffness: float
    eigenvector: FloatArray | None = None


def stability(
    chain: Chain,
    theta: FloatArray,
    force: FloatArray,
    loading: LegacyLoading,
    *,
    eigenvalue: bool = True,
    guess: FloatArray | None = None,
    stiffness: bool = True,
) -> StabilityReport:
    """Index, smallest reduced eigenvalue and tangent stiffness of an equilibrium (old loading names).

    ``force`` is the total tip force ``(fx, fy)`` (applied or reaction); the constraint set
    is that of ``loading``.  The same classification as :func:`classify`.

    Examples
    --------
    >>> chain = Chain.uniform(3, stiffness=1.0, base_stiffness=0.0)
    >>> stability(chain, np.zeros(3), np.array([-0.9, 0.0]), "roller").index
    0
    >>> stability(chain, np.zeros(3), np.array([-1.1, 0.0]), "roller").index
    1
    """
    d, e = lagrangian_hessian(chain, theta, force)
    b = active_rows(constraint_rows(chain, theta, loading), float(np.max(chain.link_lengths)))
    cls = classify_matrix(d, e, b, eigenvalue=eigenvalue, guess=guess)
    kt = tangent_stiffness(chain, theta, force) if stiffness else float("nan")
    return StabilityReport(
        index=cls.index, min_eigenvalue=cls.min_eigenvalue, tangent_stiffness=kt, eigenvector=cls.eigenvector
    )


def _inverse_start(d: FloatArray, e: FloatArray, b: FloatArray, mu: float) -> FloatArray:
    """One step of inverse iteration at a shift just below ``mu``: a start vector for it."""
    shift = mu - INVERSE_SHIFT * (abs(mu) + matrix_scale(d, e) * INVERSE_SHIFT)
    x = np.ones(d.size) + np.linspace(0.0, 1.0, d.size)
    try:
        m = b.shape[0]
        y, _ = bordered_solve(d - shift, e, b.T, b, np.zeros((m, m)), x, np.zeros(m))
    except ConvergenceError:
        return x
    return y
