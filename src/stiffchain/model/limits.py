"""Size and magnitude limits, in one place, each with its reason.

Every limit is checked from the sizes alone, before a list or an array is built, so that
a request too big to serve is refused at once instead of after minutes and gigabytes.
"""

from __future__ import annotations

import numpy as np

from stiffchain.errors import InputError

__all__ = [
    "DENSE_MAX_LINKS",
    "MAGNITUDE_RANGE",
    "MAX_LINKS",
    "MAX_MODEL_FILE_BYTES",
    "MAX_PATH_LINKS",
    "MAX_POINTS",
    "MEMORY_LIMIT",
    "check_count",
    "check_links",
    "check_path_links",
    "check_points",
]

MEMORY_LIMIT = 4e9
"""Bytes of working arrays one request may need (the eigen-solvers' estimate is checked against it)."""

MAX_LINKS = 10_000_000
"""Links of a chain: at 1e7 links the chain's arrays and a one-mode Lanczos basis (40 vectors,
about 0.35 KB a link) already come to about 3.5 GB, near :data:`MEMORY_LIMIT`."""

DENSE_MAX_LINKS = 1000
"""Links for ``method="dense"``: a non-symmetric eigen-solve, O(n^3) time and O(n^2) memory,
takes about 1 s at 1000 links on a laptop core and grows eightfold per doubling; the
structured method serves any size in O(n) per mode."""

MAX_PATH_LINKS = 10_000
"""Links of a followed path (``curve``, ``plot``): every point is a Newton solve and every step
a stability check, so the cost grows with n times the points.  Measured on one laptop core:
``curve --links 10000`` (21 points) 7 s, ``curve --links 100000 --points 5`` 26 s,
``plot --links 20000`` 65 s and ``--links 100000`` several minutes; 1e7 links would run for hours.
Buckling forces (``critical``) are served up to :data:`MAX_LINKS`."""

MAX_POINTS = 100_000
"""Shortenings of one ``curve`` request: each is an equilibrium solve kept in memory with its
state (about a kilobyte), so 1e5 points already take minutes."""

MAX_MODEL_FILE_BYTES = 16 * 2**20
"""Size of a model file: 16 MB hold per-link lists of several hundred thousand links (longer
uniform chains are written ``links = N``); anything larger is refused before it is read."""

MAGNITUDE_RANGE = (1e-50, 1e50)
"""Link lengths and non-zero joint stiffnesses must lie in this range: then forces ``k/L`` lie
within 1e+-100 and their squares, energies and ``L^2`` within 1e+-200, so no solver meets
overflow or underflow, whatever units the chain is written in."""


def check_count(name: str, value: object, limit: int, why: str, *, smallest: int = 1) -> int:
    """``value`` as a whole number from ``smallest`` to ``limit``; else :class:`InputError` naming ``name``.

    >>> check_count("links", 4, MAX_LINKS, "")
    4
    """
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < smallest:
        raise InputError(name, value, f"must be a whole number, at least {smallest}")
    if value > limit:
        raise InputError(name, value, f"at most {limit:,} are served ({why})")
    return int(value)


def check_links(name: str, value: object) -> int:
    """A number of links within :data:`MAX_LINKS`, checked before any array is built."""
    return check_count(name, value, MAX_LINKS, "longer chains need gigabytes of working memory")


def check_path_links(name: str, value: object) -> int:
    """A number of links within :data:`MAX_PATH_LINKS`, for commands that follow a path."""
    return check_count(
        name,
        value,
        MAX_PATH_LINKS,
        "following a path costs about a second per thousand links; stiffchain critical serves longer chains",
    )


def check_points(name: str, value: object) -> int:
    """A number of path points within :data:`MAX_POINTS`, checked before the grid is built."""
    return check_count(name, value, MAX_POINTS, "each point is an equilibrium solve kept in memory")
