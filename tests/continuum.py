"""Continuum references for the loaded-chain convergence tests: the inextensible elastica.

A rod of length ``l`` and bending stiffness ``EI``, clamped at the origin along ``+x``, with
the tangent angle ``theta(s)`` along its arc length ``s``.  Dead loads in the base frame: a
tip force ``F``, a tip moment ``M`` (counter-clockwise) and a weight ``w`` per unit length
(the force on each element, ``w = q g_hat``).  The force carried across the section at ``s``
by the part beyond it is ``N(s) = F + w (l - s)``, so the moment balance of that part,
differentiated once, is

.. math:: EI \\theta'' = N_x(s) \\sin\\theta - N_y(s) \\cos\\theta,
          \\qquad \\theta(0) = 0, \\quad EI \\theta'(l) = M,

the Euler-Lagrange equation of ``V = int EI theta'^2 / 2 - F . p - M theta(l) - int w . r``.
The tip is ``p = int_0^l (cos theta, sin theta) ds``.

Each reference has two independent derivations:

* :func:`axial_tip_load` and :func:`transverse_tip_load` in elliptic integrals (below),
  :func:`tip_moment` in closed form (a circular arc), :func:`heavy_column_critical` from the
  first zero of ``J_{-1/3}``;
* :func:`elastica_bvp` (collocation, :func:`scipy.integrate.solve_bvp`) and
  :func:`elastica_shooting` (the tip angle as the one unknown, :func:`scipy.integrate.solve_ivp`
  from the tip to the clamp, root by :func:`scipy.optimize.brentq`) for any load, and
  :func:`heavy_column_critical_bvp` (the linearised eigenproblem by collocation).

Elliptic forms, ``lambda^2 = P / EI`` (``P = |F|``):

* axial compression ``F = (-P, 0)``: ``EI theta'' + P sin theta = 0``, ``theta'(l) = 0``.
  With ``sin(theta/2) = k sin(phi)``, ``k = sin(alpha/2)`` (``alpha`` the tip angle), the
  clamp is ``phi = 0`` and the tip ``phi = pi/2``: ``lambda l = K(k)``,
  ``x = l (2 E(k) / K(k) - 1)``, ``y = 2 k l / K(k)`` (the branch bent to ``+y``).
* transverse ``F = (0, W)``: with ``psi = theta + pi/2`` the equation is the pendulum
  ``EI psi'' + W sin psi = 0`` from ``psi = pi/2`` at the clamp to ``psi' = 0`` at the tip;
  with ``sin(psi/2) = k sin(phi)`` the clamp is ``phi_0 = arcsin(1 / (sqrt(2) k))`` and the
  tip ``pi/2``: ``lambda l = K(k) - F(phi_0, k)``, ``x = 2 k cos(phi_0) / lambda``,
  ``y = l - 2 (E(k) - E(phi_0, k)) / lambda``, ``alpha = 2 arcsin(k) - pi/2``.

scipy's elliptic integrals take the parameter ``m = k^2``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_bvp, solve_ivp
from scipy.optimize import brentq
from scipy.special import ellipe, ellipeinc, ellipk, ellipkinc, jv

__all__ = [
    "HEAVY_COLUMN_CRITICAL",
    "TipState",
    "axial_critical_load",
    "axial_tip_load",
    "elastica_bvp",
    "elastica_shooting",
    "heavy_column_critical",
    "heavy_column_critical_bvp",
    "tip_moment",
    "transverse_tip_load",
]

FloatArray = NDArray[np.float64]

ROOT_XTOL = 1e-15  # brentq's absolute tolerance on a modulus or angle (its rtol is at rounding)
BVP_TOL = 1e-10  # solve_bvp's collocation residual tolerance (the tip then agrees to ~1e-14)
BVP_MAX_NODES = 200_000
BVP_START_NODES = 401
IVP_RTOL = 1e-13  # DOP853's tolerances for the shooting integral
IVP_ATOL = 1e-14


def _first_zero_j_minus_third() -> float:
    """The first positive zero of the Bessel function ``J_{-1/3}`` (about 1.866)."""
    return float(brentq(lambda z: float(jv(-1.0 / 3.0, z)), 1.5, 2.2, xtol=ROOT_XTOL))


#: ``q l^3 / EI`` at which a column clamped at its base buckles under its own weight: with
#: ``u = l - s`` the linearised equation is ``theta_uu + (q / EI) u theta = 0``, solved by
#: ``sqrt(u) J_{-1/3}(2/3 sqrt(q / EI) u^{3/2})`` (``theta_u = 0`` at the free top), and the
#: clamp ``theta = 0`` at ``u = l`` puts the first zero ``j`` of ``J_{-1/3}`` there:
#: ``q l^3 / EI = 9 j^2 / 4`` (about 7.837).
HEAVY_COLUMN_CRITICAL = 9.0 / 4.0 * _first_zero_j_minus_third() ** 2


@dataclass(frozen=True)
class TipState:
    """The tip of a loaded elastica: position ``(x, y)`` and tangent angle (rad)."""

    x: float
    y: float
    angle: float

    def as_array(self) -> FloatArray:
        """``[x, y, angle]``."""
        return np.array([self.x, self.y, self.angle])


def _check_positive(name: str, value: float) -> None:
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive number, not {value!r}")


def axial_critical_load(length: float = 1.0, bending_stiffness: float = 1.0) -> float:
    """Euler's load of the clamped-free column: ``pi^2 EI / (4 l^2)``."""
    return float(np.pi**2 * bending_stiffness / (4.0 * length**2))


