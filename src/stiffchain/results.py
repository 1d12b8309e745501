"""Data shared by the equilibrium solver, path following, equilibrium search and plots.

Conventions (docs/conventions.md states the same):

- ``joint_angles`` ``q : (n,)`` are relative joint angles; ``theta = cumsum(q)``.
- The strain energy is ``E(q) = 1/2 sum_i k_i (q_i - q0_i)^2``, ``q0`` the chain's
  ``initial_angles``.
- ``force = (fx, fy)`` is the force applied *to* the tip, in the base frame; a
  compressive axial load has ``fx < 0``.  Equilibrium: ``grad E(q) = J(q)^T force``
  with ``J = dp/dq``.
- ``(x0, y0)`` is the unloaded tip (from ``q0``); ``dx = x0 - x`` is the shortening,
  ``dy = y - y0``.
- ``index`` counts the negative eigenvalues of the Hessian of the total potential on the
  constraint set of the loading (0 = stable); ``min_eigenvalue`` is the smallest of them.
- ``tangent_stiffness`` is ``d fx / d x`` along the path of the loading (for the tip held
  at a point or on a roller: at fixed ``y``); positive when the chain resists shortening.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from enum import IntEnum
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from stiffchain.model.chain import Chain
from stiffchain.model.kinematics import unloaded_tip
from stiffchain.model.shapes import shape_label, sign_pattern

__all__ = [
    "EVENT_KINDS",
    "LOAD_EVENT_KINDS",
    "Branch",
    "CartesianStiffness",
    "Equilibrium",
    "Event",
    "LoadEvent",
    "LoadPath",
    "LoadedState",
    "Loading",
    "Outcome",
    "Status",
    "deprecated_name",
]

FloatArray = NDArray[np.float64]
SIGNS_SHOWN = 24  # characters of a sign pattern a one-line repr shows (an ellipsis marks the cut)
Loading = Literal["position", "roller", "free"]
EventKind = Literal["bifurcation", "fold", "stability_change", "shape_change", "quasi_buckling", "jump"]
EVENT_KINDS: tuple[str, ...] = (
    "bifurcation",
    "fold",
    "stability_change",
    "shape_change",
    "quasi_buckling",
    "jump",
)


class Status(IntEnum):
    """The status of every result of stiffchain; ``0`` is a promise that every check passed.

    ======  ===========  =================================================================
    value   name         meaning
    ======  ===========  =================================================================
    0       SUCCESS      converged, completed or resolved, and every check passed
    1       UNCERTAIN    an answer is given but a check did not pass: ``message`` says which
                         (far from the guess, so possibly another branch; a mode above the
                         residual limit; a path that stopped short of its end; a search that
                         may have missed an equilibrium)
    2       TURNED_BACK  a path traced as far as its branch goes: the branch turned back
                         past its start, or it locks up (the tip force passes the trace's
                         ``force_limit`` times the force scale near full extension), so it
                         never reaches the requested end (``message`` says where); the
                         points are checked, the end was not reached
    ======  ===========  =================================================================
    """

    SUCCESS = 0
    UNCERTAIN = 1
    TURNED_BACK = 2


class Outcome:
    """What every result offers beside its numbers: ``status``, ``message`` and ``success``.

    The result contract of stiffchain: every result type derives from this class and has a
    ``status`` (:class:`Status`), a ``message`` saying what the method has to say, and
    :attr:`success`.  Results are frozen dataclasses; those that hold arrays compare by
    identity (``eq=False``: ``a == a``, hashable) and print as a one-line summary.
    """

    status: Status
    message: str

    @property
    def success(self) -> bool:
        """True when ``status`` is :attr:`Status.SUCCESS`."""
        return self.status == Status.SUCCESS


def deprecated_name(owner: str, old: str, new: str) -> None:
    """Warn that ``owner.old`` is now ``owner.new`` (old names work for one more release)."""
    warnings.warn(
        f"{owner}.{old} is deprecated and will be removed in the next release: use {owner}.{new}",
        DeprecationWarning,
        stacklevel=3,
    )


def _as_status(result: Outcome) -> None:
    """Store ``result.status`` as a :class:`Status` (solvers may pass a plain 0 or 1)."""
    object.__setattr__(result, "status", Status(result.status))


@dataclass(frozen=True, eq=False)
class Equilibrium(Outcome):
    """One checked equilibrium of a chain under a tip loading.

    Attributes
    ----------
    chain : Chain
    joint_angles : (n,)
        Relative joint angles ``q``.
    tip : (2,)
        Tip position ``(x, y)``.
    force : (2,)
        Force ``(fx, fy)`` applied to the tip (given, or the reaction of the constraint).
    loading : {"position", "roller", "free"}
        Tip held at a point, tip on a roller (``y`` held) under an axial force, tip free.
    residual : float
        Infinity norm of the equilibrium (KKT) residual reached, relative to the joint
        torque scale.
    index : int
        Unstable directions of the energy on the constraint set (0 = stable).
    min_eigenvalue : float
        Smallest eigenvalue of the reduced Hessian (``nan`` if not computed).
    tangent_stiffness : float
        ``d fx / d x`` at fixed ``y`` (``nan`` if not computed): ``stiffness_matrix[0, 0]``.
    status : Status
        ``SUCCESS`` = converged near the starting guess; ``UNCERTAIN`` = converged, but far
        from the guess (possibly on another branch: ``message`` says how far).
    message : str
        What the solver has to say about this point.
    stiffness_matrix : (2, 2) or None
        The loaded Cartesian stiffness ``d(applied tip force)/d(tip position)``, the tip
        free to rotate (:func:`~stiffchain.mechanics.stiffness.cartesian_stiffness`); ``inf``
        on the diagonal along which a straight chain cannot move its tip; None if not computed.
    """

    chain: Chain
    joint_angles: FloatArray
    tip: FloatArray
    force: FloatArray
    loading: Loading
    residual: float
    index: int
    min_eigenvalue: float = float("nan")
    tangent_stiffness: float = float("nan")
    status: Status = Status.SUCCESS
    message: str = "converged"
    stiffness_matrix: FloatArray | None = None

    def __post_init__(self) -> None:
        _as_status(self)

    def __repr__(self) -> str:
        """One line: where, what force, how stable (the chain and arrays are left out)."""
        return (
            f"Equilibrium(n={self.chain.n}, loading={self.loading!r}, dx={_g(self.dx)}, "
            f"dy={_g(self.dy)}, fx={_g(self.fx)}, fy={_g(self.fy)}, index={self.index}, "
            f"shape={self.shape!r}, signs={_short(self.sign_pattern, SIGNS_SHOWN)!r}, "
            f"residual={self.residual:.2g}, status={int(self.status)})"
        )

    @property
    def stable(self) -> bool:
        """True when no direction lowers the energy (``index == 0``)."""
        return self.index == 0

    @property
    def dx(self) -> float:
        """Tip shortening ``x0 - x``."""
        return float(unloaded_tip(self.chain)[0] - self.tip[0])

    @property
    def dy(self) -> float:
        """Lateral tip displacement ``y - y0``."""
        return float(self.tip[1] - unloaded_tip(self.chain)[1])

    @property
    def fx(self) -> float:
        """Axial tip force (negative = compression)."""
        return float(self.force[0])

    @property
    def fy(self) -> float:
        """Lateral tip force."""
        return float(self.force[1])

    @property
    def link_angles(self) -> FloatArray:
        """Absolute link directions ``theta = cumsum(q)``."""
        return np.cumsum(self.joint_angles)

    @property
    def shape(self) -> str:
        """Shape label (:mod:`stiffchain.model.shapes`) of the lateral joint deflections."""
        from stiffchain.model.kinematics import joint_positions

        points = joint_positions(self.chain.link_lengths, self.joint_angles)
        interior = points[1:-1] if self.chain.tip == "roller" or self.loading != "free" else points[1:]
        return shape_label(_lateral(points, interior))

    @property
    def sign_pattern(self) -> str:
        """Signs of the joint angles, e.g. ``"-+-+"``: the paper's way of naming a shape."""
        return sign_pattern(self.joint_angles)

    def to_dict(self) -> dict[str, object]:
        """Plain data for JSON and CSV output."""
        return {
            "dx": self.dx,
            "dy": self.dy,
            "fx": self.fx,
            "fy": self.fy,
            "joint_angles": self.joint_angles.tolist(),
            "index": self.index,
            "stable": self.stable,
            "tangent_stiffness": self.tangent_stiffness,
            "stiffness_matrix": _plain(self.stiffness_matrix),
            "min_eigenvalue": self.min_eigenvalue,
            "shape": self.shape,
            "sign_pattern": self.sign_pattern,
            "residual": self.residual,
            "loading": self.loading,
        }


