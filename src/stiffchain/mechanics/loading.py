"""The loading seam: what acts on a chain, and the one potential of the chain under it.

Everything is in absolute link angles ``theta = cumsum(q)`` (``q`` the relative joint
angles), where the structure is plain (design notes, "General loads"):

* the **joint terms** ``1/2 sum_i k_i (theta_i - theta_{i-1} - q0_i)^2`` couple neighbours
  only: their Hessian ``D^T K D`` is tridiagonal;
* the **load terms** are one term per link: a dead force ``W_j`` acting on link ``j``'s
  direction does work ``L_j e(theta_j) . W_j`` (``e = (cos, sin)``), so its Hessian is
  diagonal.  A tip force ``F`` is ``W_j = F`` for every link (the tip is the sum of the
  links); issue 9's gravity gives each link the weight carried beyond it, a tip moment a
  linear term in ``theta_n``;
* the **tip condition** is a border of 0-3 constraint rows ``B = dc/dtheta``: none for a
  free tip, the normal of the roller line for a roller, both coordinates for a pinned tip
  (a clamped tip adds ``theta_n``).  Their multipliers ``nu`` are the reactions, with the
  sign that keeps the KKT matrix symmetric: the tip force is ``F - B_p^T nu`` (``B_p`` the
  rows as directions in the plane).

:class:`LoadCase` describes the loading (frozen data); :class:`Potential` evaluates the
energy, gradient, tridiagonal Hessian of the Lagrangian, constraint rows and values, and
the one residual norm (:meth:`Potential.residual_norm`) that every solver reports.  Issue 9
adds its loads in :meth:`Potential.link_forces` and its tip conditions in
:meth:`LoadCase.directions` and nowhere else.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stiffchain.errors import InputError
from stiffchain.model.chain import Chain, as_vector
from stiffchain.model.kinematics import relative_angles, tip_jacobian_theta, tip_position, unloaded_tip

__all__ = [
    "NEGLIGIBLE_ROW",
    "TIP_SUPPORTS",
    "LinearConstraints",
    "LoadCase",
    "Potential",
    "TipSupport",
    "active_rows",
    "constraint_rows",
    "lagrangian_hessian",
    "live_rows",
    "load_case",
    "residual_at",
]

FloatArray = NDArray[np.float64]
#: How the tip is held in one load case (``Chain.tip``, roller or free, is the model's default).
TipSupport = Literal["free", "roller", "pinned"]
TIP_SUPPORTS: tuple[str, ...] = ("free", "roller", "pinned")
LegacyLoading = Literal["position", "roller", "free"]
NEGLIGIBLE_ROW = 1e-13  # a tip row below this times the longest link vanishes (a straight chain along it)


def _frozen(values: ArrayLike, name: str, size: int | None = None) -> FloatArray:
    out = np.array(values, dtype=np.float64)
    if size is not None and out.shape != (size,):
        raise InputError(name, out.tolist(), f"must have {size} entries")
    if not np.all(np.isfinite(out)):
        raise InputError(name, out.tolist(), "must be finite")
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False, init=False)
class LoadCase:
    """What acts on a chain: the tip condition and the dead loads.

    Attributes
    ----------
    tip : {"free", "roller", "pinned"}
        ``"free"``: no constraint; ``"roller"``: the tip held on the line through ``point``
        along ``roller_angle`` (the reaction is normal to it); ``"pinned"``: the tip held at
        ``point`` (both force components are reactions).
    force : (2,)
        Dead tip force ``(fx, fy)`` in the base frame (compression ``fx < 0``).  On a
        roller only its part along the line does work; on a pinned tip it only shifts the
        reaction.
    point : (2,)
        The held point (pinned) or a point of the roller line; ignored for a free tip.
    roller_angle : float
        Direction of the roller line from the base's x axis (0: the chain's axis, so the
        roller holds ``y``).

    Examples
    --------
    >>> case = LoadCase("roller", force=(-1.0, 0.0), point=(3.0, 0.0))
    >>> case.constraint_count
    1
    """

    tip: TipSupport
    force: FloatArray
    point: FloatArray
    roller_angle: float

    def __init__(
        self,
        tip: TipSupport = "free",
        force: ArrayLike = (0.0, 0.0),
        point: ArrayLike = (0.0, 0.0),
        roller_angle: float = 0.0,
    ) -> None:
        # written out so that callers may pass any array-like; the fields hold read-only arrays
        if tip not in TIP_SUPPORTS:
            raise InputError("tip", tip, f"must be one of {', '.join(TIP_SUPPORTS)}")
        if not np.isfinite(roller_angle):
            raise InputError("roller_angle", roller_angle, "must be finite")
        object.__setattr__(self, "tip", tip)
        object.__setattr__(self, "force", _frozen(force, "force", 2))
        object.__setattr__(self, "point", _frozen(point, "point", 2))
        object.__setattr__(self, "roller_angle", float(roller_angle))

    @property
    def constraint_count(self) -> int:
        """Rows of the tip condition's border (0, 1 or 2)."""
        return int(self.directions().shape[0])

    def directions(self) -> FloatArray:
        """Unit directions ``(m, 2)`` in the plane along which the tip is held.

        The constraints are ``directions @ (p - point) = 0``; the reaction is
        ``-directions.T @ nu``.  For today's roller (``roller_angle = 0``) the one direction
        is ``(-0.0, 1.0)``: ``y`` held, exactly.
        """
        if self.tip == "pinned":
            return np.eye(2)
        if self.tip == "roller":
            a = float(self.roller_angle)
            return np.array([[-np.sin(a), np.cos(a)]])
        return np.zeros((0, 2))

    @property
    def legacy_name(self) -> LegacyLoading:
        """The ``Equilibrium.loading`` string of this case (``"position"`` for a pinned tip)."""
        return "position" if self.tip == "pinned" else self.tip


