"""Sensitivities of the eigen-forces of a straight chain to its design parameters.

The eigen-force of a mode is the stationary value of the Rayleigh quotient
(eq. 39 of the paper) on the constraint set of the tip condition:

.. math::

    P = \\frac{\\sum_i k_i q_i^2}{\\sum_j L_j \\theta_j^2}, \\qquad
    \\sum_j L_j \\theta_j = 0 \\ \\text{(roller tip only)}.

For a simple eigenvalue, differentiating the Lagrangian at the mode gives the
derivatives from the mode alone (no extra solve):

.. math::

    \\frac{\\partial P}{\\partial k_i} = \\frac{q_i^2}{\\theta^T M \\theta}, \\qquad
    \\frac{\\partial P}{\\partial L_j} = -\\frac{P\\,\\theta_j^2 + 2 f_y \\theta_j}
    {\\theta^T M \\theta},

with ``M = diag(L)`` and ``f_y`` the tip reaction of the mode.  Repeated eigen-forces
have no derivative (only directional ones); they are reported with ``repeated`` set and
``status = UNCERTAIN``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from stiffchain.critical.modes import BucklingMode, BucklingResult, Method, buckling
from stiffchain.model.chain import Chain, as_scalar, require_rigid
from stiffchain.results import Outcome, Status, deprecated_name

__all__ = ["ModeSensitivity", "ToleranceBand", "force_sensitivities", "tolerance_band"]

FloatArray = NDArray[np.float64]
REPEATED_GAP = 1e-8  # relative gap below which two eigen-forces count as repeated


@dataclass(frozen=True, eq=False)
class ModeSensitivity(Outcome):
    """Derivatives of one eigen-force.

    Attributes
    ----------
    load : float
        The eigen-force ``P`` (a load magnitude, as :attr:`BucklingMode.load`).
    d_stiffness : (n,)
        ``dP/dk_i`` for every joint (non-negative: stiffening never lowers ``P``).
    d_length : (n,)
        ``dP/dL_j`` for every link.
    repeated : bool
        True when the force is (numerically) repeated, so the derivatives are not
        defined; they are then those of the returned mode only.
    status : Status
        ``UNCERTAIN`` when ``repeated`` or the mode itself is unresolved (derived).
    message : str
        Says which (derived).
    """

    load: float
    d_stiffness: FloatArray
    d_length: FloatArray
    repeated: bool
    status: Status = field(init=False)
    message: str = field(init=False)

    def __post_init__(self) -> None:
        if not np.isfinite(self.load):
            status, message = Status.UNCERTAIN, "the mode is unresolved: no derivatives"
        elif self.repeated:
            status, message = Status.UNCERTAIN, "repeated eigen-force: derivatives of the returned mode only"
        else:
            status, message = Status.SUCCESS, "simple eigen-force"
        object.__setattr__(self, "status", status)
        object.__setattr__(self, "message", message)

    @property
    def force(self) -> float:
        """Deprecated name of :attr:`load`."""
        deprecated_name("ModeSensitivity", "force", "load")
        return self.load

    def __repr__(self) -> str:
        """One line: the force, the joint and link it is most sensitive to, the status."""
        joint = int(np.argmax(np.abs(self.d_stiffness)))
        link = int(np.argmax(np.abs(self.d_length)))
        return (
            f"ModeSensitivity(load={self.load:.6g}, {self.d_stiffness.size} joints, largest dP/dk at "
            f"joint {joint + 1}: {self.d_stiffness[joint]:.4g}, largest |dP/dL| at link {link + 1}: "
            f"{self.d_length[link]:.4g}, repeated={self.repeated}, status={int(self.status)})"
        )

    def to_dict(self, *, per_joint: bool = True) -> dict[str, object]:
        """Plain-data form for JSON output; ``per_joint=False`` keeps only the largest entries."""
        if per_joint:
            return {
                "force": self.load,
                "d_stiffness": self.d_stiffness.tolist(),
                "d_length": self.d_length.tolist(),
                "repeated": self.repeated,
            }
        joint = int(np.argmax(np.abs(self.d_stiffness)))
        link = int(np.argmax(np.abs(self.d_length)))
        return {
            "force": self.load,
            "largest_d_stiffness": {"joint": joint + 1, "value": float(self.d_stiffness[joint])},
            "largest_d_length": {"link": link + 1, "value": float(self.d_length[link])},
            "repeated": self.repeated,
        }


def mode_sensitivity(chain: Chain, mode: BucklingMode, repeated: bool = False) -> ModeSensitivity:
    """Derivatives of ``mode.load`` with respect to every ``k_i`` and ``L_j``."""
    q = mode.joint_angles
    theta = np.cumsum(q)
    lengths = chain.link_lengths
    norm = float(np.dot(lengths, theta**2))
    d_k = q**2 / norm
    d_l = -(mode.load * theta**2 + 2.0 * mode.tip_reaction * theta) / norm
    return ModeSensitivity(mode.load, d_k, d_l, repeated)


def force_sensitivities(
    chain: Chain,
    *,
    modes: int | None = 1,
    method: Method = "structured",
    result: BucklingResult | None = None,
) -> tuple[ModeSensitivity, ...]:
    """Sensitivities of the lowest ``modes`` eigen-forces (all with ``modes=None``).

    Examples
    --------
    The three-link chain with a pinned base buckles at ``P = k/L`` in the mode
    ``q ~ (1, -1, -1)``, which bends all three joints equally: a spring added at the
    pinned base would help exactly as much as stiffening either of the others:

    >>> s, = force_sensitivities(Chain.uniform(3, base_stiffness=0.0))
    >>> np.round(s.d_stiffness, 12).tolist()
    [0.5, 0.5, 0.5]
    """
    require_rigid(chain, "force_sensitivities")
    solved = result if result is not None else buckling(chain, modes=modes, method=method)
    forces = solved.forces
    out = []
    for i, mode in enumerate(solved.modes):
        gaps = np.abs(np.delete(forces, i) - mode.load)
        repeated = bool(gaps.size and gaps.min() <= REPEATED_GAP * mode.load)
        out.append(mode_sensitivity(chain, mode, repeated))
    return tuple(out)


@dataclass(frozen=True)
class ToleranceBand(Outcome):
    """First-order bounds of the critical force when every parameter is uncertain.

    ``worst_low``/``worst_high`` take each parameter at the end of its tolerance that
    lowers/raises the force (a linear worst case); ``std`` is the first-order standard
    deviation for independent parameters with the tolerances read as standard
    deviations; ``status`` and ``message`` are those of the sensitivity of the first mode
    it is built on.
    """

    nominal: float
    worst_low: float
    worst_high: float
    std: float
    status: Status = Status.SUCCESS
    message: str = "simple eigen-force"

    def __repr__(self) -> str:
        """One line: the four bounds and the status (as a number, like every other result)."""
        return (
            f"ToleranceBand(nominal={self.nominal:.6g}, worst_low={self.worst_low:.6g}, "
            f"worst_high={self.worst_high:.6g}, std={self.std:.6g}, status={int(self.status)})"
        )

    def to_dict(self) -> dict[str, object]:
        """Plain data for JSON output: the four bounds."""
        return {
            "nominal": self.nominal,
            "worst_low": self.worst_low,
            "worst_high": self.worst_high,
            "std": self.std,
        }


def tolerance_band(
    chain: Chain,
    *,
    stiffness_tolerance: float = 0.0,
    length_tolerance: float = 0.0,
    method: Method = "structured",
) -> ToleranceBand:
    """How far the critical force can move when ``k`` and ``L`` vary by relative tolerances.

    Examples
    --------
    ``P`` is homogeneous of degree one in the stiffnesses, so a 5 % tolerance on every
    spring moves the critical force by at most 5 %:

    >>> band = tolerance_band(Chain.uniform(4), stiffness_tolerance=0.05)
    >>> round(band.worst_low / band.nominal, 12), round(band.worst_high / band.nominal, 12)
    (0.95, 1.05)
    """
    require_rigid(chain, "tolerance_band")
    from stiffchain.errors import InputError

    checked: dict[str, float] = {}
    for name, value in (("stiffness_tolerance", stiffness_tolerance), ("length_tolerance", length_tolerance)):
        number = as_scalar(name, value)  # a string, None or a list is refused by name
        if not 0.0 <= number < 1.0:
            raise InputError(name, value, "must be a relative tolerance in [0, 1)")
        checked[name] = number
    stiffness_tolerance, length_tolerance = checked["stiffness_tolerance"], checked["length_tolerance"]
    (s,) = force_sensitivities(chain, modes=1, method=method)
    spread = np.concatenate(
        [
            s.d_stiffness * chain.joint_stiffness * stiffness_tolerance,
            s.d_length * chain.link_lengths * length_tolerance,
        ]
    )
    swing = float(np.abs(spread).sum())
    return ToleranceBand(
        s.load, s.load - swing, s.load + swing, float(np.sqrt(np.sum(spread**2))), s.status, s.message
    )