def _g(value: float) -> str:
    """A float in six significant digits, no negative zero (for the one-line reprs)."""
    return f"{float(value) + 0.0:.6g}"


def _short(text: str, limit: int = 80) -> str:
    """``text`` cut to ``limit`` characters (an ellipsis marks the cut)."""
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _lateral(points: FloatArray, interior: FloatArray) -> FloatArray:
    """Signed distances of ``interior`` joints from the base-tip line (the chain's axis)."""
    chord = points[-1] - points[0]
    length = float(np.hypot(*chord))
    if length < 1e-12:
        chord, length = np.array([1.0, 0.0]), 1.0
    normal = np.array([-chord[1], chord[0]]) / length
    return np.asarray((interior - points[0]) @ normal, dtype=float)


@dataclass(frozen=True, eq=False)
class Event(Outcome):
    """Something that happens on a path, located and refined.

    ``kind`` is one of :data:`EVENT_KINDS`; ``dx`` and ``fx`` locate it; ``point`` is the
    refined equilibrium there (for a ``jump``: the point jumped from); ``detail`` says
    what changed, e.g. ``"index 0 -> 1"`` or ``"U -> Z"``; ``target`` is the point jumped
    to (``jump`` only); ``status`` is ``UNCERTAIN`` when the refinement did not converge
    (``message`` says so and the location is the best bracket end).
    """

    kind: EventKind
    dx: float
    fx: float
    point: Equilibrium | None = None
    detail: str = ""
    target: Equilibrium | None = None
    status: Status = Status.SUCCESS
    message: str = "located"

    def __post_init__(self) -> None:
        _as_status(self)

    def __repr__(self) -> str:
        """One line: kind, where, what changed (and the status when it is not a success)."""
        doubt = "" if self.success else f", status={int(self.status)}, message={_short(self.message)!r}"
        return f"Event({self.kind!r}, dx={_g(self.dx)}, fx={_g(self.fx)}, detail={self.detail!r}{doubt})"

    def to_dict(self) -> dict[str, object]:
        """Plain data for JSON output."""
        return {"kind": self.kind, "dx": self.dx, "fx": self.fx, "detail": self.detail}