def load_case(
    chain: Chain, loading: LegacyLoading, *, tip: ArrayLike | None = None, force: ArrayLike | None = None
) -> LoadCase:
    """The :class:`LoadCase` of one of the old loading names.

    ``"position"``: tip pinned at ``tip``; ``"roller"``: tip on the line ``y = y0`` of the
    unloaded tip, dead force ``force`` (only its ``fx`` matters); ``"free"``: dead ``force``.

    >>> from stiffchain.model.chain import Chain
    >>> load_case(Chain.uniform(3), "roller", force=(-2.0, 0.0)).point.tolist()
    [3.0, 0.0]
    """
    if loading == "position":
        if tip is None:
            raise InputError("tip", None, "loading='position' needs the tip point")
        return LoadCase("pinned", point=as_vector("tip", tip, 2))
    f = np.zeros(2) if force is None else as_vector("force", force, 2)
    if loading == "roller":
        return LoadCase("roller", force=f, point=unloaded_tip(chain))
    if loading == "free":
        return LoadCase("free", force=f)
    raise InputError("loading", loading, "must be one of position, roller, free")


@dataclass(frozen=True, eq=False)
class LinearConstraints:
    """Extra linear constraints ``A theta = b`` (``A : (r, n)``, ``b : (r,)``), dimensionless.

    Fixed coordinates of an energy slice (``q_i = const`` is the row
    ``theta_i - theta_{i-1}``); their multipliers come after the tip reactions.
    """

    rows: FloatArray
    values: FloatArray

    @classmethod
    def fixed_joints(cls, n: int, joints: ArrayLike, values: ArrayLike) -> LinearConstraints:
        """Rows holding the relative angles ``q[joints] = values`` (0-based joints)."""
        idx = np.atleast_1d(np.asarray(joints, dtype=int))
        rows = np.zeros((idx.size, n))
        rows[np.arange(idx.size), idx] = 1.0
        inner = idx > 0
        rows[np.arange(idx.size)[inner], idx[inner] - 1] = -1.0
        return cls(rows, np.atleast_1d(np.asarray(values, dtype=float)))

    @property
    def count(self) -> int:
        return int(self.rows.shape[0])