def axial_tip_load(load: float, length: float = 1.0, bending_stiffness: float = 1.0) -> TipState:
    """The buckled cantilever under an axial compressive dead tip load ``load`` (elliptic).

    ``load`` must exceed :func:`axial_critical_load`; the branch bent towards ``+y``.
    """
    _check_positive("length", length)
    _check_positive("bending_stiffness", bending_stiffness)
    if not load > axial_critical_load(length, bending_stiffness):
        raise ValueError(f"load {load!r} is not past the critical load; the column stays straight")
    lam_l = float(np.sqrt(load / bending_stiffness)) * length
    m = float(brentq(lambda mm: float(ellipk(mm)) - lam_l, 0.0, 1.0 - 1e-16, xtol=ROOT_XTOL))
    k_full = float(ellipk(m))
    k = float(np.sqrt(m))
    return TipState(
        x=length * (2.0 * float(ellipe(m)) / k_full - 1.0),
        y=length * 2.0 * k / k_full,
        angle=2.0 * float(np.arcsin(k)),
    )


def transverse_tip_load(load: float, length: float = 1.0, bending_stiffness: float = 1.0) -> TipState:
    """The cantilever under a transverse dead tip force ``(0, load)``, ``load > 0`` (elliptic)."""
    _check_positive("load", load)
    _check_positive("length", length)
    _check_positive("bending_stiffness", bending_stiffness)
    lam = float(np.sqrt(load / bending_stiffness))

    def clamp_amplitude(m: float) -> float:
        return float(np.arcsin(min(1.0, 1.0 / np.sqrt(2.0 * m))))

    def length_gap(m: float) -> float:
        return float(ellipk(m) - ellipkinc(clamp_amplitude(m), m)) - lam * length

    m = float(brentq(length_gap, 0.5, 1.0 - 1e-16, xtol=ROOT_XTOL))
    phi0 = clamp_amplitude(m)
    k = float(np.sqrt(m))
    return TipState(
        x=2.0 * k * float(np.cos(phi0)) / lam,
        y=length - 2.0 * float(ellipe(m) - ellipeinc(phi0, m)) / lam,
        angle=2.0 * float(np.arcsin(k)) - np.pi / 2.0,
    )


def tip_moment(moment: float, length: float = 1.0, bending_stiffness: float = 1.0) -> TipState:
    """The cantilever under a tip moment: a circular arc of curvature ``M / EI`` (exact)."""
    _check_positive("length", length)
    _check_positive("bending_stiffness", bending_stiffness)
    kappa = moment / bending_stiffness
    angle = kappa * length
    if kappa == 0.0:
        return TipState(length, 0.0, 0.0)
    return TipState(float(np.sin(angle)) / kappa, (1.0 - float(np.cos(angle))) / kappa, angle)


def heavy_column_critical(length: float = 1.0, bending_stiffness: float = 1.0) -> float:
    """The critical weight per unit length ``q`` of a column clamped at its base (Bessel)."""
    _check_positive("length", length)
    _check_positive("bending_stiffness", bending_stiffness)
    return float(HEAVY_COLUMN_CRITICAL * bending_stiffness / length**3)


# --- the independent methods: collocation and shooting ------------------------------------


@dataclass(frozen=True)
class _Loads:
    force: FloatArray
    moment: float
    weight: FloatArray
    length: float
    bending_stiffness: float

    def section_force(self, s: FloatArray | float) -> tuple[FloatArray, FloatArray]:
        """``N(s) = F + w (l - s)`` as its components."""
        beyond = self.length - np.asarray(s, dtype=float)
        return self.force[0] + self.weight[0] * beyond, self.force[1] + self.weight[1] * beyond

    def curvature_rate(self, s: FloatArray | float, theta: FloatArray | float) -> FloatArray:
        """``theta''`` from the moment balance."""
        nx, ny = self.section_force(s)
        out: FloatArray = (nx * np.sin(theta) - ny * np.cos(theta)) / self.bending_stiffness
        return out


def _loads(
    length: float,
    bending_stiffness: float,
    force: tuple[float, float],
    moment: float,
    weight: tuple[float, float],
) -> _Loads:
    _check_positive("length", length)
    _check_positive("bending_stiffness", bending_stiffness)
    return _Loads(
        np.asarray(force, dtype=float),
        float(moment),
        np.asarray(weight, dtype=float),
        length,
        bending_stiffness,
    )


