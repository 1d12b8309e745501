"""The chain model: a planar Hencky bar-chain of rigid links and elastic revolute joints.

Link ``j`` has length ``L_j``; joint ``i`` sits at the proximal end of link ``i`` and
carries a rotational spring ``k_i >= 0`` (joint 1 is the base joint; ``k_i = 0`` is a
passive joint).  The unloaded relative joint angles are ``q0`` (default: straight).
The tip is a pin; its condition is

``roller``
    the tip slides on the chain's axis (``y`` held, ``F_y`` is a reaction): the
    paper's buckling case (section 4);
``free``
    the tip is free and carries a dead compressive load: a cantilever column, which
    needs an elastic base.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Literal, get_args

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stiffchain.errors import InputError
from stiffchain.model.limits import MAGNITUDE_RANGE, check_links

__all__ = [
    "HELD_FREEDOMS",
    "TIP_CONDITIONS",
    "Chain",
    "TipCondition",
    "as_scalar",
    "as_vector",
    "check_magnitudes",
    "mechanism_reason",
    "require_rigid",
]

FloatArray = NDArray[np.float64]
SHORT_VECTOR = 32  # up to this many entries a vector is checked in plain Python
TipCondition = Literal["roller", "free"]
TIP_CONDITIONS: tuple[str, ...] = get_args(TipCondition)
#: degrees of freedom each tip support takes from the chain: at most this many joints may be
#: passive, each more is a rigid-body motion no spring resists (a mechanism)
HELD_FREEDOMS: dict[str, int] = {"free": 0, "roller": 1, "pinned": 2, "clamped": 3}
_COUNT_WORDS = ("no", "one", "two", "three")


def mechanism_reason(joint_stiffness: FloatArray, support: str) -> str | None:
    """Why ``joint_stiffness`` makes a mechanism of the chain under the tip ``support``, or None.

    Each passive joint (``k_i = 0``) is a degree of freedom no spring holds; the support holds
    :data:`HELD_FREEDOMS` of them (a roller one, a pinned tip two, a clamped tip three), so
    more passive joints than that leave the chain free to move at no energy.
    """
    k = np.asarray(joint_stiffness)
    if k.size <= SHORT_VECTOR:
        passive = [joint for joint, value in enumerate(k.tolist(), 1) if value == 0.0]
    else:
        passive = (np.flatnonzero(k == 0) + 1).tolist()
    held = HELD_FREEDOMS[support]
    if len(passive) <= held:
        return None
    if support == "free":
        if passive[0] == 1:
            return "the base joint is passive: a free-tip chain is a mechanism without an elastic base"
        return f"joint {passive[0]} is passive: with a free tip the chain is a mechanism"
    where = "on a roller" if support == "roller" else support
    joints = "joint" if held == 1 else "joints"
    return (
        f"joints {', '.join(map(str, passive))} are passive: with the tip {where} the chain is a "
        f"mechanism (at most {_COUNT_WORDS[held]} {joints} may have zero stiffness)"
    )


def as_scalar(name: str, value: object) -> float:
    """Validate ``value`` as one finite number; raise :class:`InputError` naming ``name``.

    >>> as_scalar("dx_max", "0.5")
    0.5
    """
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise InputError(name, value, "must be a number") from exc
    if not np.isfinite(number):
        raise InputError(name, value, "must be finite")
    return number


def as_vector(
    name: str,
    value: ArrayLike,
    size: int | None = None,
    *,
    positive: bool = False,
    nonnegative: bool = False,
    per: str = "",
) -> FloatArray:
    """Validate ``value`` as a finite 1-D float vector; raise :class:`InputError` naming ``name``.

    ``per`` says what one entry stands for (``"link"``, ``"joint"``) in the message on a wrong
    size; a vector that is not per link (a tip point, a force) leaves it empty.
    """
    try:
        array: FloatArray = np.array(value, dtype=float)  # a copy, which the chain then owns
    except (TypeError, ValueError) as exc:
        raise InputError(name, value, "must be a list of numbers") from exc
    if array.ndim == 0:
        array = array.reshape(1)
    if array.ndim != 1:
        raise InputError(name, value, "must be a one-dimensional list of numbers")
    if size is not None and array.size != size:
        entries = "1 entry" if size == 1 else f"{size} entries"
        raise InputError(
            name, value, f"must have {entries}{f', one per {per}' if per else ''}, not {array.size}"
        )
    if array.size and _all_above(array, 0.0 if positive or nonnegative else -math.inf, inclusive=nonnegative):
        array.setflags(write=False)  # the common case; else the checks below say which entry
        return array
    bad = ~np.isfinite(array)
    if bad.any():
        raise InputError(name, value, f"entry {int(np.argmax(bad)) + 1} is not finite")
    if positive and (array <= 0).any():
        i = int(np.argmax(array <= 0))
        raise InputError(name, value, f"entry {i + 1} is {array[i]:g}; it must be positive")
    if nonnegative and (array < 0).any():
        i = int(np.argmax(array < 0))
        raise InputError(name, value, f"entry {i + 1} is {array[i]:g}; it must be zero or positive")
    array.setflags(write=False)
    return array


def check_magnitudes(name: str, values: FloatArray) -> None:
    """Refuse non-zero entries outside :data:`~stiffchain.model.limits.MAGNITUDE_RANGE` (see its reason).

    Chain values and loads alike: products of forces and lengths must stay finite.
    """
    low, high = MAGNITUDE_RANGE
    if values.size <= SHORT_VECTOR:  # the common case without numpy's calls on a tiny array
        if all(low <= abs(x) <= high or x == 0.0 for x in values.tolist()):
            return
        magnitude = np.abs(values)
    else:
        magnitude = np.abs(values)
        if low <= magnitude.min() and magnitude.max() <= high:  # the common case
            return
    bad = (magnitude != 0) & ((magnitude < low) | (magnitude > high))
    if bad.any():
        i = int(np.argmax(bad))
        shown: object = values.tolist() if values.size <= 8 else f"[... {values.size} values]"
        where = f"entry {i + 1} is {values[i]:g}; " if values.size > 1 else ""
        raise InputError(
            name,
            float(values[0]) if values.size == 1 else shown,
            f"{where}non-zero values must lie within {low:g} to {high:g} (choose the units) so that "
            "forces, energies and their squares stay inside the floating-point range",
        )


def _all_above(array: FloatArray, low: float, *, inclusive: bool) -> bool:
    """Whether every entry is finite and above ``low`` (or equal to it, ``inclusive``); nan fails.

    A short vector is read as a list: two numpy reductions cost more than its arithmetic.
    """
    if array.size <= SHORT_VECTOR:
        if inclusive:
            return all(low <= x < math.inf for x in array.tolist())
        return all(low < x < math.inf for x in array.tolist())
    smallest, largest = float(array.min()), float(array.max())  # nan fails both tests
    return (low <= smallest if inclusive else low < smallest) and largest < math.inf


def _axial(value: ArrayLike | None, n: int) -> FloatArray:
    """Validated axial spring rates ``(n,)``: ``inf`` (rigid) by default or where given, one for all."""
    if value is None:
        out = np.full(n, np.inf)
    else:
        try:
            raw = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InputError("axial_stiffness", value, "must be a number or a list of numbers") from exc
        if raw.ndim == 0:
            raw = np.full(n, float(raw))
        rigid = np.isposinf(raw) if raw.ndim == 1 else np.zeros(0, dtype=bool)
        checked = as_vector(
            "axial_stiffness", np.where(rigid, 1.0, raw).tolist(), n, positive=True, per="link"
        )
        check_magnitudes("axial_stiffness", checked)
        out = np.where(rigid, np.inf, checked)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False, init=False)
class Chain:
    """A serial chain of ``n`` rigid links and ``n`` elastic joints, validated on construction.

    Parameters
    ----------
    link_lengths : (n,)
        Link lengths ``L_j > 0``.
    joint_stiffness : (n,)
        Rotational spring rates ``k_i >= 0``; entry 1 is the base joint, 0 a passive joint.
    initial_angles : (n,), optional
        Unloaded relative joint angles ``q0`` in radians; default straight (all zero).
    tip : {"roller", "free"}
        Tip condition, see the module docstring.
    axial_stiffness : (n,) or float, optional
        Rate ``a_j > 0`` of an axial (prismatic) spring along each link (force per length);
        one number stands for every link.  Default rigid (``inf``): the paper's chain.
    support : {"pinned", "clamped"}, optional
        The held tip a ``tip="roller"`` chain stands for (the tip condition itself is a
        :class:`~stiffchain.mechanics.loading.LoadCase`'s): its passive joints are counted
        against what that support holds (:func:`mechanism_reason`).  ``"free"``, ``"roller"``
        or None, or any other tip, is the tip itself; any other value is refused.

    Examples
    --------
    >>> chain = Chain.uniform(4, length=1.0, stiffness=1.0)
    >>> chain.n, chain.tip
    (4, 'roller')
    """

    link_lengths: FloatArray
    joint_stiffness: FloatArray
    initial_angles: FloatArray
    tip: TipCondition
    axial_stiffness: FloatArray
    support: str

    def __init__(
        self,
        link_lengths: ArrayLike,
        joint_stiffness: ArrayLike,
        initial_angles: ArrayLike | None = None,
        tip: TipCondition = "roller",
        *,
        axial_stiffness: ArrayLike | None = None,
        support: str | None = None,
    ) -> None:
        # written out (not the dataclass's own) so that callers may pass any array-like: the
        # fields hold validated read-only float arrays
        lengths = as_vector("link_lengths", link_lengths, positive=True)
        n = lengths.size
        if n == 0:
            raise InputError("link_lengths", link_lengths, "a chain needs at least one link")
        check_links("link_lengths", n)
        stiffness = as_vector("joint_stiffness", joint_stiffness, n, nonnegative=True, per="joint")
        check_magnitudes("link_lengths", lengths)
        check_magnitudes("joint_stiffness", stiffness)
        fields = self.__dict__  # the fields, and the derived values known from the arguments
        if initial_angles is None:
            angles = np.zeros(n)
            angles.setflags(write=False)
            fields["is_straight"] = True
        else:
            angles = as_vector("initial_angles", initial_angles, n, per="joint")
        if tip not in TIP_CONDITIONS:
            raise InputError("tip", tip, f"must be one of {', '.join(TIP_CONDITIONS)}")
        if axial_stiffness is None:
            fields["axially_rigid"] = True
        if support is not None and not (isinstance(support, str) and support in HELD_FREEDOMS):
            raise InputError("support", support, f"must be one of {', '.join(HELD_FREEDOMS)}, or None")
        held = tip == "roller" and support in ("pinned", "clamped")
        fields.update(
            link_lengths=lengths,
            joint_stiffness=stiffness,
            initial_angles=angles,
            tip=tip,
            axial_stiffness=_axial(axial_stiffness, n),
            support=support if held else tip,
        )
        self._check_not_a_mechanism()

    def _check_not_a_mechanism(self) -> None:
        if self.tip == "roller" and self.n < 2:
            held = "on a roller" if self.support == "roller" else self.support
            raise InputError(
                "link_lengths",
                self.link_lengths.tolist(),
                f"a chain with its tip {held} needs at least two links",
            )
        why = mechanism_reason(self.joint_stiffness, self.support)
        if why is not None:
            raise InputError("joint_stiffness", self.joint_stiffness.tolist(), why)

    @classmethod
    def uniform(
        cls,
        links: int,
        *,
        length: float = 1.0,
        stiffness: float = 1.0,
        base_stiffness: float | None = None,
        tip: TipCondition = "roller",
        initial_angles: ArrayLike | None = None,
        axial_stiffness: float | None = None,
        support: str | None = None,
    ) -> Chain:
        """A chain of ``links`` equal links and equal joints; ``base_stiffness`` sets joint 1 apart.

        One number for ``initial_angles`` stands for every joint, as in model files;
        ``support`` is the held tip a roller chain stands for (see the class).

        >>> Chain.uniform(3, initial_angles=0.01).initial_angles.tolist()
        [0.01, 0.01, 0.01]
        """
        size = check_links("links", links)

        def one(name: str, value: ArrayLike, *, positive: bool = False, nonnegative: bool = False) -> float:
            if type(value) in (float, int):  # the common case without arrays; else the full checks
                number = float(value)  # type: ignore[arg-type]
                low, high = MAGNITUDE_RANGE
                if (number > 0 or (number == 0 and not positive)) and (number == 0 or low <= number <= high):
                    return number
            checked = as_vector(name, value, 1, positive=positive, nonnegative=nonnegative)
            check_magnitudes(name, checked)
            return float(checked[0])

        k = np.full(size, one("stiffness", stiffness, nonnegative=True))
        if base_stiffness is not None:
            k[0] = one("base_stiffness", base_stiffness, nonnegative=True)
        lengths = np.full(size, one("length", length, positive=True))
        if initial_angles is not None and np.ndim(initial_angles) == 0:
            initial_angles = np.full(size, as_vector("initial_angles", initial_angles, 1)[0])
        try:
            return cls(lengths, k, initial_angles, tip, axial_stiffness=axial_stiffness, support=support)
        except InputError as exc:
            if exc.argument == "joint_stiffness" and base_stiffness is not None and k[0] == 0 and k[1:].all():
                # only the base joint is passive, and base_stiffness made it so: name that
                raise InputError("base_stiffness", base_stiffness, exc.why) from None
            raise

    @classmethod
    def from_lists(
        cls,
        link_lengths: Sequence[float] | ArrayLike,
        joint_stiffness: Sequence[float] | ArrayLike,
        initial_angles: ArrayLike | None = None,
        tip: TipCondition = "roller",
    ) -> Chain:
        """Build a chain from plain sequences (the arrays are validated and copied)."""
        return cls(link_lengths, joint_stiffness, initial_angles, tip)

    def in_units(self, length: float, stiffness: float) -> Chain:
        """The same chain with lengths in units of ``length`` and stiffnesses in units of ``stiffness``.

        Solvers of homogeneous problems use it (the buckling force scales as ``k/L``, the
        mode shapes not at all) to work in units of the chain's own scales.

        Parameters
        ----------
        length, stiffness : float
            The units, both positive and finite (not checked: a solver's own scales).

        Returns
        -------
        Chain
            ``link_lengths / length``, ``joint_stiffness / stiffness``, axial rates in units of
            ``stiffness / length**2``, the same angles and tip.

        Notes
        -----
        Not validated again on purpose: a positive scaling keeps every property checked at
        construction, and the scaled values of a chain with a wide spread of its own may fall
        outside ``MAGNITUDE_RANGE`` (which bounds what a user gives, not what a solver uses).
        """
        scaled = object.__new__(Chain)
        lengths, k = self.link_lengths / length, self.joint_stiffness / stiffness
        axial = self.axial_stiffness * (length**2 / stiffness)
        for array in (lengths, k, axial):
            array.setflags(write=False)
        for name, value in (
            ("link_lengths", lengths),
            ("joint_stiffness", k),
            ("initial_angles", self.initial_angles),
            ("tip", self.tip),
            ("axial_stiffness", axial),
            ("support", self.support),
        ):
            object.__setattr__(scaled, name, value)
        return scaled

    @property
    def n(self) -> int:
        """Number of links (and joints)."""
        return int(self.link_lengths.size)

    @cached_property
    def total_length(self) -> float:
        """Sum of the link lengths."""
        return float(self.link_lengths.sum())

    @cached_property
    def axially_rigid(self) -> bool:
        """True when no link has an axial spring (the paper's chain)."""
        return bool(np.all(np.isposinf(self.axial_stiffness)))

    @cached_property
    def is_straight(self) -> bool:
        """True when the unloaded chain is straight (all initial angles zero)."""
        return not bool(np.any(self.initial_angles))

    def strain_energy(self, joint_angles: ArrayLike) -> float:
        """Strain energy ``1/2 sum_i k_i (q_i - q0_i)^2`` of relative joint angles ``q : (n,)``.

        >>> round(Chain.uniform(2, stiffness=2.0).strain_energy([0.1, -0.2]), 12)
        0.05
        """
        dq = np.asarray(joint_angles, dtype=float) - self.initial_angles
        return float(0.5 * np.dot(self.joint_stiffness, dq * dq))

    def to_dict(self) -> dict[str, object]:
        """Plain-data form, the same keys a model file uses."""
        return {
            "link_lengths": self.link_lengths.tolist(),
            "joint_stiffness": self.joint_stiffness.tolist(),
            "initial_angles": self.initial_angles.tolist(),
            "tip": self.tip,
            **({} if self.axially_rigid else {"axial_stiffness": self.axial_stiffness.tolist()}),
        }

    def __repr__(self) -> str:
        def short(values: FloatArray) -> str:
            if values.size <= 8:
                return repr(values.tolist())
            head = ", ".join(f"{v!r}" for v in values[:3].tolist())
            return f"[{head}, ... ({values.size} values)]"

        return (
            f"Chain(n={self.n}, link_lengths={short(self.link_lengths)}, "
            f"joint_stiffness={short(self.joint_stiffness)}, "
            f"initial_angles={short(self.initial_angles)}, tip={self.tip!r}"
            + ("" if self.axially_rigid else f", axial_stiffness={short(self.axial_stiffness)}")
            + ")"
        )


def require_rigid(chain: Chain, function: str) -> None:
    """Refuse a chain with axial springs in ``function``, which models rigid links only.

    The paper's solvers (roller paths, equilibrium searches, energy maps, the buckling modes of
    :func:`~stiffchain.critical.modes.buckling`) are written for rigid links; the general-loads
    core (:class:`~stiffchain.mechanics.loading.Potential`, the load-controlled path and the
    critical load factor) takes axial springs.  A silent rigid answer would be wrong.
    """
    if not chain.axially_rigid:
        raise InputError(
            "axial_stiffness",
            chain.axial_stiffness.tolist() if chain.n <= 8 else f"[... {chain.n} values]",
            f"{function} models rigid links: use the load-controlled solvers (load_path, "
            "loaded_equilibrium, critical_load_factor) for a chain with axial springs",
        )
