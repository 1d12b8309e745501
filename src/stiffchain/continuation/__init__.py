"""Path following: pseudo-arclength continuation of equilibria, events, branch switching.

The equilibria of a chain whose tip slides on the roller line ``y = y0`` form curves in
the space of ``(theta, nu, fx)`` (``nu = -fy`` the lateral reaction).  The same curve
serves both controls:

``control="dx"``
    tip shortening under displacement control (``y`` held): the points are reported
    with ``loading="position"`` and their index counts unstable directions with the tip
    held at its point;
``control="force"``
    axial force under the roller: ``loading="roller"``, the index is the one under a
    dead axial load.

The curve is traced by pseudo-arclength continuation (tangent predictor, Newton
corrector on the plane orthogonal to the tangent, adaptive step), so it passes folds in
either control.  A step is kept only if it stays on its branch as far as the tracer can see
(a short correction, a small turn of the tangent, a small change of the smallest reduced
eigenvalue); a fold or a change of index must be seen again by shorter steps before it is
believed, since a long step over a sharp knee can land on a neighbouring branch.  The
corrector stops when every joint's torque imbalance is at rounding relative to that
joint's own torques.  Requested control values are hit exactly: when a step would pass one,
the corrector's extra equation becomes ``control = value``.  Every Newton step is one
O(n) bordered solve (:func:`stiffchain.mechanics.stability.bordered_solve`) through the
:class:`ContinuationProblem` protocol.

Events (kinds of :data:`stiffchain.results.EVENT_KINDS`), found between accepted points
and refined along the path by bracketing root finders:

``bifurcation``
    the index changes while the control keeps its direction (a reduced-Hessian
    eigenvalue crosses zero; refined by :func:`scipy.optimize.brentq` on that
    eigenvalue);
``fold``
    the control turns back (refined by ``brentq`` on the control component of the
    tangent);
``stability_change``
    the point changes between stable (index 0) and unstable, at the same location as
    the bifurcation or fold that causes it;
``shape_change``
    the shape label (:mod:`stiffchain.model.shapes`) changes (refined by bisection);
``quasi_buckling``
    on a stable stretch (index 0 at the point and both neighbours), a local minimum
    ``mu*`` of the smallest reduced eigenvalue that stays above zero and is sharp:
    ``mu* <= quasi_buckling_fraction * min(peak_left, peak_right)``, the peaks being the
    largest values of that eigenvalue on the stable stretch on each side of the minimum
    (``TraceOptions.quasi_buckling_fraction`` = 0.5: the stability margin at least halves
    and comes back).  The minimum is refined by bounded Brent minimisation over the
    control.  For the paper's four-link Z chain (Table 1, case 2) the minimum is about
    0.10 against peaks 0.93 and 1.6, at ``dx = 0.160 L``, just before the tangent
    stiffness falls from about 9 to 0.15 k/L (Fig. 14); the U chain's eigenvalue
    decreases monotonically and no event is reported.

Branch switching: a straight chain bifurcates at every eigen-force ``P_i`` of
:func:`stiffchain.critical.modes.buckling`; :func:`buckled_branches` starts a branch from each
along ``+mode`` and ``-mode`` (a symmetric pitchfork: the buckled branch leaves the
straight path orthogonally to it), so no seed is needed.  At a bifurcation of a bent
chain, :func:`bifurcation_branches` leaves along the null vector of the reduced Hessian
(inverse iteration on the bordered matrix).  :func:`curve` uses the same switch to
follow the chain's history: where its path loses stability at a bifurcation it goes on
along a stable branch leaving there; where it loses stability at a fold (a snap) it
says so in ``message``.

Where the code lives (this module is the folder's public face; the modules below share
their names with each other, not with the rest of the package):

:mod:`stiffchain.mechanics.problem`
    :class:`ContinuationProblem` and :class:`RollerProblem`, the equations;
:mod:`stiffchain.continuation.tracer`
    the tracer (metric, predictor tangent, Newton corrector, classification of points) and
    its step control :class:`TraceOptions`;
:mod:`stiffchain.continuation.arclength`
    the step loop and :func:`trace_path`;
:mod:`stiffchain.continuation.events`
    event detection and refinement, quasi-buckling;
:mod:`stiffchain.continuation.branching`
    :func:`buckled_branches`, :func:`bifurcation_branches`;
:mod:`stiffchain.continuation.followed_curve`
    :func:`curve` (the chain's history) and :func:`snap_target`;
:mod:`stiffchain.continuation.solve`
    :func:`solve_equilibrium`, one equilibrium reached by loading from rest (a straight
    chain held past its critical load seeded from its first buckling mode).

Every tuning constant of path following is a field of :class:`TraceOptions` (the old
module constants ``FORCE_LIMIT``, ``QUASI_BUCKLING_FRACTION``, ... still read, with a
:class:`DeprecationWarning`, for one release).
"""

from __future__ import annotations

import warnings

from stiffchain.continuation.arclength import trace_path
from stiffchain.continuation.branching import bifurcation_branches, buckled_branches
from stiffchain.continuation.followed_curve import curve, snap_target
from stiffchain.continuation.solve import solve_equilibrium
from stiffchain.continuation.tracer import Control, TraceOptions
from stiffchain.mechanics.problem import ContinuationProblem, RollerProblem

__all__ = [
    "ContinuationProblem",
    "Control",
    "RollerProblem",
    "TraceOptions",
    "bifurcation_branches",
    "buckled_branches",
    "curve",
    "snap_target",
    "solve_equilibrium",
    "trace_path",
]

# the module constants of earlier releases and the TraceOptions field each became
_DEPRECATED_CONSTANTS = {
    "CORRECTOR_TOL": "corrector_tol",
    "MAX_CORRECTOR": "max_corrector",
    "FORCE_LIMIT": "force_limit",
    "STALL_STEPS": "stall_steps",
    "MAX_TURN": "max_turn",
    "MAX_CORRECTION": "max_correction",
    "MAX_EIGEN_CHANGE": "max_eigen_change",
    "FOLD_CONFIRM": "fold_confirm",
    "CROSSING_STEP": "crossing_step",
    "QUASI_BUCKLING_FRACTION": "quasi_buckling_fraction",
    "MAX_SWITCHES": "max_switches",
    "SNAP_STEP": "snap_step",
}


def __getattr__(name: str) -> object:
    """The deprecated module constants: the defaults of :class:`TraceOptions`, with a warning."""
    field_name = _DEPRECATED_CONSTANTS.get(name)
    if field_name is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    warnings.warn(
        f"stiffchain.continuation.{name} is deprecated and will be removed in the next release: "
        f"use stiffchain.continuation.TraceOptions().{field_name} "
        "(pass options=TraceOptions(...) to change it)",
        DeprecationWarning,
        stacklevel=2,
    )
    return getattr(TraceOptions(), field_name)