@dataclass(frozen=True, eq=False)
class Potential:
    """The total potential of ``chain`` under ``case``, in absolute link angles ``theta``.

    ``V(theta) = E(D theta) - sum_j L_j e(theta_j) . W_j`` with the constraints ``c(theta)``
    of the tip condition (and of ``extra``), multipliers ``nu : (m,)``.  The Lagrangian
    ``V + nu . c`` has the gradient :meth:`gradient` and the tridiagonal Hessian
    :meth:`hessian`.

    Examples
    --------
    The straight three-link chain under a compression ``P = 1`` (k = 2):

    >>> from stiffchain.model.chain import Chain
    >>> pot = Potential(Chain.uniform(3, stiffness=2.0), LoadCase("free", force=(-1.0, 0.0)))
    >>> d, e = pot.hessian(np.zeros(3), np.zeros(0))
    >>> d.tolist(), e.tolist()
    ([3.0, 3.0, 1.0], [-2.0, -2.0])
    """

    chain: Chain
    case: LoadCase
    extra: LinearConstraints | None = None

    @property
    def n(self) -> int:
        return self.chain.n

    @property
    def m(self) -> int:
        """Number of constraints (tip rows, then extra rows) = number of multipliers."""
        return self.case.constraint_count + (self.extra.count if self.extra is not None else 0)

    # --- loads ------------------------------------------------------------------------

    def tip_force(self, nu: FloatArray) -> FloatArray:
        """Total force ``(2,)`` on the tip: the dead force plus the reactions ``-P^T nu``."""
        dirs = self.case.directions()
        force = np.array(self.case.force, dtype=np.float64)
        if dirs.shape[0]:
            force = force - dirs.T @ nu[: dirs.shape[0]]
        return force

    def link_forces(self, nu: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Components ``(wx, wy)`` of the force each link's direction works against.

        Scalars when only the tip is loaded (every link carries the tip force); ``(n,)``
        arrays once loads act along the chain (issue 9's gravity).
        """
        f = self.tip_force(nu)
        return f[0], f[1]

    # --- energy and its derivatives -----------------------------------------------------

    def strain_energy(self, theta: FloatArray) -> float:
        """``E = 1/2 sum k (q - q0)^2`` of ``q = D theta`` (:meth:`Chain.strain_energy`)."""
        return self.chain.strain_energy(relative_angles(theta))

    def energy(self, theta: FloatArray) -> float:
        """Total potential ``V = E - W . p`` of the dead loads (reactions do no work)."""
        wx, wy = self.case.force
        lengths = self.chain.link_lengths
        work = float(np.sum(lengths * (wx * np.cos(theta) + wy * np.sin(theta))))
        return self.strain_energy(theta) - work

    def gradient(self, theta: FloatArray, nu: FloatArray) -> FloatArray:
        """``dL/dtheta = D^T K (D theta - q0) - sum_j dp_j/dtheta . W_j + A^T mu``, ``(n,)``.

        Zero at an equilibrium; the tip reactions enter through :meth:`link_forces`.
        """
        chain = self.chain
        q = theta.copy()
        q[1:] -= theta[:-1]
        w = chain.joint_stiffness * (q - chain.initial_angles)
        grad = w.copy()
        grad[:-1] -= w[1:]
        wx, wy = self.link_forces(nu)
        out: FloatArray = grad - chain.link_lengths * (-np.sin(theta) * wx + np.cos(theta) * wy)
        if self.extra is not None:
            out = out + self.extra.rows.T @ nu[self.case.constraint_count :]
        return out

    def hessian(self, theta: FloatArray, nu: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Diagonal ``(n,)`` and off-diagonal ``(n-1,)`` of the Hessian of the Lagrangian.

        ``D^T K D + diag(L_j (wx_j cos theta_j + wy_j sin theta_j))``: a compression lowers
        the diagonal.  The constraints' curvature is in it through the reactions.
        """
        wx, wy = self.link_forces(nu)
        return _hessian(self.chain, theta, wx, wy)

    # --- constraints ----------------------------------------------------------------------

    def tip(self, theta: FloatArray) -> FloatArray:
        """Tip position ``(2,)`` (from the relative angles, as every solver has always formed it)."""
        return tip_position(self.chain.link_lengths, relative_angles(theta))

    def constraint_rows(self, theta: FloatArray) -> FloatArray:
        """Gradient rows ``(m, n)`` of the constraints with respect to ``theta``."""
        dirs = self.case.directions()
        if self.case.tip == "pinned":
            rows = tip_jacobian_theta(self.chain.link_lengths, theta)
        elif dirs.shape[0]:
            jac = tip_jacobian_theta(self.chain.link_lengths, theta)
            rows = dirs[:, 0:1] * jac[0] + dirs[:, 1:2] * jac[1] if dirs[0, 0] != 0.0 else jac[1:]
        else:
            rows = np.zeros((0, theta.size))
        if self.extra is not None:
            rows = np.vstack([rows, self.extra.rows])
        return np.asarray(rows, dtype=np.float64)

    def constraints(self, theta: FloatArray) -> FloatArray:
        """Constraint values ``(m,)``: tip gaps (lengths), then extra gaps (radians)."""
        dirs = self.case.directions()
        gap = self.tip(theta) - self.case.point
        if self.case.tip == "pinned":
            c = gap
        elif dirs.shape[0]:
            c = dirs @ gap if dirs[0, 0] != 0.0 else gap[1:]
        else:
            c = np.zeros(0)
        if self.extra is not None:
            c = np.concatenate([c, self.extra.rows @ theta - self.extra.values])
        return np.asarray(c, dtype=np.float64)

    # --- the one residual norm --------------------------------------------------------------

    def residual_norm(self, theta: FloatArray, nu: FloatArray) -> float:
        """The dimensionless KKT residual every solver reports: an angle error and a tip gap.

        Each joint's torque imbalance, summed directly (the spring torque minus the moment
        of the loads beyond the joint, so each carries only its own rounding), is divided by
        that joint's own stiffness against rotation ``k_i + sum_{j >= i} |W_j| L_j``
        (``k_i + |F| R_i`` for a tip force, ``R_i`` the length from joint ``i`` to the tip):
        a soft joint in a stiff chain is held to the same angle accuracy as the others.
        Tip gaps are divided by the total length; extra (angle) gaps are taken as they are.
        The largest of these is the norm.
        """
        chain = self.chain
        lengths = chain.link_lengths
        wx, wy = self.link_forces(nu)
        moment = lengths * (np.cos(theta) * wy - np.sin(theta) * wx)
        load = np.cumsum(moment[::-1])[::-1]
        imbalance = chain.joint_stiffness * (relative_angles(theta) - chain.initial_angles) - load
        mt = self.case.constraint_count
        if self.extra is not None and self.extra.count:
            push = self.extra.rows.T @ nu[mt:]
            imbalance = imbalance + np.cumsum(push[::-1])[::-1]
        if np.ndim(wx) == 0:
            stiff = chain.joint_stiffness + float(np.hypot(wx, wy)) * np.cumsum(lengths[::-1])[::-1]
        else:
            stiff = chain.joint_stiffness + np.cumsum((np.hypot(wx, wy) * lengths)[::-1])[::-1]
        angle = np.divide(np.abs(imbalance), stiff, out=np.zeros_like(imbalance), where=stiff > 0)
        angle[(stiff <= 0) & (imbalance != 0)] = np.inf
        c = self.constraints(theta)
        rc = float(np.max(np.abs(c[:mt]), initial=0.0)) / chain.total_length
        re = float(np.max(np.abs(c[mt:]), initial=0.0))
        return max(float(np.max(angle)), rc, re)


# --- the same terms for a given total tip force (the old loading names) -----------------


def lagrangian_hessian(chain: Chain, theta: FloatArray, force: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Diagonal ``(n,)`` and off-diagonal ``(n-1,)`` of the Hessian of ``V = E - F . p`` in ``theta``.

    The total tip force ``force`` (given plus reactions); the same as
    :meth:`Potential.hessian`.

    Examples
    --------
    >>> from stiffchain.model.chain import Chain
    >>> chain = Chain.uniform(3, stiffness=2.0)
    >>> d, e = lagrangian_hessian(chain, np.zeros(3), np.array([-1.0, 0.0]))
    >>> d.tolist(), e.tolist()
    ([3.0, 3.0, 1.0], [-2.0, -2.0])
    """
    return _hessian(chain, theta, force[0], force[1])


def _hessian(
    chain: Chain, theta: FloatArray, wx: float | FloatArray, wy: float | FloatArray
) -> tuple[FloatArray, FloatArray]:
    """``D^T K D`` plus the load terms ``diag(L (wx cos theta + wy sin theta))``: the one kernel."""
    k = chain.joint_stiffness
    diag = k + chain.link_lengths * (wx * np.cos(theta) + wy * np.sin(theta))
    diag[:-1] += k[1:]
    return diag, -k[1:]


_LEGACY_TIPS: dict[str, TipSupport] = {"position": "pinned", "roller": "roller", "free": "free"}


def constraint_rows(chain: Chain, theta: FloatArray, loading: LegacyLoading) -> FloatArray:
    """Gradient rows ``(m, n)`` of the constraints of an old loading name (see :func:`load_case`)."""
    if loading not in _LEGACY_TIPS:
        raise InputError("loading", loading, "must be one of position, roller, free")
    return Potential(chain, LoadCase(_LEGACY_TIPS[loading])).constraint_rows(theta)


def live_rows(b: FloatArray, length: float, tip_rows: int | None = None) -> list[int]:
    """Indices of the constraint rows that constrain to first order: the one vanishing-row rule.

    The first ``tip_rows`` rows (default all) are tip rows in length units; one whose
    largest entry is at most :data:`NEGLIGIBLE_ROW` times ``length`` (the longest link)
    vanishes: a chain straight along that direction cannot move its tip there to first
    order, so the row neither constrains the stability test nor has a finite stiffness.
    Rows past ``tip_rows`` (held joints) always count.
    """
    count = b.shape[0] if tip_rows is None else tip_rows
    return [
        i for i in range(b.shape[0]) if i >= count or float(np.max(np.abs(b[i]))) > NEGLIGIBLE_ROW * length
    ]


def active_rows(b: FloatArray, length: float, tip_rows: int | None = None) -> FloatArray:
    """The rows of ``b`` that :func:`live_rows` keeps (``b`` itself when none vanishes)."""
    keep = live_rows(b, length, tip_rows)
    return b if len(keep) == b.shape[0] else b[keep]


def residual_at(chain: Chain, theta: FloatArray, force: ArrayLike) -> float:
    """:meth:`Potential.residual_norm` of a state given by its link angles and total tip force.

    The tip is taken as held where it is, the force as its reaction: the torque part is
    then that of every tip condition with this total force (the tip gaps are zero), so a
    state gets the same residual whichever solver or closed form produced it.

    >>> from stiffchain.model.chain import Chain
    >>> residual_at(Chain.uniform(2), np.zeros(2), (-1.0, 0.0))
    0.0
    """
    theta = np.asarray(theta, dtype=np.float64)
    total = as_vector("force", force, 2)
    held = Potential(
        chain, LoadCase("pinned", point=tip_position(chain.link_lengths, relative_angles(theta)))
    )
    return held.residual_norm(theta, -total)