@dataclass(frozen=True, eq=False)
class Branch(Outcome):
    """A path of equilibria, in the order traced, with its events.

    Attributes
    ----------
    points : tuple of Equilibrium
        In the order traced.
    events : tuple of Event
    label : str
        Names it (e.g. ``"U+"``, ``"straight"``, ``"global minimum"``).
    mode : int or None
        The buckling mode it started from (1-based), ``None`` otherwise; ``sign`` the sign
        of that mode.
    status : Status
        ``SUCCESS`` = traced to the end; otherwise ``message`` says why not.
    steps, newton_iterations : int
        Work counts.
    targets : tuple of int
        Indices into ``points`` of the requested control values, hit exactly
        (:func:`stiffchain.continuation.trace_path`); empty when none were asked for.
    trace : tuple of Branch
        For a followed history (:func:`stiffchain.continuation.curve`): every branch traced
        on the way, in order; empty otherwise.
    """

    points: tuple[Equilibrium, ...]
    events: tuple[Event, ...] = ()
    label: str = ""
    mode: int | None = None
    sign: int = 0
    status: Status = Status.SUCCESS
    message: str = "completed"
    steps: int = 0
    newton_iterations: int = 0
    targets: tuple[int, ...] = ()
    trace: tuple[Branch, ...] = ()

    def __post_init__(self) -> None:
        _as_status(self)

    @property
    def extra(self) -> dict[str, object]:
        """Deprecated: ``{"targets": ..., "trace": ...}``; use :attr:`targets` and :attr:`trace`."""
        deprecated_name("Branch", "extra", "targets / Branch.trace")
        out: dict[str, object] = {}
        if self.targets:
            out["targets"] = list(self.targets)
        if self.trace:
            out["trace"] = self.trace
        return out

    def __repr__(self) -> str:
        """One line: label, how many points over which shortenings, the events, the status."""
        span = (
            f", dx {_g(min(p.dx for p in self.points))} to {_g(max(p.dx for p in self.points))}"
            if self.points
            else ""
        )
        kinds = ", ".join(e.kind for e in self.events) or "none"
        return (
            f"Branch({self.label!r}, {len(self.points)} points{span}, events: {kinds}, "
            f"status={int(self.status)}, message={_short(self.message)!r})"
        )

    def array(self, name: str) -> FloatArray:
        """One attribute of every point as an array, e.g. ``branch.array("fx")``."""
        return np.array([getattr(p, name) for p in self.points], dtype=float)

    @property
    def max_residual(self) -> float:
        """Largest residual over the points."""
        return max((p.residual for p in self.points), default=0.0)

    def to_dict(self) -> dict[str, object]:
        """Plain data for JSON output."""
        return {
            "label": self.label,
            "mode": self.mode,
            "sign": self.sign,
            "status": int(self.status),
            "message": self.message,
            "points": [p.to_dict() for p in self.points],
            "events": [e.to_dict() for e in self.events],
        }


