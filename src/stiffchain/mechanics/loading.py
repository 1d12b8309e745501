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

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stiffchain.errors import InputError
from stiffchain.model.chain import Chain, as_vector
from stiffchain.model.kinematics import relative_angles, tip_jacobian_theta, tip_position, unloaded_tip

__all__ = [
    "LOAD_LIMIT",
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
TipSupport = Literal["free", "roller", "pinned", "clamped"]
TIP_SUPPORTS: tuple[str, ...] = ("free", "roller", "pinned", "clamped")
LegacyLoading = Literal["position", "roller", "free"]
LOAD_LIMIT = 1e150  # loads above this overflow in energies and squares (k/L of valid chains reach 1e100)
NEGLIGIBLE_ROW = 1e-13  # a tip row below this times the longest link vanishes (a straight chain along it)


def _frozen(values: ArrayLike, name: str, size: int | None = None) -> FloatArray:
    out = np.array(values, dtype=np.float64)
    if size is not None and out.shape != (size,):
        raise InputError(name, out.tolist(), f"must have {size} entries")
    if not np.isfinite(out).all():
        raise InputError(name, out.tolist(), "must be finite")
    out.setflags(write=False)
    return out


def _read_only(array: FloatArray) -> FloatArray:
    array.setflags(write=False)
    return array


_NO_MASS = _read_only(np.zeros(1))
_NO_GRAVITY = _read_only(np.zeros(2))


def _no_weight(gravity: ArrayLike) -> bool:
    """True for a gravity of two plain zeros (the default): the weightless fast path."""
    return (
        isinstance(gravity, tuple)
        and len(gravity) == 2
        and all(isinstance(v, (int, float)) and v == 0 for v in gravity)
    )


def _masses(values: ArrayLike, name: str) -> FloatArray:
    out = np.atleast_1d(np.array(values, dtype=np.float64))
    if out.ndim != 1 or out.size == 0:
        raise InputError(name, values, "must be one number or a list of numbers")
    if not np.all(np.isfinite(out)):
        raise InputError(name, out.tolist(), "must be finite")
    if np.any(out < 0):
        i = int(np.argmax(out < 0))
        raise InputError(name, out.tolist(), f"entry {i + 1} is {out[i]:g}; a mass must be zero or positive")
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False, init=False)
class LoadCase:
    """What acts on a chain: the tip condition and the dead loads, in the base frame.

    All loads (force, moment, gravity) are multiplied together by one load factor
    (:meth:`scaled`); the masses stay.

    Attributes
    ----------
    tip : {"free", "roller", "pinned", "clamped"}
        ``"free"``: no constraint; ``"roller"``: the tip held on the line through ``point``
        along ``roller_angle`` (the reaction is normal to it); ``"pinned"``: the tip held at
        ``point`` (both force components are reactions); ``"clamped"``: held at ``point``
        with the last link at the absolute angle ``tip_angle`` (a reaction moment too).
    force : (2,)
        Dead tip force ``(fx, fy)`` (compression ``fx < 0`` for a chain along ``x``).  On a
        roller only its part along the line does work; on a held tip it only shifts the
        reaction.
    moment : float
        Dead tip moment, counter-clockwise: it works on the last link's angle.
    gravity : (2,)
        Acceleration ``(gx, gy)`` acting on the masses.
    link_mass, joint_mass : (n,) or (1,)
        Mass of each link, spread uniformly along it, and point masses at the joints (joint
        1 is the base joint: its mass never moves).  One entry stands for every link/joint.
    tip_mass : float
        Payload at the tip.
    point : (2,) or None
        The held point (pinned, clamped) or a point of the roller line; ignored when free.
        None (the default): the chain's unloaded tip (:meth:`held_point`), so that a roller
        runs through it along ``roller_angle`` and a pinned or clamped tip is held where it is.
    roller_angle : float
        Direction of the roller line from the base's x axis (0: the chain's axis, so the
        roller holds ``y``).
    tip_angle : float or None
        Absolute angle of the last link held by a clamp.  None (the default): the unloaded
        chain's (:meth:`held_angle`).

    Notes
    -----
    One rule for a held tip, here, in model files and on the command line: what is not
    given is held as the unloaded chain has it, so the unloaded chain is in equilibrium at
    load factor 0 whatever its rest shape: ``point`` defaults to the unloaded tip and, for
    a clamp, ``tip_angle`` to the unloaded last link's angle ``sum(q0)``.

    Examples
    --------
    >>> case = LoadCase("roller", force=(-1.0, 0.0), point=(3.0, 0.0))
    >>> case.constraint_count
    1
    >>> LoadCase("free", gravity=(0.0, -9.81), tip_mass=2.0).link_loads(2).tolist()
    [[0.0, -19.62], [0.0, -19.62]]
    """

    tip: TipSupport
    force: FloatArray
    point: FloatArray | None
    roller_angle: float
    moment: float
    gravity: FloatArray
    link_mass: FloatArray
    joint_mass: FloatArray
    tip_mass: float
    tip_angle: float | None

    def __init__(
        self,
        tip: TipSupport = "free",
        force: ArrayLike = (0.0, 0.0),
        point: ArrayLike | None = None,
        roller_angle: float = 0.0,
        *,
        moment: float = 0.0,
        gravity: ArrayLike = (0.0, 0.0),
        link_mass: ArrayLike = 0.0,
        joint_mass: ArrayLike = 0.0,
        tip_mass: float = 0.0,
        tip_angle: float | None = None,
    ) -> None:
        # written out so that callers may pass any array-like; the fields hold read-only arrays
        if tip not in TIP_SUPPORTS:
            raise InputError("tip", tip, f"must be one of {', '.join(TIP_SUPPORTS)}")
        for name, value in (("roller_angle", roller_angle), ("moment", moment), ("tip_angle", tip_angle)):
            if value is not None and not math.isfinite(value):
                raise InputError(name, value, "must be finite")
        f = _frozen(force, "force", 2)
        weightless = _no_weight(gravity) and all(
            isinstance(v, (int, float)) and v == 0 for v in (link_mass, joint_mass, tip_mass)
        )
        if weightless:  # a tip force alone, the hot path of every solver: nothing more to check
            g, links, joints, tip_m = _NO_GRAVITY, _NO_MASS, _NO_MASS, _NO_MASS
            big = abs(float(f[0])) > LOAD_LIMIT or abs(float(f[1])) > LOAD_LIMIT
            loads: tuple[tuple[str, FloatArray], ...] = (("force", f),) if big else ()
        else:
            tip_m = _masses(tip_mass, "tip_mass")
            if tip_m.size != 1:
                raise InputError("tip_mass", tip_mass, "must be one number")
            g = _frozen(gravity, "gravity", 2)
            links, joints = _masses(link_mass, "link_mass"), _masses(joint_mass, "joint_mass")
            loads = (
                ("force", f),
                ("gravity", g),
                ("link_mass", links),
                ("joint_mass", joints),
                ("tip_mass", tip_m),
            )
            given = {"link_mass": links, "joint_mass": joints, "tip_mass": tip_m}
            massive = [name for name, values in given.items() if values.any()]
            if g.any() and not massive:
                raise InputError(
                    "gravity", g.tolist(), "acts on no mass: give link_mass, joint_mass or tip_mass"
                )
            if massive and not g.any():
                raise InputError(massive[0], given[massive[0]].tolist(), "is given but gravity is zero")
        if abs(moment) > LOAD_LIMIT:
            loads = (*loads, ("moment", np.array([moment], dtype=float)))
        for name, values in loads:
            if float(np.max(np.abs(values))) > LOAD_LIMIT:
                raise InputError(
                    name,
                    values.tolist() if values.size > 1 else float(values[0]),
                    f"is beyond {LOAD_LIMIT:g}: choose the units so that loads and their squares stay "
                    "inside the floating-point range",
                )
        fields: tuple[tuple[str, object], ...] = (
            ("tip", tip),
            ("force", f),
            ("point", None if point is None else _frozen(point, "point", 2)),
            ("roller_angle", float(roller_angle)),
            ("moment", float(moment)),
            ("gravity", g),
            ("link_mass", links),
            ("joint_mass", joints),
            ("tip_mass", float(tip_m[0])),
            ("tip_angle", None if tip_angle is None else float(tip_angle)),
        )
        for field_name, field_value in fields:
            object.__setattr__(self, field_name, field_value)

    def held_point(self, chain: Chain) -> FloatArray:
        """The held point, or the point of the roller line: ``point``, else the unloaded tip."""
        return unloaded_tip(chain) if self.point is None else self.point

    def held_angle(self, chain: Chain) -> float:
        """The clamped last link's absolute angle: ``tip_angle``, else the unloaded one (``sum(q0)``)."""
        return float(np.sum(chain.initial_angles)) if self.tip_angle is None else self.tip_angle

    def held_at(self, chain: Chain) -> LoadCase:
        """This case with the defaults of :meth:`held_point` and :meth:`held_angle` written in.

        The same equilibria; for output that states where the tip is held.  A free tip holds
        nothing, so its case is returned as it is.
        """
        if self.tip == "free":
            return self
        out = object.__new__(LoadCase)
        out.__dict__.update(self.__dict__)
        point = np.array(self.held_point(chain), dtype=np.float64)
        point.setflags(write=False)
        object.__setattr__(out, "point", point)
        if self.tip == "clamped":
            object.__setattr__(out, "tip_angle", self.held_angle(chain))
        return out

    def scaled(self, factor: float) -> LoadCase:
        """The same case with force, moment and gravity multiplied by ``factor`` (the load factor)."""
        out = object.__new__(LoadCase)
        for name in ("tip", "point", "roller_angle", "link_mass", "joint_mass", "tip_mass", "tip_angle"):
            object.__setattr__(out, name, getattr(self, name))
        force, gravity = self.force * factor, self.gravity * factor
        force.setflags(write=False)
        gravity.setflags(write=False)
        object.__setattr__(out, "force", force)
        object.__setattr__(out, "gravity", gravity)
        object.__setattr__(out, "moment", self.moment * factor)
        return out

    @property
    def has_loads(self) -> bool:
        """True when any dead load (force, moment, weight) is non-zero."""
        return bool(self.force.any() or self.moment != 0.0 or self.gravity.any())

    @property
    def distributed(self) -> bool:
        """True when loads act along the chain (gravity), not at the tip alone."""
        return bool(self.gravity.any())

    def masses(self, n: int) -> tuple[FloatArray, FloatArray]:
        """The link and joint masses ``(n,)`` each, one given entry broadcast to every link/joint."""
        out = []
        for name, values in (("link_mass", self.link_mass), ("joint_mass", self.joint_mass)):
            if values.size == 1:
                out.append(np.full(n, values[0]))
            elif values.size == n:
                out.append(np.array(values))
            else:
                per = "link" if name == "link_mass" else "joint"
                raise InputError(name, values.tolist(), f"must have 1 or {n} entries, one per {per}")
        return out[0], out[1]

    def link_loads(self, n: int) -> FloatArray:
        """The dead force ``W_j`` each link's vector works against, ``(n, 2)``.

        The tip force plus the weight carried beyond the link's start:
        ``W_j = F + g (m_j / 2 + sum_{i > j} (m_i + M_i) + M_tip)`` (``M_i`` the mass at
        joint ``i``, which sits at the start of link ``i``): the potential of the dead loads
        is ``-sum_j W_j . (L_j + s_j) e(theta_j)`` (design notes, "General loads").
        """
        out = np.tile(self.force, (n, 1))
        if self.distributed:
            links, joints = self.masses(n)
            beyond = np.cumsum((links + joints)[::-1])[::-1]  # sum_{i >= j}
            carried = beyond - joints - 0.5 * links + self.tip_mass
            out += carried[:, None] * self.gravity[None, :]
        return out

    @property
    def position_rows(self) -> int:
        """Constraint rows on the tip position (0, 1 or 2)."""
        return int(self.directions().shape[0])

    @property
    def constraint_count(self) -> int:
        """Rows of the tip condition's border (0 free, 1 roller, 2 pinned, 3 clamped)."""
        return self.position_rows + (1 if self.tip == "clamped" else 0)

    def directions(self) -> FloatArray:
        """Unit directions ``(m, 2)`` in the plane along which the tip position is held.

        The constraints are ``directions @ (p - point) = 0``; the reaction is
        ``-directions.T @ nu``.  For today's roller (``roller_angle = 0``) the one direction
        is ``(-0.0, 1.0)``: ``y`` held, exactly.
        """
        if self.tip in ("pinned", "clamped"):
            return np.eye(2)
        if self.tip == "roller":
            a = float(self.roller_angle)
            return np.array([[-np.sin(a), np.cos(a)]])
        return np.zeros((0, 2))

    @property
    def legacy_name(self) -> LegacyLoading:
        """The ``Equilibrium.loading`` string of this case (``"position"`` for a held tip)."""
        if self.tip == "clamped":
            raise InputError("tip", self.tip, "a clamped tip has no Equilibrium.loading name")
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


