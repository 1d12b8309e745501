"""Sets of named branches, as the paper's figures draw them (no drawing here).

* :func:`straight_branch`: the unbuckled straight chain under growing axial loads;
* :func:`merge_mirror_pairs`: mirror-image branches ``X+`` / ``X-`` with one curve
  named ``X±``, so they get one colour and one legend entry;
* :func:`continued_branches`: every equilibrium at one shortening, each followed by
  continuation and named by the paper's shape names (:data:`BRANCH_ORDER`).

Used by the figure steps of ``stiffchain reproduce`` (:mod:`stiffchain.paper.figures`)
and by ``stiffchain plot``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike

from stiffchain.continuation import trace_path
from stiffchain.model.chain import Chain
from stiffchain.model.kinematics import tip_position
from stiffchain.paper.report import classified, paper_shape_name
from stiffchain.results import Branch, Equilibrium
from stiffchain.search import all_equilibria

__all__ = ["BRANCH_ORDER", "continued_branches", "merge_mirror_pairs", "straight_branch"]

#: The order (and so the colours) of named branches in the figures.
BRANCH_ORDER: tuple[str, ...] = ("U+", "U-", "U±", "Z+", "Z-", "Z±", "ZU+", "ZU-")


def straight_branch(chain: Chain, forces: ArrayLike, label: str = "straight") -> Branch:
    """The unbuckled straight chain under axial loads ``forces : (m,)`` (magnitudes), stability checked.

    Each point has ``q = 0`` and the tip force ``(-f, 0)``; its index is that of a dead
    axial load (:func:`stiffchain.paper.report.classified`, tip on its roller).

    >>> branch = straight_branch(Chain([1.0, 1.0], [0.0, 1.0]), [1.0, 3.0])
    >>> [p.stable for p in branch.points]
    [True, False]
    """
    q = np.zeros(chain.n)
    points = []
    for f in np.atleast_1d(np.asarray(forces, dtype=float)):
        force = np.array([-float(f), 0.0])
        index, smallest = classified(chain, q, force, "roller")
        points.append(
            Equilibrium(
                chain=chain,
                joint_angles=q,
                tip=tip_position(chain.link_lengths, q),
                force=force,
                loading="roller",
                residual=0.0,
                index=index,
                min_eigenvalue=smallest,
            )
        )
    return Branch(points=tuple(points), label=label)


def merge_mirror_pairs(branches: Sequence[Branch]) -> list[Branch]:
    """Relabel pairs of branches that are mirror images (same shape, opposite sign, same force) as ``X±``.

    Two branches labelled ``"X+"`` and ``"X-"`` whose forces agree (to 1e-3 relative, on
    their common shortenings) draw one curve; sharing the label ``"X±"`` gives them one
    colour and one legend entry in :func:`stiffchain.plotting.plot_force_deflection`.
    Other branches are returned unchanged, in the same order.
    """
    out = list(branches)
    for i, a in enumerate(out):
        for j in range(i + 1, len(out)):
            b = out[j]
            if (
                a.label[:-1]
                and a.label[:-1] == b.label[:-1]
                and {a.label[-1], b.label[-1]} == {"+", "-"}
                and _same_curve(a, b)
            ):
                name = a.label[:-1] + "±"
                out[i] = replace(a, label=name)
                out[j] = replace(b, label=name)
    return out


def _same_curve(a: Branch, b: Branch) -> bool:
    if len(a.points) < 2 or len(b.points) < 2:
        return False
    da, db = a.array("dx"), b.array("dx")
    grid = np.linspace(max(da.min(), db.min()), min(da.max(), db.max()), 25)
    if grid[-1] <= grid[0] or np.any(np.diff(da) <= 0) or np.any(np.diff(db) <= 0):
        return False
    fa, fb = np.interp(grid, da, a.array("fx")), np.interp(grid, db, b.array("fx"))
    return bool(np.max(np.abs(fa - fb)) < 1e-3 * (1.0 + np.max(np.abs(fa))))


def continued_branches(
    chain: Chain,
    dx_start: float,
    dx_max: float,
    *,
    only: Callable[[Equilibrium], bool] | None = None,
) -> list[Branch]:
    """Every equilibrium at shortening ``dx_start``, each followed by continuation to ``dx_max``.

    The equilibria come from :func:`stiffchain.search.all_equilibria` (tip held at
    ``(x0 - dx_start, y0)``), the branches from
    :func:`stiffchain.continuation.trace_path` started at each of them (displacement
    control, so every point is solved, not interpolated).  Each branch is labelled by the
    paper's name of its joint-angle sign pattern (:func:`stiffchain.paper.report.paper_shape_name`),
    ``"A → B"`` when the pattern changes along it.

    Parameters
    ----------
    chain
        A chain with ``tip="roller"``.
    dx_start, dx_max
        Shortenings where the branches start and end.
    only
        Keep only the starting equilibria for which this is true.

    Returns
    -------
    list of Branch
        In the order of :data:`BRANCH_ORDER` of their labels, then by label.
    """
    out = []
    for start in all_equilibria(chain, dx=dx_start, dy=0.0).equilibria:
        if only is not None and not only(start):
            continue
        branch = trace_path(chain, control="dx", dx_max=dx_max, start=start)
        first = paper_shape_name(branch.points[0].sign_pattern)
        last = paper_shape_name(branch.points[-1].sign_pattern)
        out.append(replace(branch, label=first if first == last else f"{first} → {last}"))
    return sorted(
        out, key=lambda b: (BRANCH_ORDER.index(b.label) if b.label in BRANCH_ORDER else 99, b.label)
    )