def _plain(matrix: FloatArray | None) -> list[list[float | None]] | None:
    """A matrix as JSON-ready lists: ``None`` for the matrix when absent and for non-finite entries."""
    if matrix is None:
        return None
    return [[float(v) if np.isfinite(v) else None for v in row] for row in np.asarray(matrix)]


@dataclass(frozen=True, eq=False)
class CartesianStiffness:
    """The loaded stiffness of the tip at one equilibrium (``d(applied tip force)/d(tip position)``).

    Attributes
    ----------
    matrix : (2, 2)
        Over the tip position, the tip free to rotate.  ``inf`` on the diagonal of a
        direction the chain cannot move its tip in to first order (a straight chain along
        its axis, without axial springs).
    matrix_3 : (3, 3)
        Over ``(x, y, tip angle)``: force and moment.
    compliance, compliance_3 : (2, 2), (3, 3) or None
        Their inverses, ``J H^{-1} J^T`` (plus the axial springs' compliance); None where the
        Hessian is singular (at a bifurcation), never a huge number.
    elastic : (2, 2)
        The same stiffness of the springs alone at the same pose (``(J K^{-1} J^T)^{-1}``).
    geometric : (2, 2)
        ``matrix - elastic``: the part the loads add (negative under compression).
    principal_stiffness : (2,)
        Eigenvalues of ``matrix``, ascending.
    principal_directions : (2, 2)
        Their unit eigenvectors as columns: column 0 is the weakest direction.
    """

    matrix: FloatArray
    matrix_3: FloatArray
    compliance: FloatArray | None
    compliance_3: FloatArray | None
    elastic: FloatArray
    geometric: FloatArray
    principal_stiffness: FloatArray
    principal_directions: FloatArray

    @property
    def weakest_direction(self) -> FloatArray:
        """The unit direction of the smallest principal stiffness."""
        return np.asarray(self.principal_directions[:, 0])

    def to_dict(self) -> dict[str, object]:
        """JSON-ready keys (``null`` for an infinite entry or a missing compliance)."""
        return {
            "stiffness_matrix": _plain(self.matrix),
            "stiffness_matrix_3": _plain(self.matrix_3),
            "compliance_matrix": _plain(self.compliance),
            "compliance_matrix_3": _plain(self.compliance_3),
            "elastic_stiffness_matrix": _plain(self.elastic),
            "geometric_stiffness_matrix": _plain(self.geometric),
            "principal_stiffness": [float(v) if np.isfinite(v) else None for v in self.principal_stiffness],
            "principal_directions": _plain(self.principal_directions),
        }


