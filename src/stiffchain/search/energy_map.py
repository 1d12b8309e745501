"""Energy landscapes over two coordinates with the tip held at a point, and their critical points.

Three kinds of map (the paper's Fig. 9, 11, 13 and 16, and a generalisation):

``"q1-q2"`` (:func:`energy_map`, four links)
    ``E(q1, q2)`` with ``(q3, q4)`` from the two-link inverse kinematics on one elbow
    branch (``elbow=+1``: ``q4`` in ``[0, pi]``, the branch the paper shows; ``-1`` the
    other).  ``nan`` where the tip is out of reach of the last two links.
``"dx-phi"`` (:func:`energy_map_3link`, three links)
    ``E(dx, phi)`` over the tip shortening and the base angle ``phi = q1``, ``(q2, q3)``
    from the inverse kinematics.  Each row (one ``dx``) is an energy curve of Fig. 9;
    its critical points are the stationary points along ``phi`` of every row
    (``"minimum"`` or ``"maximum"`` along the row), i.e. the equilibria at that ``dx``.
``"relaxed"`` (:func:`relaxed_slice`, any ``n >= 4``)
    ``E(q_i, q_j)`` with the other angles relaxed: at every grid node they minimise the
    energy under the tip constraint (Newton on the KKT system with ``q_i, q_j`` held).
    The grid is filled by warm-started continuation, breadth-first from the node nearest
    the global energy minimum, each node started from a solved neighbour; a node is
    ``nan`` where Newton fails or the relaxed angles are not at a local minimum.  By
    the envelope theorem the critical points of this slice are equilibria of the full
    chain, and (the relaxed part being a minimum) the slice's index is the full index.

Critical points of a 2-D map are located from sign patterns of the discrete gradient
(a grid cell where both components change sign, away from unreachable nodes and the
wrap of angles), polished by Newton in full coordinates and classified by the reduced
Hessian: index 0 ``"minimum"``, 1 ``"saddle"``, 2 ``"maximum"``.  Each carries the
polished :class:`~stiffchain.results.Equilibrium`.

Arrays follow :func:`stiffchain.plotting.plot_energy_map`: ``x : (nx,)``,
``y : (ny,)`` and ``energy : (ny, nx)`` with ``energy[j, i]`` at ``(x[i], y[j])``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stiffchain.errors import InputError
from stiffchain.mechanics import (
    KKTSystem,
    LinearConstraints,
    NewtonOptions,
    NewtonResult,
    Potential,
    classify,
    newton,
)
from stiffchain.model.chain import Chain, require_rigid
from stiffchain.model.kinematics import (
    REACH_SLACK,
    absolute_angles,
    inverse_kinematics,
    joint_distance,
    relative_angles,
    unloaded_tip,
    wrap_angle,
)
from stiffchain.results import Equilibrium, Outcome, Status
from stiffchain.search.equilibria import (
    DOMAIN_SLACK,
    SAME_TOL,
    all_equilibria,
    held_potential,
    held_tip,
    polish,
)

__all__ = ["CriticalPoint", "EnergyMap", "energy_map", "energy_map_3link", "relaxed_slice"]

FloatArray = NDArray[np.float64]
Kind = Literal["minimum", "maximum", "saddle"]
KINDS: dict[int, Kind] = {0: "minimum", 1: "saddle", 2: "maximum"}
RELAXED_NEWTON = NewtonOptions(max_iter=30, max_angle_step=0.3, line_search=False)
"""The core Newton's step control for a node of a relaxed slice: started from a solved
neighbour, so full (limited) steps without a line search, as few as a corrector takes."""
CELL_REACH = 2.5
"""A polished critical point farther than this many cells from its seed cell belongs to
another cell (the ``"q1-q2"`` map) ..."""
SLICE_REACH = 1.5
"""... the same for a relaxed slice (from its cell's centre) ..."""
ROW_REACH = 2
"""... and for a row of a ``"dx-phi"`` map (steps of ``phi``)."""


@dataclass(frozen=True, eq=False)
class CriticalPoint:
    """A critical point of an energy map: a record inside :class:`EnergyMap`, which carries the
    status of the map and its search (this record has no status of its own; its
    ``equilibrium`` has that of its Newton polish).

    Attributes
    ----------
    coordinates : (float, float)
        Its map coordinates ``(x, y)``.
    energy : float
        Strain energy there.
    kind : {"minimum", "maximum", "saddle"}
    equilibrium : Equilibrium
        The equilibrium polished by Newton in full coordinates.
    """

    coordinates: tuple[float, float]
    energy: float
    kind: Kind
    equilibrium: Equilibrium


@dataclass(frozen=True, eq=False)
class EnergyMap(Outcome):
    """Strain energy over a grid of two coordinates (see the module docstring).

    Attributes
    ----------
    chain : Chain
    coordinates : {"q1-q2", "dx-phi", "relaxed"}
    x : (nx,)
    y : (ny,)
    energy : (ny, nx)
        ``energy[j, i] = E(x[i], y[j])``; ``nan`` where no configuration exists.
    x_label, y_label : str
    elbow : int
        Elbow branch of the inverse kinematics (+1 or -1; 0 for a relaxed slice).
    dx, dy : float
        The tip displacement (``dx`` is ``nan`` for a ``"dx-phi"`` map).
    critical_points : tuple of CriticalPoint
        Sorted by energy.
    message : str
    status : Status
        ``SUCCESS`` when at least one critical point was found and polished; ``UNCERTAIN``
        when the map found none (derived; ``message`` says how the map was made).
    """

    chain: Chain
    coordinates: str
    x: FloatArray
    y: FloatArray
    energy: FloatArray
    x_label: str
    y_label: str
    elbow: int
    dx: float
    dy: float
    critical_points: tuple[CriticalPoint, ...]
    message: str
    status: Status = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", Status.SUCCESS if self.critical_points else Status.UNCERTAIN)

    def __repr__(self) -> str:
        """One line: the coordinates, the grid, the tip, the critical points found, the status."""
        kinds = ", ".join(f"{self.count(k)} {k}" for k in ("minimum", "saddle", "maximum") if self.count(k))
        return (
            f"EnergyMap({self.coordinates!r}, grid {self.x.size} x {self.y.size}, dx={self.dx:.6g}, "
            f"dy={self.dy:.6g}, elbow={self.elbow}, critical points: {kinds or 'none'}, "
            f"status={int(self.status)})"
        )

    def count(self, kind: Kind) -> int:
        """How many critical points of ``kind``."""
        return sum(1 for c in self.critical_points if c.kind == kind)


def _grid_size(grid: object, name: str = "grid") -> tuple[int, int]:
    if isinstance(grid, (int, np.integer)) and not isinstance(grid, bool):
        sizes: tuple[int, ...] = (int(grid), int(grid))
    else:
        try:
            sizes = tuple(int(g) for g in grid)  # type: ignore[attr-defined]
        except (TypeError, ValueError) as exc:
            raise InputError(name, grid, "must be a whole number or a pair of them") from exc
        if len(sizes) != 2:
            raise InputError(name, grid, "must be a whole number or a pair of them")
    if min(sizes) < 5:
        raise InputError(name, grid, "needs at least 5 points per axis")
    return sizes[0], sizes[1]


def _axis(name: str, values: object, centre: float, size: int) -> FloatArray:
    if values is None:
        return np.asarray(centre + np.linspace(-np.pi, np.pi, size), dtype=float)
    try:
        lo, hi = (float(v) for v in values)  # type: ignore[attr-defined]
    except (TypeError, ValueError) as exc:
        raise InputError(name, values, "must be a pair (low, high)") from exc
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        raise InputError(name, values, "must be finite with low < high")
    return np.linspace(lo, hi, size)


def _grid_energy(chain: Chain, q: FloatArray) -> FloatArray:
    """Strain energy ``(...)`` of every configuration of a stack ``q : (..., n)`` (``nan`` stays)."""
    flat = q.reshape(-1, chain.n)
    return np.array([chain.strain_energy(row) for row in flat]).reshape(q.shape[:-1])


def _gradient(values: FloatArray, h: float, axis: int) -> FloatArray:
    """Central differences, one-sided next to ``nan`` nodes (the edge of the reachable set)."""
    v = np.moveaxis(values, axis, 0)
    g = np.full(v.shape, np.nan)
    fwd = (v[1:] - v[:-1]) / h  # between node m and m + 1
    g[1:-1] = 0.5 * (fwd[1:] + fwd[:-1])
    g[0], g[-1] = fwd[0], fwd[-1]
    g[1:-1] = np.where(np.isnan(g[1:-1]), np.where(np.isnan(fwd[1:]), fwd[:-1], fwd[1:]), g[1:-1])
    return np.moveaxis(g, 0, axis)


def _candidate_cells(
    x: FloatArray, y: FloatArray, energy: FloatArray, continuous: NDArray[np.bool_] | None = None
) -> list[tuple[int, int]]:
    """Grid cells ``(i, j)`` (lower-left node) that may hold a critical point.

    A cell qualifies when, over its reachable corners, both components of the discrete
    gradient change sign; a node on the edge of the reachable set that is a strict
    local extremum among its reachable neighbours also marks its cell (a critical point
    can sit closer to that edge than one grid step).
    """
    gx = _gradient(energy, float(x[1] - x[0]), axis=1)
    gy = _gradient(energy, float(y[1] - y[0]), axis=0)
    finite = np.isfinite(energy)
    cells = []
    for j in range(y.size - 1):
        for i in range(x.size - 1):
            if continuous is not None and not continuous[j, i]:
                continue
            sx, sy = gx[j : j + 2, i : i + 2], gy[j : j + 2, i : i + 2]
            ok = finite[j : j + 2, i : i + 2] & np.isfinite(sx) & np.isfinite(sy)
            if ok.sum() < 2:
                continue
            cx, cy = sx[ok], sy[ok]
            if cx.min() <= 0 <= cx.max() and cy.min() <= 0 <= cy.max():
                cells.append((i, j))
    for j in range(1, y.size - 1):
        for i in range(1, x.size - 1):
            if not finite[j, i]:
                continue
            block = energy[j - 1 : j + 2, i - 1 : i + 2]
            near = np.isfinite(block)
            if near.all() or near.sum() < 4:
                continue
            others = block[near & ~((np.arange(3)[:, None] == 1) & (np.arange(3)[None, :] == 1))]
            e = energy[j, i]
            if (e < others).all() or (e > others).all():
                cells.append((i, j))
    return cells


def _add_point(
    points: list[CriticalPoint], chain: Chain, coords: tuple[float, float], eq: Equilibrium
) -> None:
    if any(joint_distance(chain, eq.joint_angles, p.equilibrium.joint_angles) < SAME_TOL for p in points):
        return
    kind = KINDS.get(eq.index, "maximum")
    points.append(
        CriticalPoint(
            coordinates=coords, energy=chain.strain_energy(eq.joint_angles), kind=kind, equilibrium=eq
        )
    )


def energy_map(
    chain: Chain,
    *,
    dx: float | ArrayLike,
    dy: float = 0.0,
    grid: int | tuple[int, int] = 181,
    coordinates: str = "q1-q2",
    elbow: int = 1,
    x_range: tuple[float, float] | None = None,
    y_range: tuple[float, float] | None = None,
    coords: tuple[int, int] = (0, 1),
) -> EnergyMap:
    """Strain-energy map with the tip held at ``(dx, dy)``; one front door for the three kinds.

    Parameters
    ----------
    chain : Chain
    dx : float, or (low, high) for ``coordinates="dx-phi"``
        Tip shortening.
    dy : float
        Lateral tip displacement.
    grid : int or (nx, ny)
        Grid points per axis.
    coordinates : {"q1-q2", "dx-phi", "relaxed"}
        See the module docstring (``"q1-q2"`` needs four links, ``"dx-phi"`` three,
        ``"relaxed"`` at least four).
    elbow : {1, -1}
        Inverse-kinematics branch (not used by ``"relaxed"``).
    x_range, y_range : (low, high), optional
        Axis ranges; angles default to a full turn centred on the unloaded angle.
    coords : (i, j)
        Zero-based joints of a relaxed slice.

    Returns
    -------
    EnergyMap

    Examples
    --------
    The paper's four-link U case at ``dx = 0.4 L`` (Fig. 11), branch ``q4 > 0``:

    >>> from stiffchain.model.files import load_model
    >>> m = energy_map(load_model("paper-four-link-u").chain, dx=0.4, grid=121)
    >>> m.count("minimum"), m.count("saddle"), m.count("maximum")
    (1, 1, 1)
    """
    require_rigid(chain, "energy_map")
    if coordinates == "dx-phi":
        return energy_map_3link(chain, dx, dy=dy, phi_range=y_range, grid=grid, elbow=elbow)
    if coordinates == "relaxed":
        return relaxed_slice(
            chain,
            dx=float(dx),  # type: ignore[arg-type]
            dy=dy,
            coords=coords,
            grid=grid,
            ranges=(x_range, y_range),
        )
    if coordinates != "q1-q2":
        raise InputError("coordinates", coordinates, "must be 'q1-q2', 'dx-phi' or 'relaxed'")
    if chain.n != 4:
        raise InputError("coordinates", coordinates, f"'q1-q2' needs a four-link chain, not {chain.n} links")
    if elbow not in (1, -1):
        raise InputError("elbow", elbow, "must be 1 or -1")
    target = held_tip(chain, dx, dy)
    nx, ny = _grid_size(grid)
    x = _axis("x_range", x_range, float(chain.initial_angles[0]), nx)
    y = _axis("y_range", y_range, float(chain.initial_angles[1]), ny)
    qx, qy = np.meshgrid(x, y)
    configs = inverse_kinematics(
        chain.link_lengths, np.stack([qx, qy], axis=-1), target, elbow, chain.initial_angles
    )
    q3 = configs[..., 2]
    energy = _grid_energy(chain, configs)
    # a cell is continuous if q3 does not wrap inside it
    jumpx = np.abs(np.diff(q3, axis=1)) < np.pi
    jumpy = np.abs(np.diff(q3, axis=0)) < np.pi
    continuous = jumpx[:-1, :] & jumpx[1:, :] & jumpy[:, :-1] & jumpy[:, 1:]
    points: list[CriticalPoint] = []
    hx, hy = x[1] - x[0], y[1] - y[0]
    for i, j in _candidate_cells(x, y, energy, continuous):
        cq = np.array([x[i] + 0.5 * hx, y[j] + 0.5 * hy])
        # seed from the cell centre, or from its reachable corners next to the edge of reach
        starts = [cq] + [
            np.array([x[i + a], y[j + b]])
            for a in (0, 1)
            for b in (0, 1)
            if np.isfinite(energy[j + b, i + a])
        ]
        eq = None
        for head in starts:
            q = inverse_kinematics(chain.link_lengths, head, target, elbow, chain.initial_angles)
            if np.isfinite(q[2]):
                eq = polish(chain, target, q)
                if eq is not None:
                    break
        if eq is None:
            continue
        qe = eq.joint_angles
        if elbow * math.sin(float(qe[3])) < -DOMAIN_SLACK:
            continue  # Newton left this elbow branch
        if abs(qe[0] - cq[0]) > CELL_REACH * hx or abs(qe[1] - cq[1]) > CELL_REACH * hy:
            continue  # converged to another critical point; that one has its own cell
        _add_point(points, chain, (float(qe[0]), float(qe[1])), eq)
    points.sort(key=lambda p: p.energy)
    message = (
        f"{len(points)} critical points on a {nx} x {ny} grid, elbow {elbow:+d}: "
        f"{sum(p.kind == 'minimum' for p in points)} minima, "
        f"{sum(p.kind == 'saddle' for p in points)} saddles, "
        f"{sum(p.kind == 'maximum' for p in points)} maxima"
    )
    return EnergyMap(
        chain=chain,
        coordinates="q1-q2",
        x=x,
        y=y,
        energy=energy,
        x_label=r"$q_1$ (rad)",
        y_label=r"$q_2$ (rad)",
        elbow=elbow,
        dx=float(dx),  # type: ignore[arg-type]
        dy=float(dy),
        critical_points=tuple(points),
        message=message,
    )


def energy_map_3link(
    chain: Chain,
    dx_range: ArrayLike,
    *,
    dy: float = 0.0,
    phi_range: tuple[float, float] | None = None,
    grid: int | tuple[int, int] = (61, 181),
    elbow: int = 1,
) -> EnergyMap:
    """``E(dx, phi)`` of a three-link chain (the paper's Fig. 9), ``phi = q1`` the base angle.

    Parameters
    ----------
    dx_range : (low, high)
        Shortenings on the ``x`` axis (every one must be reachable).
    phi_range : (low, high), optional
        Base angles on the ``y`` axis; default a full turn centred on ``q0_1``.
    grid : int or (n_dx, n_phi)
    elbow : {1, -1}
        Branch of the inverse kinematics (``q3`` in ``[0, pi]`` for +1).

    Returns
    -------
    EnergyMap
        ``critical_points``: the stationary points along ``phi`` of each row, polished by
        Newton at that ``dx`` (``"minimum"`` if stable, else ``"maximum"``).

    Examples
    --------
    >>> from stiffchain.model.files import load_model
    >>> m = energy_map_3link(load_model("paper-three-link-u").chain, (0.1, 0.5), grid=(5, 361))
    >>> m.energy.shape
    (361, 5)
    """
    if chain.n != 3:
        raise InputError("chain", chain, f"a 'dx-phi' map needs three links, not {chain.n}")
    if elbow not in (1, -1):
        raise InputError("elbow", elbow, "must be 1 or -1")
    n_dx, n_phi = _grid_size(grid)
    try:
        pair = np.asarray(dx_range, dtype=float)
        lo, hi = float(pair[0]), float(pair[1])
        if pair.shape != (2,):
            raise ValueError("not a pair")
    except (TypeError, ValueError, IndexError) as exc:
        raise InputError("dx_range", dx_range, "must be a pair (low, high)") from exc
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        raise InputError("dx_range", dx_range, "must be finite with low < high")
    for d in (lo, hi):
        held_tip(chain, d, dy)
    x = np.linspace(lo, hi, n_dx)
    y = _axis("phi_range", phi_range, float(chain.initial_angles[0]), n_phi)
    x0, y0 = unloaded_tip(chain)
    k = chain.joint_stiffness
    targets = np.stack([x0 - x, np.full(n_dx, y0 + dy)], axis=-1)  # (n_dx, 2): one per column
    heads = np.broadcast_to(y[:, None, None], (n_phi, n_dx, 1))
    configs = inverse_kinematics(chain.link_lengths, heads, targets, elbow, chain.initial_angles)
    q2, q3 = configs[..., 1], configs[..., 2]
    energy = _grid_energy(chain, configs)
    points: list[CriticalPoint] = []
    h = y[1] - y[0]
    for i, d in enumerate(x):
        target = held_tip(chain, float(d), dy)
        col = energy[:, i]
        g = _gradient(col, float(h), axis=0)
        finite = np.isfinite(col)
        for j in range(n_phi - 1):
            edge = finite[j] and ((j > 0 and not finite[j - 1]) or not finite[j + 1])
            if not edge and (
                not (np.isfinite(g[j]) and np.isfinite(g[j + 1])) or abs(q2[j + 1, i] - q2[j, i]) > np.pi
            ):
                continue
            if edge or g[j] == 0 or g[j] * g[j + 1] < 0:
                eq = polish(chain, target, np.array([y[j], q2[j, i], q3[j, i]]))
                if eq is None or elbow * math.sin(float(eq.joint_angles[2])) < -DOMAIN_SLACK:
                    continue
                phi_e = float(eq.joint_angles[0])
                phi_e = float(wrap_angle(phi_e, y[0] + np.pi)) if k[0] == 0 else phi_e
                if abs(phi_e - y[j]) > ROW_REACH * h:
                    continue
                if any(
                    abs(p.coordinates[0] - d) < REACH_SLACK * chain.total_length
                    and joint_distance(chain, eq.joint_angles, p.equilibrium.joint_angles) < SAME_TOL
                    for p in points
                ):
                    continue
                kind: Kind = "minimum" if eq.stable else "maximum"
                energy_here = chain.strain_energy(eq.joint_angles)
                points.append(CriticalPoint((float(d), phi_e), energy_here, kind, eq))
    message = f"{len(points)} stationary points along phi over {n_dx} shortenings, elbow {elbow:+d}"
    return EnergyMap(
        chain=chain,
        coordinates="dx-phi",
        x=x,
        y=y,
        energy=energy,
        x_label=r"tip shortening $\delta / L$",
        y_label=r"base angle $\varphi$ (rad)",
        elbow=elbow,
        dx=float("nan"),
        dy=float(dy),
        critical_points=tuple(points),
        message=message,
    )


def _relaxed_newton(
    chain: Chain,
    target: FloatArray,
    fixed: tuple[int, int],
    values: FloatArray,
    q_start: FloatArray,
    force_start: FloatArray,
) -> tuple[FloatArray, FloatArray, bool, Potential, NewtonResult]:
    """The core Newton with the tip pinned at ``target`` and the rows ``q[fixed] = values``."""
    q = q_start.copy()
    q[list(fixed)] = values
    extra = LinearConstraints.fixed_joints(chain.n, list(fixed), values)
    potential = held_potential(chain, target, extra)
    z = np.concatenate([-force_start, np.zeros(2)])
    out = newton(KKTSystem(potential), absolute_angles(q), z, RELAXED_NEWTON)
    return relative_angles(out.theta), potential.tip_force(out.z), out.converged, potential, out


def relaxed_slice(
    chain: Chain,
    *,
    dx: float,
    dy: float = 0.0,
    coords: tuple[int, int] = (0, 1),
    grid: int | tuple[int, int] = 41,
    ranges: tuple[tuple[float, float] | None, tuple[float, float] | None] = (None, None),
) -> EnergyMap:
    """``E(q_i, q_j)`` with every other joint angle relaxed under the tip constraint.

    Parameters
    ----------
    dx, dy : float
        Tip displacement.
    coords : (i, j)
        Zero-based indices of the two joints on the axes (distinct).
    grid : int or (nx, ny)
    ranges : ((low, high) or None, (low, high) or None)
        Axis ranges; default a full turn centred on the unloaded angle.

    Returns
    -------
    EnergyMap
        ``coordinates="relaxed"``, ``elbow=0``; ``nan`` where no relaxed minimum was
        reached.  See the module docstring for the continuation.
    """
    require_rigid(chain, "relaxed_slice")
    if chain.n < 4:
        raise InputError("chain", chain, f"a relaxed slice needs at least four links, not {chain.n}")
    try:
        i, j = (int(c) for c in coords)
    except (TypeError, ValueError) as exc:
        raise InputError("coords", coords, "must be a pair of joint indices") from exc
    if i == j or not (0 <= i < chain.n and 0 <= j < chain.n):
        raise InputError("coords", coords, f"must be two distinct indices in 0..{chain.n - 1}")
    target = held_tip(chain, dx, dy)
    nx, ny = _grid_size(grid)
    x = _axis("ranges", ranges[0], float(chain.initial_angles[i]), nx)
    y = _axis("ranges", ranges[1], float(chain.initial_angles[j]), ny)
    found = all_equilibria(chain, dx=dx, dy=dy, method="reduced" if chain.n <= 5 else "multistart")
    if not found.stable:
        raise InputError("dx", dx, "no stable equilibrium to start the relaxed slice from")
    start = found.stable[0]
    ci = int(np.argmin(np.abs(x - start.joint_angles[i])))
    cj = int(np.argmin(np.abs(y - start.joint_angles[j])))
    energy = np.full((ny, nx), np.nan)
    configs: dict[tuple[int, int], tuple[FloatArray, FloatArray]] = {}
    tried: set[tuple[int, int]] = set()
    queue: deque[tuple[tuple[int, int], tuple[FloatArray, FloatArray]]] = deque()
    queue.append(((ci, cj), (start.joint_angles.copy(), start.force.copy())))
    while queue:
        (a, b), (q_from, f_from) = queue.popleft()
        if (a, b) in tried:
            continue
        tried.add((a, b))
        q, f, ok, potential, out = _relaxed_newton(
            chain, target, (i, j), np.array([x[a], y[b]]), q_from, f_from
        )
        if not ok or classify(potential, out.theta, out.z, eigenvalue=False).index != 0:
            continue  # Newton failed, or the relaxed angles are not at a minimum
        configs[(a, b)] = (q, f)
        energy[b, a] = chain.strain_energy(q)
        for da, db in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            nb = (a + da, b + db)
            if 0 <= nb[0] < nx and 0 <= nb[1] < ny and nb not in tried:
                queue.append((nb, (q, f)))
    points: list[CriticalPoint] = []
    hx, hy = x[1] - x[0], y[1] - y[0]
    for a, b in _candidate_cells(x, y, energy):
        seed = configs.get((a, b))
        if seed is None:
            continue
        eq = polish(chain, target, seed[0])
        if eq is None:
            continue
        qe = eq.joint_angles
        if abs(qe[i] - x[a] - 0.5 * hx) > SLICE_REACH * hx or abs(qe[j] - y[b] - 0.5 * hy) > SLICE_REACH * hy:
            continue
        _add_point(points, chain, (float(qe[i]), float(qe[j])), eq)
    points.sort(key=lambda p: p.energy)
    filled = int(np.sum(np.isfinite(energy)))
    message = (
        f"relaxed slice over q{i + 1}, q{j + 1}: {filled} of {nx * ny} nodes reached by "
        f"warm-started continuation; {len(points)} critical points"
    )
    return EnergyMap(
        chain=chain,
        coordinates="relaxed",
        x=x,
        y=y,
        energy=energy,
        x_label=f"$q_{i + 1}$ (rad)",
        y_label=f"$q_{j + 1}$ (rad)",
        elbow=0,
        dx=float(dx),
        dy=float(dy),
        critical_points=tuple(points),
        message=message,
    )
