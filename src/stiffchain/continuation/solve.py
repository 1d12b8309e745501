"""The front door for one equilibrium: :func:`solve_equilibrium`.

It maps the old loading names (``tip=``, ``axial_force=``, ``force=``) onto the core's
loading seam (:func:`stiffchain.mechanics.equilibrium.legacy_case`) and hands the case to
the engine, :func:`stiffchain.mechanics.equilibrium.solve_case`, which applies the load
from the unloaded chain by increments (or runs Newton from ``initial_guess``) and lowers
the energy where loading meets a bifurcation or a fold.  What it adds is the seed a
straight chain held at a point past its critical load needs: the first buckling mode of
:func:`stiffchain.critical.modes.buckling`.  Seeding an equilibrium from a buckling mode
is a continuation from the straight state, which is why the front door lives here and not
in :mod:`stiffchain.mechanics`, which knows nothing of buckling.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stiffchain.critical.modes import buckling
from stiffchain.errors import InputError
from stiffchain.linalg.threads import one_blas_thread
from stiffchain.mechanics.equilibrium import LoadingName, legacy_case, solve_case
from stiffchain.model.chain import Chain, require_rigid
from stiffchain.results import Equilibrium

__all__ = ["solve_equilibrium"]

FloatArray = NDArray[np.float64]


@one_blas_thread
def solve_equilibrium(
    chain: Chain,
    *,
    tip: ArrayLike | None = None,
    axial_force: float | None = None,
    force: ArrayLike | None = None,
    loading: LoadingName | None = None,
    initial_guess: ArrayLike | None = None,
    tol: float = 1e-12,
    max_iter: int = 50,
    analyse: bool = True,
) -> Equilibrium:
    """An equilibrium of ``chain`` under one tip loading, checked and classified.

    Parameters
    ----------
    chain
    tip : (2,), optional
        Tip position ``(x, y)`` (``loading="position"``).
    axial_force : float, optional
        ``fx`` with the tip on a roller at the unloaded tip's ``y`` (``loading="roller"``);
        compression is negative.
    force : (2,), optional
        Tip force ``(fx, fy)`` on a free tip (``loading="free"``).
    loading : {"position", "roller", "free"}, optional
        Implied by which of the three is given.
    initial_guess : (n,), optional
        Relative joint angles to start Newton from.  Without it the load is applied in
        increments from the unloaded chain (a held tip moves in polar coordinates about
        the base, so it stays within reach; a straight chain held at a point starts from
        its first buckling mode).
    tol : float
        Tolerance on the dimensionless KKT residual (the core's norm,
        :meth:`stiffchain.mechanics.loading.Potential.residual_norm`): each joint's torque
        imbalance over its own rotational stiffness ``k_i + |F| R_i`` (an angle), tip gaps
        over the total length.  Met, and followed by one last Newton correction that moves
        no link end by more than ``NewtonOptions.settled_step`` of the length, for
        ``status = 0``; the residual is reported.
    max_iter : int
        Newton iterations per increment.
    analyse : bool
        Compute the stability index, smallest reduced eigenvalue and tangent stiffness.

    Returns
    -------
    Equilibrium
        ``status = 1`` when the point converged far from its guess (maybe another branch),
        when a guess under a dead load (free tip, roller) converged to an unstable state,
        or when, without a guess, loading from the unloaded chain does not end stable.
        Then the energy is lowered from where loading ended (along the unstable mode past
        a bifurcation, e.g. a cantilever past buckling) and the stable state reached is
        returned, still at ``status = 1``: the chain buckled or snapped on the way.

    Raises
    ------
    InputError
        Unreachable tip positions, non-finite values, a loading that does not fit (e.g.
        ``axial_force=`` on a chain with ``tip="free"``: a free tip has no roller; the
        error names ``axial_force``).
    ConvergenceError
        Newton did not reach ``tol``; the message names the load and the residual.

    Examples
    --------
    The two-link chain of the paper (eq. 1) at ``q = 0.5`` of the spring:

    >>> from stiffchain.model.files import load_model
    >>> chain = load_model("paper-two-link").chain
    >>> eq = solve_equilibrium(chain, tip=(2 * np.cos(0.5), 0.0), initial_guess=[0.5, -1.0])
    >>> print(round(-eq.fx, 12), round(float(2 * 0.5 / np.sin(0.5)), 12))
    2.085829642933 2.085829642933
    """
    require_rigid(chain, "solve_equilibrium")
    load = legacy_case(chain, loading, tip=tip, axial_force=axial_force, force=force)
    mode: FloatArray | None = None
    if initial_guess is None and load.tip == "pinned" and chain.is_straight:
        try:
            mode = buckling(chain, modes=1).modes[0].joint_angles
        except InputError:  # no buckling problem (e.g. a single link): a uniform bend
            mode = None
    return solve_case(
        chain,
        load,
        initial_guess=initial_guess,
        mode=mode,
        tol=tol,
        max_iter=max_iter,
        analyse=analyse,
    )
