"""Names of buckled shapes: the paper's U, Z and ZU (Table 3), generalised to any n.

The label is read off the lateral deflection of the joints, ``y_i``, of a mode (for the
roller the tip node is on the axis and is left out).  The deflection splits into
half-waves, maximal runs of nodes of one sign.  A half-wave that spans two or more
nodes is an arc, written ``U``; half-waves of a single node are zigzags, and all of
them together are written as one ``Z`` in front.  So, for the paper's chains:

* ``U``: one arc, the half-sine of Euler's column (the lowest mode);
* ``Z``: every node alternates, the zigzag of the highest mode (n = 3 and n = 4);
* ``ZU``: the mixed mode of the four-link chain (zigzag plus one arc);

and for a long chain the m-th mode is ``U`` repeated m times: one letter per
half-wave.  ``half_waves`` gives that count in every case.

The paper itself names shapes by the signs of the joint angles (Table 3: U is
``-+++``, ZU ``-++-``, Z ``-+-+``; Fig. 9: ``-+-``); :func:`sign_pattern` gives that
string.  For the modes of a straight chain the two namings agree; for an initially
bent chain they can differ, because the joint angles carry the built-in bend: the
paper's four-link Z chain keeps the angle signs ``-+-+`` while, loaded past its
quasi-buckling, its joints all move to one side of the axis (geometric label ``U``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["half_wave_runs", "label_of_runs", "shape_label", "sign_pattern"]


def half_wave_runs(lateral: ArrayLike, rel_tol: float = 1e-9) -> list[int]:
    """Lengths of the runs of equal sign in ``lateral`` (entries below the tolerance are skipped).

    Examples
    --------
    >>> half_wave_runs([0.4, 0.2, -0.2])
    [2, 1]
    """
    y = np.asarray(lateral, dtype=float)
    if y.size == 0:
        return []
    scale = float(np.max(np.abs(y)))
    if scale == 0.0:
        return []
    signs = np.sign(y[np.abs(y) > rel_tol * scale])
    starts = np.flatnonzero(np.diff(signs)) + 1
    edges = np.concatenate([[0], starts, [signs.size]])
    return [int(r) for r in np.diff(edges)]


def shape_label(lateral: ArrayLike) -> str:
    """Shape label of a deflected chain from its joint lateral deflections ``(m,)``.

    Examples
    --------
    >>> shape_label([0.52, 0.95, 0.76])
    'U'
    >>> shape_label([0.39, 0.17, -0.25])
    'ZU'
    >>> shape_label([0.21, -0.16, 0.14])
    'Z'
    """
    return label_of_runs(half_wave_runs(lateral))


def label_of_runs(runs: list[int]) -> str:
    """Shape label from the half-wave run lengths of :func:`half_wave_runs` (computed once by callers).

    >>> label_of_runs([1, 2])
    'ZU'
    """
    if not runs:
        return "straight"
    single = runs.count(1)  # runs are lengths, >= 1: list methods, no generator per call
    arcs = len(runs) - single
    zigzag = "Z" if single and len(runs) > 1 else ""
    if not zigzag and arcs == 0:  # a single node out of line: one arc
        return "U"
    return zigzag + "U" * arcs


def sign_pattern(joint_angles: ArrayLike, rel_tol: float = 1e-9) -> str:
    """Signs of the joint angles as a string of ``+``, ``-`` and ``0`` (the paper's naming).

    Entries below ``rel_tol`` times the largest magnitude count as ``0``; one that is not
    finite (a mode a solver could not resolve) is ``?``.

    Examples
    --------
    >>> sign_pattern([-0.32, 0.06, 0.38, 0.35])
    '-+++'
    >>> sign_pattern([0.1, -1e-14, -0.2])
    '+0-'
    >>> sign_pattern([0.1, float("nan")])
    '+?'
    """
    q = np.asarray(joint_angles, dtype=float)
    finite = np.isfinite(q)
    scale = float(np.max(np.abs(q[finite]))) if finite.any() else 0.0
    signs = np.where(np.abs(q) <= rel_tol * scale, 0, np.sign(np.where(finite, q, 0.0))).astype(int)
    return "".join(np.array(["-", "0", "+", "?"])[np.where(finite, signs + 1, 3)])
