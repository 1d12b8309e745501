"""One front door for force-deflection paths: :func:`solve_path`, methods named in a dict.

In the manner of :func:`scipy.integrate.solve_ivp`: ``path=`` names the method, the
remaining keywords go to it, and every bad argument is named in its error.  The methods
are today's functions, which keep working on their own:

==============  ===================================================  ============================
``path``        what the path is                                     function
==============  ===================================================  ============================
``"followed"``  the chain's history by continuation (any length)     ``continuation.curve``
``"global"``    the global energy minimum at each ``dx`` (short)     ``search.global_path``
``"history"``   the chain's history by equilibrium search (short)    ``search.followed_path``
``"traced"``    one branch by pseudo-arclength, unstable parts too   ``continuation.trace_path``
``"branches"``  every post-buckling branch of a straight chain       ``continuation.buckled_branches``
==============  ===================================================  ============================

``dx`` is either the shortenings to report, ``(m,)``, or one number, the largest shortening:
``"followed"``, ``"global"`` and ``"history"`` then report ``points`` values from 0 to it (51
unless given), ``"traced"`` and ``"branches"`` trace to it.  ``"traced"`` and ``"branches"``
take one number only (their points are where the tracer stepped; ``targets=`` adds exact ones).
``points`` only spreads one number: with a list of shortenings it is refused, and so is
``dx=True`` (a bool is not a shortening).  The points of ``"followed"`` and ``"global"`` come
in the order of the given ``dx``; those of ``"history"`` in the order the chain is loaded
(increasing ``dx``; decreasing with ``direction="unloading"``).
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from stiffchain.continuation import buckled_branches, curve, trace_path
from stiffchain.errors import InputError
from stiffchain.model.chain import Chain, as_scalar
from stiffchain.results import Branch
from stiffchain.search import followed_path, global_path

__all__ = ["PATH_METHODS", "PathMethod", "solve_path"]

DEFAULT_POINTS = 51  # shortenings from 0 to dx when dx is one number (curve's default too)


@dataclass(frozen=True)
class PathMethod:
    """One method of :func:`solve_path`: the function, how it takes ``dx``, a line on what it does.

    ``takes`` is ``"values"`` (the function takes the shortenings as ``dx_values``; one number
    is spread over ``points``), ``"curve"`` (``dx_values`` or ``dx_max``, as :func:`curve`) or
    ``"max"`` (one number, ``dx_max``).
    """

    function: Callable[..., Branch | tuple[Branch, ...]]
    takes: str
    summary: str


#: The methods of :func:`solve_path` by name (see the module docstring's table).
PATH_METHODS: dict[str, PathMethod] = {
    "followed": PathMethod(curve, "curve", "the chain's history by continuation, any length"),
    "global": PathMethod(global_path, "values", "the global energy minimum at each dx, short chains"),
    "history": PathMethod(followed_path, "values", "the chain's history by equilibrium search, short chains"),
    "traced": PathMethod(trace_path, "max", "one branch by pseudo-arclength, stable or not"),
    "branches": PathMethod(buckled_branches, "max", "every post-buckling branch of a straight chain"),
}


def solve_path(
    chain: Chain, dx: ArrayLike, *, path: str = "followed", **options: Any
) -> Branch | tuple[Branch, ...]:
    """The force-deflection path of ``chain`` by the method ``path`` of :data:`PATH_METHODS`.

    Parameters
    ----------
    chain : Chain
    dx : float or (m,)
        The shortenings to report, or the largest one (see the module docstring).
    path : {"followed", "global", "history", "traced", "branches"}
        The method.
    **options
        Passed on to the method's function (``points`` spreads a single ``dx``); an option
        the method does not take is refused by name.

    Returns
    -------
    Branch, or tuple of Branch for ``"branches"``

    Examples
    --------
    >>> chain = Chain.uniform(3, base_stiffness=0.0)
    >>> branch = solve_path(chain, 0.3, path="followed", points=4)
    >>> [round(p.dx, 3) for p in branch.points][-3:], branch.success
    ([0.1, 0.2, 0.3], True)
    """
    method = PATH_METHODS.get(path) if isinstance(path, str) else None
    if method is None:
        raise InputError("path", path, f"must be one of {', '.join(map(repr, PATH_METHODS))}")
    if not isinstance(chain, Chain):
        raise InputError("chain", chain, "must be a stiffchain.Chain")
    accepted = _keywords(method.function)
    points = options.pop("points", None) if method.takes in ("values", "curve") else None
    for name in options:
        if name not in accepted or name in {"dx_values", "dx_max"}:
            raise InputError(
                name, options[name], f"is not an option of path={path!r} ({method.function.__name__})"
            )
    if isinstance(dx, (bool, np.bool_)):
        raise InputError("dx", dx, "must be a shortening or a list of them, not a bool")
    scalar = np.ndim(dx) == 0
    if method.takes == "max":
        if not scalar:
            raise InputError("dx", dx, f"path={path!r} traces to one largest shortening: give one number")
        return method.function(chain, dx_max=as_scalar("dx", dx), **options)
    if not scalar:
        if points is not None:
            raise InputError("points", points, "only spreads a single dx: give dx as one number")
        return method.function(chain, dx, **options)
    count = DEFAULT_POINTS if points is None else points
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 2:
        raise InputError("points", count, "must be a whole number of at least 2")
    if method.takes == "curve":
        return method.function(chain, dx_max=as_scalar("dx", dx), points=int(count), **options)
    return method.function(chain, np.linspace(0.0, as_scalar("dx", dx), int(count)), **options)


def _keywords(function: Callable[..., object]) -> set[str]:
    """The keyword arguments ``function`` takes (past the chain)."""
    params = list(inspect.signature(function).parameters.values())[1:]
    return {p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}