@dataclass(frozen=True, eq=False)
class LoadedState(Outcome):
    """One checked equilibrium of a chain under general loads (a load case at a load factor).

    Attributes
    ----------
    chain : Chain
    load_factor : float
        The factor on every load of the case.
    theta, joint_angles : (n,)
        Absolute link angles and relative joint angles ``q``.
    extensions : (n,)
        Axial extensions of the links (zeros for rigid links).
    tip : (2,)
        Tip position ``(x, y)``.
    tip_angle : float
        Absolute angle of the last link.
    tip_force : (2,)
        Force on the tip point: the applied (dead) tip force plus the reaction of the tip
        condition.  A tip mass's weight is not in it (it loads the last link, like any mass).
    reactions : (m,)
        Multipliers of the tip condition (position rows, then a clamp's moment row).
    residual : float
        :meth:`~stiffchain.mechanics.loading.Potential.residual_norm` reached.
    index : int
        Unstable directions (0 = stable).
    min_eigenvalue : float
        Smallest reduced eigenvalue (``nan`` if not computed).
    stiffness : CartesianStiffness or None
        The loaded tip stiffness (None if not computed).
    reaction_moment : float or None
        A clamped tip's reaction moment on the last link (counter-clockwise); None for the
        other tip conditions.
    message : str
        ``"converged"``, or what else holds: the chain snapped to this state (at which load
        factor), or the tip stiffness is singular here (no compliance: a critical point, or passive
        joints that let the tip move without straining a spring).
    """

    chain: Chain
    load_factor: float
    theta: FloatArray
    joint_angles: FloatArray
    extensions: FloatArray
    tip: FloatArray
    tip_angle: float
    tip_force: FloatArray
    reactions: FloatArray
    residual: float
    index: int
    min_eigenvalue: float = float("nan")
    stiffness: CartesianStiffness | None = None
    reaction_moment: float | None = None
    status: Status = Status.SUCCESS
    message: str = "converged"

    def __post_init__(self) -> None:
        _as_status(self)

    def __repr__(self) -> str:
        return (
            f"LoadedState(n={self.chain.n}, load_factor={_g(self.load_factor)}, "
            f"tip=({_g(float(self.tip[0]))}, {_g(float(self.tip[1]))}), tip_angle={_g(self.tip_angle)}, "
            f"index={self.index}, residual={self.residual:.2g}, status={int(self.status)})"
        )

    @property
    def stable(self) -> bool:
        """True when no direction lowers the energy (``index == 0``)."""
        return self.index == 0

    @property
    def stability_index(self) -> int:
        """The stability index (``index``), under the name the CLI's JSON uses."""
        return self.index

    def to_dict(self) -> dict[str, object]:
        """The JSON keys of ``stiffchain equilibrium`` (``null`` for what is infinite or missing)."""
        out: dict[str, object] = {
            "load_factor": float(self.load_factor),
            "tip_position": [float(v) for v in self.tip],
            "tip_angle": float(self.tip_angle),
            "joint_angles": [float(v) for v in self.joint_angles],
            "extensions": [float(v) for v in self.extensions],
            "tip_force": [float(v) for v in self.tip_force],
            **({} if self.reaction_moment is None else {"reaction_moment": float(self.reaction_moment)}),
            "stability_index": int(self.index),
            "stable": self.stable,
            "min_eigenvalue": float(self.min_eigenvalue) if np.isfinite(self.min_eigenvalue) else None,
        }
        stiffness = self.stiffness.to_dict() if self.stiffness is not None else {}
        for key in ("stiffness_matrix", "stiffness_matrix_3", "compliance_matrix"):
            out[key] = stiffness.get(key)
        out.update({k: v for k, v in stiffness.items() if k not in out})
        out.update({"residual": float(self.residual), "status": int(self.status), "message": self.message})
        return out


LoadEventKind = Literal["fold", "jump", "bifurcation"]
LOAD_EVENT_KINDS: tuple[str, ...] = ("fold", "jump", "bifurcation")
CriticalKind = Literal["fold", "bifurcation"]


