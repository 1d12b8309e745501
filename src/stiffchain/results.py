"""Data shared by the equilibrium solver, path following, equilibrium search and plots.

Conventions (the README states the same):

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

from dataclasses import dataclass, field
from enum import IntEnum
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from stiffchain.model.chain import Chain
from stiffchain.model.kinematics import unloaded_tip
from stiffchain.model.shapes import shape_label, sign_pattern

__all__ = ["EVENT_KINDS", "Branch", "Equilibrium", "Event", "Loading", "Outcome", "Status"]

FloatArray = NDArray[np.float64]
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
    ======  ===========  =================================================================
    """

    SUCCESS = 0
    UNCERTAIN = 1


class Outcome:
    """What every result offers beside its numbers: ``status``, ``message`` and ``success``."""

    status: Status
    message: str

    @property
    def success(self) -> bool:
        """True when ``status`` is :attr:`Status.SUCCESS`."""
        return self.status == Status.SUCCESS


@dataclass(frozen=True, eq=False)
class Equilibrium:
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
        ``d fx / d x`` at fixed ``y`` (``nan`` if not computed).
    status : int
        0 = converged near the starting guess; 1 = converged, but far from the guess
        (possibly on another branch: ``message`` says how far).
    message : str
        What the solver has to say about this point.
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
    status: int = 0
    message: str = "converged"

    def __repr__(self) -> str:
        """One line: where, what force, how stable (the chain and arrays are left out)."""
        return (
            f"Equilibrium(n={self.chain.n}, loading={self.loading!r}, dx={_g(self.dx)}, "
            f"dy={_g(self.dy)}, fx={_g(self.fx)}, fy={_g(self.fy)}, index={self.index}, "
            f"shape={self.shape!r}, signs={self.sign_pattern!r}, residual={self.residual:.2g}, "
            f"status={self.status})"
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


@dataclass(frozen=True)
class Event:
    """Something that happens on a path, located and refined.

    ``kind`` is one of :data:`EVENT_KINDS`; ``dx`` and ``fx`` locate it; ``point`` is the
    refined equilibrium there (for a ``jump``: the point jumped from); ``detail`` says
    what changed, e.g. ``"index 0 -> 1"`` or ``"U -> Z"``; ``target`` is the point jumped
    to (``jump`` only).
    """

    kind: EventKind
    dx: float
    fx: float
    point: Equilibrium | None = None
    detail: str = ""
    target: Equilibrium | None = None

    def __repr__(self) -> str:
        return f"Event({self.kind!r}, dx={_g(self.dx)}, fx={_g(self.fx)}, detail={self.detail!r})"

    def to_dict(self) -> dict[str, object]:
        """Plain data for JSON output."""
        return {"kind": self.kind, "dx": self.dx, "fx": self.fx, "detail": self.detail}


@dataclass(frozen=True)
class Branch:
    """A path of equilibria, in the order traced, with its events.

    ``label`` names it (e.g. ``"U+"``, ``"straight"``, ``"global minimum"``); ``mode`` is
    the buckling mode it started from (1-based, ``None`` otherwise) and ``sign`` the sign
    of that mode; ``status`` 0 = traced to the end, otherwise ``message`` says why not.
    """

    points: tuple[Equilibrium, ...]
    events: tuple[Event, ...] = ()
    label: str = ""
    mode: int | None = None
    sign: int = 0
    status: int = 0
    message: str = "completed"
    steps: int = 0
    newton_iterations: int = 0
    extra: dict[str, object] = field(default_factory=dict)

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
            f"status={self.status}, message={_short(self.message)!r})"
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
            "status": self.status,
            "message": self.message,
            "points": [p.to_dict() for p in self.points],
            "events": [e.to_dict() for e in self.events],
        }