Loads = tuple[float | FloatArray, float | FloatArray]


def _dead_loads(case: LoadCase, n: int) -> Loads:
    """The dead link loads ``(wx, wy)``: scalars for a tip force alone, ``(n,)`` arrays with weight."""
    if case.distributed:
        w = case.link_loads(n)
        return np.ascontiguousarray(w[:, 0]), np.ascontiguousarray(w[:, 1])
    return float(case.force[0]), float(case.force[1])


@dataclass(frozen=True, eq=False)
class Potential:
    """The total potential of ``chain`` under ``case``, in absolute link angles ``theta``.

    ``V = E(D theta) + 1/2 sum_j a_j s_j^2 - sum_j (L_j + s_j) e(theta_j) . W_j - m theta_n``
    with the constraints ``c`` of the tip condition (and of ``extra``), multipliers
    ``nu : (m,)``.  The Lagrangian ``V + nu . c`` has the gradient :meth:`gradient` and the
    tridiagonal Hessian :meth:`hessian`.

    Axial springs (``chain.axial_stiffness`` finite) are eliminated exactly: link ``j``
    stretches by ``s_j = e_j . w_j / a_j`` under the force ``w_j`` it carries (dead loads
    and tip reactions, :meth:`link_forces`), so the unknowns stay the link angles and every
    matrix stays tridiagonal.  The price is that the tip position depends on the reactions:
    the KKT matrix gets the corner block :meth:`corner` (``-sum_j R e_j e_j^T R^T / a_j``),
    and, since the eliminated extensions are positive definite, the stability index is still
    the inertia count of that bordered matrix.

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
    dead: Loads = field(init=False, repr=False)
    flexibility: FloatArray | None = field(init=False, repr=False)  # 1 / a_j, None when rigid

    def __post_init__(self) -> None:
        object.__setattr__(self, "dead", _dead_loads(self.case, self.chain.n))
        rigid = self.chain.axially_rigid
        object.__setattr__(self, "flexibility", None if rigid else 1.0 / self.chain.axial_stiffness)

    @cached_property
    def point(self) -> FloatArray:
        """The case's held point (or roller point) for this chain: given, or the unloaded tip."""
        return self.case.held_point(self.chain)

    @cached_property
    def angle(self) -> float:
        """The clamped last link's angle for this chain: given, or the unloaded one."""
        return self.case.held_angle(self.chain)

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

    def reaction_moment(self, nu: FloatArray) -> float:
        """The clamp's reaction moment on the tip (0 unless the tip is clamped)."""
        return -float(nu[self.case.position_rows]) if self.case.tip == "clamped" else 0.0

    def link_forces(self, nu: FloatArray) -> Loads:
        """Components ``(wx, wy)`` of the force each link's vector works against.

        The dead loads (:meth:`LoadCase.link_loads`) plus the tip reactions: scalars when
        only the tip is loaded, ``(n,)`` arrays once weight acts along the chain.
        """
        wx, wy = self.dead
        dirs = self.case.directions()
        if dirs.shape[0]:
            rx, ry = dirs.T @ nu[: dirs.shape[0]]
            return wx - float(rx), wy - float(ry)
        return wx, wy

    def extensions(self, theta: FloatArray, nu: FloatArray | None = None) -> FloatArray:
        """Axial extensions ``s_j = e_j . w_j / a_j`` at ``(theta, nu)`` (zeros when rigid).

        ``nu`` None: no reactions (a free tip's, or the dead loads alone).
        """
        if self.flexibility is None:
            return np.zeros(theta.size)
        wx, wy = self.link_forces(np.zeros(self.m) if nu is None else nu)
        out: FloatArray = self.flexibility * (np.cos(theta) * wx + np.sin(theta) * wy)
        return out

    def _arms(self, theta: FloatArray, nu: FloatArray | None) -> FloatArray:
        """``L_j + s_j``: the links' lengths as loaded."""
        if self.flexibility is None:
            return self.chain.link_lengths
        return self.chain.link_lengths + self.extensions(theta, nu)

    # --- energy and its derivatives -----------------------------------------------------

    def strain_energy(self, theta: FloatArray) -> float:
        """``E = 1/2 sum k (q - q0)^2`` of ``q = D theta`` (:meth:`Chain.strain_energy`)."""
        return self.chain.strain_energy(relative_angles(theta))

    def energy(self, theta: FloatArray, nu: FloatArray | None = None) -> float:
        """Total potential ``V``: strain energy minus the work of the dead loads (reactions do none).

        With axial springs the extensions are those at ``(theta, nu)``.
        """
        wx, wy = self.dead
        arms = self._arms(theta, nu)
        work = float(np.sum(arms * (wx * np.cos(theta) + wy * np.sin(theta))))
        value = self.strain_energy(theta) - work - self.case.moment * float(theta[-1])
        if self.flexibility is not None:
            s = arms - self.chain.link_lengths
            value += 0.5 * float(np.sum(s * s / self.flexibility))
        return value

    def gradient(self, theta: FloatArray, nu: FloatArray) -> FloatArray:
        """``dL/dtheta``: joint torques minus the moments of the link forces, ``(n,)``.

        ``D^T K (D theta - q0) - (L + s) e' . w - m e_n`` plus the clamp's and the extra
        rows' multipliers; zero at an equilibrium.
        """
        chain = self.chain
        q = theta.copy()
        q[1:] -= theta[:-1]
        w = chain.joint_stiffness * (q - chain.initial_angles)
        grad = w.copy()
        grad[:-1] -= w[1:]
        wx, wy = self.link_forces(nu)
        out: FloatArray = grad - self._arms(theta, nu) * (-np.sin(theta) * wx + np.cos(theta) * wy)
        out[-1] -= self.case.moment
        if self.case.tip == "clamped":
            out[-1] += nu[self.case.position_rows]
        if self.extra is not None:
            out = out + self.extra.rows.T @ nu[self.case.constraint_count :]
        return out

    def hessian(self, theta: FloatArray, nu: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Diagonal ``(n,)`` and off-diagonal ``(n-1,)`` of the Hessian of the Lagrangian.

        ``D^T K D + diag((L + s) e . w - (e' . w)^2 / a)``: a compression lowers the
        diagonal, and so does an axial spring.  The constraints' curvature is in it through
        the reactions.
        """
        wx, wy = self.link_forces(nu)
        if self.flexibility is None:
            return _hessian(self.chain, theta, wx, wy)
        c, s = np.cos(theta), np.sin(theta)
        k = self.chain.joint_stiffness
        across = -s * wx + c * wy
        diag = k + self._arms(theta, nu) * (c * wx + s * wy) - self.flexibility * across * across
        diag[:-1] += k[1:]
        return diag, -k[1:]

    def load_derivative(
        self, theta: FloatArray, nu: FloatArray, pattern: LoadCase | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """``d(gradient)/dt`` and ``d(constraints)/dt`` as the dead loads grow by ``t * pattern``.

        ``pattern`` defaults to this case's own loads.  For the family
        ``Potential(chain, base.scaled(lam))`` the derivative in ``lam`` is
        ``load_derivative(theta, nu, base)``: the column a continuation in the load factor
        borders its matrix with.
        """
        pattern = self.case if pattern is None else pattern
        px, py = _dead_loads(pattern, self.chain.n)
        c, s = np.cos(theta), np.sin(theta)
        along, across = c * px + s * py, -s * px + c * py
        arms = self._arms(theta, nu)
        dg: FloatArray = -arms * across
        if self.flexibility is not None:
            wx, wy = self.link_forces(nu)
            dg = dg - self.flexibility * along * (-s * wx + c * wy)
        dg[-1] -= pattern.moment
        dc = np.zeros(self.m)
        rows = self.case.position_rows
        if self.flexibility is not None and rows:
            ds = self.flexibility * along
            dtip = np.array([np.dot(ds, c), np.dot(ds, s)])
            dc[:rows] = self.case.directions() @ dtip
        return np.asarray(dg, dtype=np.float64), dc

    # --- the tip and the constraints --------------------------------------------------------

    def tip(self, theta: FloatArray, nu: FloatArray | None = None) -> FloatArray:
        """Tip position ``(2,)``, the links stretched as at ``(theta, nu)`` if they are elastic."""
        if self.flexibility is None:
            # from the relative angles, as every solver has always formed it
            return tip_position(self.chain.link_lengths, relative_angles(theta))
        arms = self._arms(theta, nu)
        return np.array([np.dot(arms, np.cos(theta)), np.dot(arms, np.sin(theta))])

    def tip_angle(self, theta: FloatArray) -> float:
        """Absolute angle of the last link (the tip's orientation)."""
        return float(theta[-1])

    def tip_rows(
        self, theta: FloatArray, nu: FloatArray | None = None, orientation: bool = False
    ) -> FloatArray:
        """The tip Jacobian ``(2, n)`` (``(3, n)`` with the orientation row ``e_n``).

        With axial springs column ``j`` is ``(L_j + s_j) e'_j + e_j (e'_j . w_j) / a_j``:
        turning a link also changes the force along it, hence its length.
        """
        if self.flexibility is None:
            jac = tip_jacobian_theta(self.chain.link_lengths, theta)
        else:
            c, s = np.cos(theta), np.sin(theta)
            wx, wy = self.link_forces(np.zeros(self.m) if nu is None else nu)
            arms, turn = self._arms(theta, nu), self.flexibility * (-s * wx + c * wy)
            jac = np.vstack([-arms * s + c * turn, arms * c + s * turn])
        if orientation:
            last = np.zeros((1, theta.size))
            last[0, -1] = 1.0
            jac = np.vstack([jac, last])
        return np.asarray(jac, dtype=np.float64)

    def tip_corner(self, theta: FloatArray, orientation: bool = False) -> FloatArray:
        """``-sum_j e_j e_j^T / a_j`` (padded to 3 x 3 with ``orientation``): zero when rigid.

        The corner of the bordered matrix ``[[H, J^T], [J, corner]]`` that prescribes the tip:
        the compliance of the axial springs, which the tip has whatever the angles do.
        """
        size = 3 if orientation else 2
        out = np.zeros((size, size))
        if self.flexibility is not None:
            c, s = np.cos(theta), np.sin(theta)
            f = self.flexibility
            out[:2, :2] = -np.array(
                [[np.dot(f, c * c), np.dot(f, c * s)], [np.dot(f, c * s), np.dot(f, s * s)]]
            )
        return out

    def constraint_rows(self, theta: FloatArray, nu: FloatArray | None = None) -> FloatArray:
        """Gradient rows ``(m, n)`` of the constraints with respect to ``theta``."""
        dirs = self.case.directions()
        if dirs.shape[0] == 2:
            rows = self.tip_rows(theta, nu)
        elif dirs.shape[0]:
            jac = self.tip_rows(theta, nu)
            rows = dirs[:, 0:1] * jac[0] + dirs[:, 1:2] * jac[1] if dirs[0, 0] != 0.0 else jac[1:]
        else:
            rows = np.zeros((0, theta.size))
        if self.case.tip == "clamped":
            last = np.zeros((1, theta.size))
            last[0, -1] = 1.0
            rows = np.vstack([rows, last])
        if self.extra is not None:
            rows = np.vstack([rows, self.extra.rows])
        return np.asarray(rows, dtype=np.float64)

    def constraints(self, theta: FloatArray, nu: FloatArray | None = None) -> FloatArray:
        """Constraint values ``(m,)``: tip gaps (lengths), then the clamp's and extra gaps (radians)."""
        dirs = self.case.directions()
        gap = self.tip(theta, nu) - self.point
        if dirs.shape[0] == 2:
            c = gap
        elif dirs.shape[0]:
            c = dirs @ gap if dirs[0, 0] != 0.0 else gap[1:]
        else:
            c = np.zeros(0)
        if self.case.tip == "clamped":
            c = np.append(c, float(theta[-1]) - self.angle)
        if self.extra is not None:
            c = np.concatenate([c, self.extra.rows @ theta - self.extra.values])
        return np.asarray(c, dtype=np.float64)

    def corner(self, theta: FloatArray) -> FloatArray:
        """The ``(m, m)`` corner of the KKT matrix ``[[H, B^T], [B, corner]]``: zero when rigid.

        ``d(constraints)/d nu``: with axial springs a reaction stretches the links, so it
        moves the tip (``R (tip_corner) R^T`` on the position rows).
        """
        out = np.zeros((self.m, self.m))
        rows = self.case.position_rows
        if self.flexibility is not None and rows:
            dirs = self.case.directions()
            out[:rows, :rows] = dirs @ self.tip_corner(theta) @ dirs.T
        return out

    # --- the one residual norm --------------------------------------------------------------

    def residual_norm(self, theta: FloatArray, nu: FloatArray) -> float:
        """The dimensionless KKT residual every solver reports: an angle error and a tip gap.

        Each joint's torque imbalance, summed directly (the spring torque minus the moment
        of the loads beyond the joint, so each carries only its own rounding), is divided by
        that joint's own stiffness against rotation ``k_i + sum_{j >= i} |w_j| (L_j + s_j)``
        (``k_i + |F| R_i`` for a tip force, ``R_i`` the length from joint ``i`` to the tip;
        ``|w_j|`` is the size of the dead load plus that of the tip reaction, which a held
        tip may cancel; a tip moment and a clamp's reaction moment add their sizes): a soft
        joint in a stiff chain is held to the same angle accuracy as the others.  Tip gaps are divided by the
        total length; angle gaps (clamp, extra rows) are taken as they are.  The largest of
        these is the norm.
        """
        chain = self.chain
        arms = self._arms(theta, nu)
        wx, wy = self.link_forces(nu)
        moment = arms * (np.cos(theta) * wy - np.sin(theta) * wx)
        load = np.cumsum(moment[::-1])[::-1]
        imbalance = chain.joint_stiffness * (relative_angles(theta) - chain.initial_angles) - load
        end = self.reaction_moment(nu) + self.case.moment
        imbalance = imbalance - end
        mt = self.case.constraint_count
        if self.extra is not None and self.extra.count:
            push = self.extra.rows.T @ nu[mt:]
            imbalance = imbalance + np.cumsum(push[::-1])[::-1]
        # the sizes of the dead loads and of the reactions, not of their sum: where a held tip
        # carries the load (a pinned tip under a tip force) the sum vanishes, and so did the
        # stiffness of a passive joint (its angle error was rounding / rounding)
        dead_x, dead_y = self.dead
        size = np.hypot(dead_x, dead_y)
        dirs = self.case.directions()
        if dirs.shape[0]:
            size = size + float(np.hypot(*(dirs.T @ nu[: dirs.shape[0]])))
        if np.ndim(size) == 0:
            stiff = chain.joint_stiffness + float(size) * np.cumsum(arms[::-1])[::-1]
        else:
            stiff = chain.joint_stiffness + np.cumsum((size * arms)[::-1])[::-1]
        stiff = stiff + abs(self.reaction_moment(nu)) + abs(self.case.moment)
        angle = np.divide(np.abs(imbalance), stiff, out=np.zeros_like(imbalance), where=stiff > 0)
        angle[(stiff <= 0) & (imbalance != 0)] = np.inf
        c = self.constraints(theta, nu)
        rows = self.case.position_rows
        rc = float(np.max(np.abs(c[:rows]), initial=0.0)) / chain.total_length
        re = float(np.max(np.abs(c[rows:]), initial=0.0))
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


def live_rows(
    b: FloatArray, length: float, tip_rows: int | None = None, largest: Sequence[float] | None = None
) -> list[int]:
    """Indices of the constraint rows that constrain to first order: the one vanishing-row rule.

    The first ``tip_rows`` rows (default all) are tip rows in length units; one whose
    largest entry is at most :data:`NEGLIGIBLE_ROW` times ``length`` (the longest link)
    vanishes: a chain straight along that direction cannot move its tip there to first
    order, so the row neither constrains the stability test nor has a finite stiffness.
    Rows past ``tip_rows`` (held joints) always count.  ``largest``: each row's largest
    absolute entry, when the caller has it already (a pass over the links saved).
    """
    count = b.shape[0] if tip_rows is None else tip_rows
    sizes = [float(np.max(np.abs(row))) for row in b[:count]] if largest is None else largest
    return [i for i in range(b.shape[0]) if i >= count or float(sizes[i]) > NEGLIGIBLE_ROW * length]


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