def _finite_or_none(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


@dataclass(frozen=True, eq=False)
class LoadEvent(Outcome):
    """Something that happens on a load-controlled path (``stiffchain.continuation.loaded.load_path``).

    Attributes
    ----------
    kind : {"fold", "jump", "bifurcation"}
        ``fold``: the load factor reaches a maximum along the path; ``jump``: the chain
        leaves the state where it lost stability for the one it lands on (``target``);
        ``bifurcation``: the stability index changes while the load keeps growing (``target``
        is the first point of the stable side taken, None when the chain jumps instead).
    load_factor : float
        Where it happens (refined).
    point : LoadedState
        The state there (for a ``jump``: the state jumped from).
    detail : str
        What changed and what the path did.
    target : LoadedState or None
        The state jumped to, or the first point of the branch switched to.
    status, message
        ``UNCERTAIN`` when the event could not be refined (then ``point`` is the step's end).
    """

    kind: LoadEventKind
    load_factor: float
    point: LoadedState
    detail: str = ""
    target: LoadedState | None = None
    status: Status = Status.SUCCESS
    message: str = "located"

    def __post_init__(self) -> None:
        _as_status(self)

    def __repr__(self) -> str:
        doubt = "" if self.success else f", status={int(self.status)}"
        where = f"load_factor={_g(self.load_factor)}"
        return f"LoadEvent({self.kind!r}, {where}, detail={_short(self.detail)!r}{doubt})"

    def to_dict(self) -> dict[str, object]:
        """Plain data for JSON output (the states as :meth:`LoadedState.to_dict`)."""
        return {
            "kind": self.kind,
            "load_factor": float(self.load_factor),
            "detail": self.detail,
            "status": int(self.status),
            "message": self.message,
            "point": self.point.to_dict(),
            "target": None if self.target is None else self.target.to_dict(),
        }


@dataclass(frozen=True, eq=False)
class LoadPath(Outcome):
    """The history of a chain as the load factor grows from 0 (``continuation.loaded.load_path``).

    Attributes
    ----------
    points : list of LoadedState
        In the order reached: the followed path, event points and both ends of every jump.
    events : list of LoadEvent
        ``fold`` then ``jump``; ``bifurcation`` (then ``jump`` where no side is stable).
    branches : list of list of LoadedState
        With ``branches=True``: the sides of each bifurcation the history did not take, each
        starting at the bifurcation point.
    critical_load_factor : float
        The first load factor at which the followed path loses stability (``inf`` if it
        does not up to ``load_max``).
    critical_kind : {"fold", "bifurcation"} or None
        How it loses stability there.
    critical_mode : (n,) or None
        The critical mode there: a unit vector in the link angles ``theta``, its first
        non-negligible entry positive.
    steps, newton_iterations : int
        Accepted steps and Newton iterations (work counts).
    status, message
        ``SUCCESS`` when ``load_max`` was reached and every event refined.
    """

    points: list[LoadedState]
    events: list[LoadEvent]
    branches: list[list[LoadedState]]
    critical_load_factor: float
    critical_kind: CriticalKind | None
    critical_mode: FloatArray | None
    steps: int = 0
    newton_iterations: int = 0
    status: Status = Status.SUCCESS
    message: str = "completed"

    def __post_init__(self) -> None:
        _as_status(self)

    def __repr__(self) -> str:
        kinds = ", ".join(e.kind for e in self.events) or "none"
        end = _g(self.points[-1].load_factor) if self.points else "-"
        return (
            f"LoadPath({len(self.points)} points to load_factor {end}, events: {kinds}, "
            f"critical_load_factor={_g(self.critical_load_factor)}, status={int(self.status)}, "
            f"message={_short(self.message)!r})"
        )

    @property
    def load_factors(self) -> FloatArray:
        """The load factor of every point, ``(len(points),)``."""
        return np.array([p.load_factor for p in self.points], dtype=float)

    def to_dict(self) -> dict[str, object]:
        """Plain data for JSON output."""
        return {
            "critical_load_factor": _finite_or_none(self.critical_load_factor),
            "critical_kind": self.critical_kind,
            "critical_mode": None if self.critical_mode is None else [float(v) for v in self.critical_mode],
            "status": int(self.status),
            "message": self.message,
            "steps": int(self.steps),
            "newton_iterations": int(self.newton_iterations),
            "points": [p.to_dict() for p in self.points],
            "events": [e.to_dict() for e in self.events],
            "branches": [[p.to_dict() for p in branch] for branch in self.branches],
        }