def elastica_bvp(
    *,
    length: float = 1.0,
    bending_stiffness: float = 1.0,
    force: tuple[float, float] = (0.0, 0.0),
    moment: float = 0.0,
    weight: tuple[float, float] = (0.0, 0.0),
    guess_tip_angle: float = 0.5,
    tol: float = BVP_TOL,
) -> TipState:
    """The loaded elastica by collocation: unknowns ``(theta, theta', x, y)`` along ``s``.

    The start is ``theta = guess_tip_angle sin(pi s / 2 l)`` (with the tip moment's
    curvature added), which picks the branch: past buckling it must not be straight.
    """
    loads = _loads(length, bending_stiffness, force, moment, weight)

    def rhs(s: FloatArray, y: FloatArray) -> FloatArray:
        return np.vstack([y[1], loads.curvature_rate(s, y[0]), np.cos(y[0]), np.sin(y[0])])

    def bc(ya: FloatArray, yb: FloatArray) -> FloatArray:
        return np.array([ya[0], yb[1] - loads.moment / bending_stiffness, ya[2], ya[3]])

    s = np.linspace(0.0, length, BVP_START_NODES)
    kappa = loads.moment / bending_stiffness
    theta = guess_tip_angle * np.sin(np.pi * s / (2.0 * length)) + kappa * s
    dtheta = guess_tip_angle * np.pi / (2.0 * length) * np.cos(np.pi * s / (2.0 * length)) + kappa
    ds = np.diff(s)
    x = np.concatenate([[0.0], np.cumsum(ds * 0.5 * (np.cos(theta[1:]) + np.cos(theta[:-1])))])
    y = np.concatenate([[0.0], np.cumsum(ds * 0.5 * (np.sin(theta[1:]) + np.sin(theta[:-1])))])
    sol = solve_bvp(rhs, bc, s, np.vstack([theta, dtheta, x, y]), tol=tol, max_nodes=BVP_MAX_NODES)
    if not sol.success:
        raise RuntimeError(f"solve_bvp failed: {sol.message}")
    end = sol.sol(length)
    return TipState(float(end[2]), float(end[3]), float(end[0]))


def elastica_shooting(
    *,
    length: float = 1.0,
    bending_stiffness: float = 1.0,
    force: tuple[float, float] = (0.0, 0.0),
    moment: float = 0.0,
    weight: tuple[float, float] = (0.0, 0.0),
    tip_angle_bracket: tuple[float, float],
) -> TipState:
    """The loaded elastica by shooting from the tip: the tip angle is the one unknown.

    Dead loads make ``theta''`` a function of ``s`` and ``theta`` alone, so ``theta(l) =
    alpha``, ``EI theta'(l) = M`` integrated back to the clamp gives ``theta(0; alpha)``
    and, on the way, the tip position ``p = int_0^l e(theta) ds``; ``alpha`` is the root of
    ``theta(0; alpha) = 0`` inside ``tip_angle_bracket`` (which selects the branch).
    """
    loads = _loads(length, bending_stiffness, force, moment, weight)

    def rhs(s: float, y: FloatArray) -> FloatArray:
        return np.array([y[1], float(loads.curvature_rate(s, y[0])), np.cos(y[0]), np.sin(y[0])])

    def integrate(alpha: float) -> FloatArray:
        start = np.array([alpha, loads.moment / bending_stiffness, 0.0, 0.0])
        sol = solve_ivp(rhs, (length, 0.0), start, method="DOP853", rtol=IVP_RTOL, atol=IVP_ATOL)
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed: {sol.message}")
        end: FloatArray = sol.y[:, -1]
        return end

    def clamp_angle(alpha: float) -> float:
        return float(integrate(alpha)[0])

    alpha = float(brentq(clamp_angle, *tip_angle_bracket, xtol=ROOT_XTOL))
    end = integrate(alpha)
    # x and y were integrated from the tip back to the clamp: they hold p(0) - p(l) = -p(l)
    return TipState(-float(end[2]), -float(end[3]), alpha)


def heavy_column_critical_bvp(
    length: float = 1.0, bending_stiffness: float = 1.0, tol: float = BVP_TOL
) -> float:
    """The critical weight ``q`` of the clamped heavy column as a collocation eigenproblem.

    ``EI theta'' + q (l - s) theta = 0``, ``theta(0) = 0``, ``theta'(l) = 0``, with the
    normalisation ``theta'(0) = 1`` and ``q`` as the unknown parameter.
    """
    _check_positive("length", length)
    _check_positive("bending_stiffness", bending_stiffness)

    def rhs(s: FloatArray, y: FloatArray, p: FloatArray) -> FloatArray:
        return np.vstack([y[1], -p[0] * (length - s) * y[0] / bending_stiffness])

    def bc(ya: FloatArray, yb: FloatArray, p: FloatArray) -> FloatArray:
        return np.array([ya[0], ya[1] - 1.0, yb[1]])

    s = np.linspace(0.0, length, BVP_START_NODES)
    guess = np.vstack(
        [
            2.0 * length / np.pi * np.sin(np.pi * s / (2.0 * length)),
            np.cos(np.pi * s / (2.0 * length)),
        ]
    )
    q0 = 8.0 * bending_stiffness / length**3
    sol = solve_bvp(rhs, bc, s, guess, p=[q0], tol=tol, max_nodes=BVP_MAX_NODES)
    if not sol.success:
        raise RuntimeError(f"solve_bvp failed: {sol.message}")
    return float(sol.p[0])
