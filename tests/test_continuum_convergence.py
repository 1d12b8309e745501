"""Hencky chains under dead loads converge at O(1/n^2) to the elastica (issue 9, item 8).

The continuum references (``continuum.py`` beside this file) are checked first, each by two
independent derivations; then uniform chains of ``n`` links ``a = l / n`` with joint
stiffness ``k = EI / a`` and a base spring ``2 EI / a`` (the clamp as half a link: the
chain's link angles are then the midpoint values of ``theta(s)``) are loaded with the core
(:class:`Potential` and :func:`newton`) and compared with the continuum at ``n = 10 ... 160``
(to 1280 in the slow run): the observed order from successive halvings of ``a`` is 2.  With
a base spring ``EI / a`` the order drops to 1.

Chain link ``j`` (1-based) spans ``s in [(j - 1) a, j a]``; the tip position of the chain
is the midpoint rule of ``int e(theta) ds``, and its last link's angle stands for the
continuum's tip angle.  Where ``theta'(l) = 0`` (tip forces, gravity) that is second order
too; under a tip moment the last link's angle is the arc's at ``l - a / 2``, a first-order
quantity, so there only the tip position is compared with the arc.
"""

from __future__ import annotations

import functools
import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy.linalg import eigh

import continuum
from continuum import TipState
from stiffchain.mechanics.loading import LoadCase, Potential
from stiffchain.mechanics.newton import KKTSystem, NewtonOptions, newton
from stiffchain.mechanics.stability import classify
from stiffchain.model.chain import Chain
from stiffchain.results import Status

# --- 1. the continuum references, each two ways ------------------------------------------

AGREE = 1e-9  # two derivations of one reference agree to this (they reach ~1e-13)
SLOW = pytest.mark.slow  # the references past the loads the chains are compared at


@pytest.mark.parametrize("ratio", [pytest.param(1.02, marks=SLOW), pytest.param(1.2, marks=SLOW), 2.0])
def test_axial_load_elliptic_matches_collocation_and_shooting(ratio: float) -> None:
    load = ratio * continuum.axial_critical_load()
    elliptic = continuum.axial_tip_load(load)
    bvp = continuum.elastica_bvp(force=(-load, 0.0), guess_tip_angle=1.5)
    shooting = continuum.elastica_shooting(force=(-load, 0.0), tip_angle_bracket=(0.05, 3.1))
    np.testing.assert_allclose(bvp.as_array(), elliptic.as_array(), rtol=0, atol=AGREE)
    np.testing.assert_allclose(shooting.as_array(), elliptic.as_array(), rtol=0, atol=AGREE)


def test_axial_load_near_buckling_follows_the_koiter_expansion() -> None:
    # P / P_cr = 1 + alpha^2 / 8 + O(alpha^4): the branch leaves the critical load as it must
    for ratio in (1.0001, 1.001):
        alpha = continuum.axial_tip_load(ratio * continuum.axial_critical_load()).angle
        assert alpha**2 / 8 == pytest.approx(ratio - 1.0, rel=2 * (ratio - 1.0))


def test_axial_load_below_buckling_is_refused() -> None:
    with pytest.raises(ValueError, match="not past the critical load"):
        continuum.axial_tip_load(0.99 * continuum.axial_critical_load())


@pytest.mark.parametrize("load", [0.01, pytest.param(1.0, marks=SLOW), 3.0, pytest.param(10.0, marks=SLOW)])
def test_transverse_load_elliptic_matches_collocation_and_shooting(load: float) -> None:
    elliptic = continuum.transverse_tip_load(load)
    bvp = continuum.elastica_bvp(force=(0.0, load), guess_tip_angle=1.0)
    shooting = continuum.elastica_shooting(force=(0.0, load), tip_angle_bracket=(1e-3, 1.57))
    np.testing.assert_allclose(bvp.as_array(), elliptic.as_array(), rtol=0, atol=AGREE)
    np.testing.assert_allclose(shooting.as_array(), elliptic.as_array(), rtol=0, atol=AGREE)


def test_transverse_load_small_has_the_linear_beam_deflection() -> None:
    # y = W l^3 / (3 EI), tip angle W l^2 / (2 EI) to first order in W
    load = 1e-4
    tip = continuum.transverse_tip_load(load)
    assert tip.y == pytest.approx(load / 3.0, rel=1e-6)
    assert tip.angle == pytest.approx(load / 2.0, rel=1e-6)


@pytest.mark.parametrize("moment", [0.5, 2.0, pytest.param(6.0, marks=SLOW)])
def test_tip_moment_arc_matches_collocation_and_shooting(moment: float) -> None:
    arc = continuum.tip_moment(moment)
    bvp = continuum.elastica_bvp(moment=moment, guess_tip_angle=0.0)
    shooting = continuum.elastica_shooting(moment=moment, tip_angle_bracket=(moment - 1.0, moment + 1.0))
    np.testing.assert_allclose(bvp.as_array(), arc.as_array(), rtol=0, atol=AGREE)
    np.testing.assert_allclose(shooting.as_array(), arc.as_array(), rtol=0, atol=AGREE)


def test_heavy_column_critical_bessel_matches_collocation() -> None:
    assert continuum.HEAVY_COLUMN_CRITICAL == pytest.approx(7.8373, abs=1e-4)  # the textbook figure
    assert continuum.heavy_column_critical_bvp() == pytest.approx(continuum.HEAVY_COLUMN_CRITICAL, abs=AGREE)


def test_heavy_column_past_buckling_collocation_matches_shooting() -> None:
    weight = (-1.2 * continuum.HEAVY_COLUMN_CRITICAL, 0.0)
    bvp = continuum.elastica_bvp(weight=weight, guess_tip_angle=1.0)
    shooting = continuum.elastica_shooting(weight=weight, tip_angle_bracket=(0.3, 2.0))
    np.testing.assert_allclose(bvp.as_array(), shooting.as_array(), rtol=0, atol=AGREE)
    assert bvp.angle > 1.0  # well past buckling, not the straight column


def test_references_scale_with_length_and_bending_stiffness() -> None:
    # dimensionless groups P l^2 / EI, M l / EI, q l^3 / EI; lengths scale with l
    length, stiffness = 0.6, 2.0
    unit = continuum.transverse_tip_load(3.0)
    si = continuum.transverse_tip_load(3.0 * stiffness / length**2, length, stiffness)
    np.testing.assert_allclose([si.x / length, si.y / length, si.angle], unit.as_array(), rtol=0, atol=1e-12)
    q_si = continuum.heavy_column_critical(length, stiffness)
    assert q_si * length**3 / stiffness == pytest.approx(continuum.HEAVY_COLUMN_CRITICAL, rel=1e-14)
    assert continuum.heavy_column_critical_bvp(length, stiffness) == pytest.approx(q_si, rel=1e-9)


# --- 2. the discrete chains, loaded with the core -----------------------------------------

FloatArray = NDArray[np.float64]

CLAMP = 2.0  # base spring 2 EI / a: the clamp as half a link, second order
HALF_CLAMP = 1.0  # base spring EI / a, the same as the other joints: first order
LOAD_STEPS = 20
LATERAL = 0.1  # the imperfection of a buckling case: a lateral tip force, this times the axial load
RELEASE_STEPS = 5  # the imperfection is taken off in this many steps at the full load
NEWTON = NewtonOptions(tol=1e-13, max_iter=100)
SIZES = (10, 20, 40, 80, 160)  # the chains cost ~0.05 s each, whatever n
SLOW_SIZES = (10, 20, 40, 80, 160, 320, 640, 1280)
AGREE_H1 = 1e-9  # loaded_equilibrium and this file's Newton reach the same state to this (rad)


@dataclass(frozen=True)
class Loading:
    """One of the four continuum cases in units ``l = EI = 1`` (loads ``P l^2/EI`` etc.).

    ``weight`` is the load per unit length ``q g_hat``.  The chain carries it as equal link
    masses ``m``, which the chain model spreads uniformly along each link, under a gravity
    ``g``: ``q = m |g| / a`` is the continuum's weight per unit length.
    """

    name: str
    force: tuple[float, float] = (0.0, 0.0)
    moment: float = 0.0
    weight: tuple[float, float] = (0.0, 0.0)

    @property
    def buckles(self) -> bool:
        """An axial load past its critical value: the straight state must be left by a push."""
        return self.force[1] == 0.0 and self.weight[1] == 0.0 and self.moment == 0.0

    @property
    def axial_load(self) -> float:
        """The magnitude of the axial load resultant at the clamp, ``|F| + |w| l``."""
        return float(np.hypot(*self.force) + np.hypot(*self.weight))

    @functools.cache  # noqa: B019 (four module-level instances, each computed once)
    def reference(self) -> TipState:
        """The continuum tip (elliptic, closed form or, for the heavy column, shooting)."""
        if self.weight != (0.0, 0.0):
            return continuum.elastica_shooting(weight=self.weight, tip_angle_bracket=(0.3, 2.0))
        if self.moment:
            return continuum.tip_moment(self.moment)
        if self.force[1] == 0.0:
            return continuum.axial_tip_load(-self.force[0])
        return continuum.transverse_tip_load(self.force[1])


AXIAL = Loading("axial tip load, 2 P_cr", force=(-2.0 * continuum.axial_critical_load(), 0.0))
TRANSVERSE = Loading("transverse tip load, W l^2/EI = 3", force=(0.0, 3.0))
MOMENT = Loading("tip moment, M l/EI = 2", moment=2.0)
HEAVY = Loading("own weight, 1.2 q_cr", weight=(-1.2 * continuum.HEAVY_COLUMN_CRITICAL, 0.0))
LOADINGS = (AXIAL, TRANSVERSE, MOMENT, HEAVY)


def hencky_chain(n: int, clamp: float = CLAMP, length: float = 1.0, stiffness: float = 1.0) -> Chain:
    """``n`` links ``a = l / n``, joints ``EI / a``, the base joint ``clamp EI / a``, free tip."""
    a = length / n
    return Chain.uniform(
        n, length=a, stiffness=stiffness / a, base_stiffness=clamp * stiffness / a, tip="free"
    )


def chain_load(
    loading: Loading,
    chain: Chain,
    factor: float,
    lateral: float,
    *,
    length: float = 1.0,
    stiffness: float = 1.0,
    gravity: float = 1.0,
) -> LoadCase:
    """The chain's :class:`LoadCase` of ``loading`` at ``factor`` of its loads, in the chain's units.

    ``lateral`` adds a tip force ``(0, lateral * axial load)``: the imperfection.  Loads scale
    as ``F ~ EI / l^2``, ``M ~ EI / l``, ``q ~ EI / l^3``; the weight is carried by link
    masses ``m = q a / gravity`` under the acceleration ``gravity`` (times ``factor``).
    """
    force = factor * np.array(loading.force) * stiffness / length**2
    force[1] += lateral * loading.axial_load * stiffness / length**2
    weight = np.array(loading.weight) * stiffness / length**3
    q = float(np.hypot(*weight))
    acceleration = factor * gravity * weight / q if q else np.zeros(2)
    mass = q * float(chain.link_lengths[0]) / gravity  # q = m |g| / a
    return LoadCase(
        "free",
        force=force,
        moment=factor * loading.moment * stiffness / length,
        gravity=acceleration,
        link_mass=mass,
    )


@dataclass(frozen=True)
class Solved:
    """A chain's loaded equilibrium at the full load (no imperfection)."""

    potential: Potential
    theta: FloatArray
    nu: FloatArray

    def tip(self) -> FloatArray:
        """``[x, y, tip angle]`` in the chain's units."""
        p = self.potential.tip(self.theta)
        return np.array([p[0], p[1], self.theta[-1]])


def load_chain(
    loading: Loading,
    n: int,
    clamp: float = CLAMP,
    *,
    length: float = 1.0,
    stiffness: float = 1.0,
    gravity: float = 1.0,
) -> Solved:
    """Load the straight chain in :data:`LOAD_STEPS` steps (Newton warm-started from the last).

    A buckling case carries the lateral imperfection up with the load and sheds it in
    :data:`RELEASE_STEPS` steps at the full load, so Newton follows the stable bent branch.
    """
    chain = hencky_chain(n, clamp, length, stiffness)
    push = LATERAL if loading.buckles else 0.0
    steps = [(t, push) for t in np.linspace(0.0, 1.0, LOAD_STEPS + 1)[1:]]
    steps += [(1.0, push * u) for u in np.linspace(1.0, 0.0, RELEASE_STEPS + 1)[1:]]
    theta = np.zeros(n)
    nu = np.zeros(0)
    potential = Potential(chain, LoadCase("free"))
    for factor, lateral in steps:
        case = chain_load(
            loading, chain, factor, lateral, length=length, stiffness=stiffness, gravity=gravity
        )
        potential = Potential(chain, case)
        out = newton(KKTSystem(potential), theta, nu, NEWTON)
        assert out.converged, f"{loading.name}, n = {n}, load {factor:g}: {out.message}"
        theta, nu = out.theta, out.z
    return Solved(potential, theta, nu)


def observed_orders(errors: FloatArray) -> FloatArray:
    """``log2(e_n / e_2n)`` of errors at successive doublings of ``n`` (rows: sizes)."""
    ratios: FloatArray = np.log2(errors[:-1] / errors[1:])
    return ratios


@dataclass(frozen=True)
class Convergence:
    """Errors ``|chain tip - continuum tip|`` of ``[x, y, angle]`` at each size, and the states."""

    sizes: tuple[int, ...]
    errors: FloatArray
    states: tuple[Solved, ...]


def convergence(loading: Loading, sizes: tuple[int, ...], clamp: float = CLAMP) -> Convergence:
    """Load a chain of each size and compare its tip with the continuum's."""
    reference = loading.reference().as_array()
    states = tuple(load_chain(loading, n, clamp) for n in sizes)
    errors = np.array([np.abs(state.tip() - reference) for state in states])
    return Convergence(sizes, errors, states)


def compared_columns(loading: Loading) -> list[int]:
    """``[x, y, angle]`` columns that converge to the continuum (not the tip angle under a moment)."""
    return [0, 1] if loading.moment else [0, 1, 2]


def check_second_order(loading: Loading, sizes: tuple[int, ...]) -> None:
    result = convergence(loading, sizes)
    orders = observed_orders(result.errors[:, compared_columns(loading)])
    np.testing.assert_allclose(orders, 2.0, rtol=0, atol=0.2, err_msg=f"{loading.name}: {result.errors}")
    for state in result.states:
        assert classify(state.potential, state.theta, state.nu).index == 0, loading.name
    if loading.buckles:
        assert np.all(result.errors[:, 2] < 0.1)  # on the bent branch, not the straight state


@pytest.mark.parametrize("loading", LOADINGS, ids=lambda loading: loading.name.split(",")[0])
def test_chain_converges_at_second_order_with_the_half_link_clamp(loading: Loading) -> None:
    check_second_order(loading, SIZES)


@pytest.mark.slow
@pytest.mark.parametrize("loading", LOADINGS, ids=lambda loading: loading.name.split(",")[0])
def test_chain_converges_at_second_order_up_to_1280_links(loading: Loading) -> None:
    check_second_order(loading, SLOW_SIZES)


def test_chain_converges_at_first_order_with_a_full_link_clamp() -> None:
    result = convergence(TRANSVERSE, SIZES, clamp=HALF_CLAMP)
    np.testing.assert_allclose(observed_orders(result.errors), 1.0, rtol=0, atol=0.2)
    # the clamp of half a link is the more accurate by far already at 10 links
    assert np.all(convergence(TRANSVERSE, SIZES[:1]).errors < 0.1 * result.errors[:1])


@pytest.mark.slow
@pytest.mark.parametrize("loading", LOADINGS, ids=lambda loading: loading.name.split(",")[0])
def test_every_case_converges_at_first_order_with_a_full_link_clamp(loading: Loading) -> None:
    # from 20 links: at 10 the buckling cases are not yet in the asymptotic range (order 0.7)
    result = convergence(loading, SLOW_SIZES[1:], clamp=HALF_CLAMP)
    columns = [0, 1] if loading.moment else [0, 1, 2]  # the tip moment's last angle is exact here
    np.testing.assert_allclose(observed_orders(result.errors[:, columns]), 1.0, rtol=0, atol=0.2)


def critical_load_factor(chain: Chain, case: LoadCase) -> float:
    """The smallest ``lam`` at which the straight chain under ``lam * case`` loses stability.

    The Hessian at the straight state is ``H(lam) = H(0) - lam G`` with ``G = H(0) - H(1)``
    (the core's own Hessians), so ``lam`` is the least eigenvalue of ``H(0) x = lam G x``
    (dense: an independent check, not the O(n) path).
    """
    straight, none = np.zeros(chain.n), np.zeros(0)

    def dense(potential: Potential) -> FloatArray:
        d, e = potential.hessian(straight, none)
        matrix: FloatArray = np.diag(d) + np.diag(e, 1) + np.diag(e, -1)
        return matrix

    unloaded = dense(Potential(chain, LoadCase("free")))
    geometric = unloaded - dense(Potential(chain, case))
    return float(eigh(unloaded, geometric, eigvals_only=True, subset_by_index=[0, 0])[0])


@pytest.mark.parametrize(("clamp", "order"), [(CLAMP, 2.0), (HALF_CLAMP, 1.0)], ids=["2EI/a", "EI/a"])
@pytest.mark.parametrize("kind", ["tip load", "own weight"])
def test_critical_loads_converge(kind: str, clamp: float, order: float) -> None:
    # Euler's pi^2 EI / (4 l^2) and the heavy column's 7.837 EI / l^3 (Bessel)
    errors = []
    for n in SIZES:
        chain = hencky_chain(n, clamp)
        if kind == "tip load":
            case, reference = LoadCase("free", force=(-1.0, 0.0)), continuum.axial_critical_load()
        else:
            a = float(chain.link_lengths[0])
            case, reference = (
                LoadCase("free", gravity=(-1.0, 0.0), link_mass=a),
                continuum.HEAVY_COLUMN_CRITICAL,
            )
        errors.append(abs(critical_load_factor(chain, case) - reference))
    np.testing.assert_allclose(observed_orders(np.array(errors)), order, rtol=0, atol=0.2)


def test_straight_state_past_buckling_is_unstable() -> None:
    # the stability test that the bent states pass can fail: the straight column at 2 P_cr
    chain = hencky_chain(20)
    potential = Potential(chain, chain_load(AXIAL, chain, 1.0, 0.0))
    straight = newton(KKTSystem(potential), np.zeros(20), np.zeros(0), NEWTON)
    assert straight.converged
    np.testing.assert_array_equal(straight.theta, 0.0)
    assert classify(potential, straight.theta, straight.z).index >= 1


@pytest.mark.parametrize("n", [10, 80])
def test_tip_moment_has_the_exact_discrete_solution(n: int) -> None:
    # every joint carries the tip moment: q_i = M / k_i, so theta_j = (j - 1/2) M a / EI
    solved = load_chain(MOMENT, n)
    k = solved.potential.chain.joint_stiffness
    joint_angles = np.diff(solved.theta, prepend=0.0)
    np.testing.assert_allclose(joint_angles, MOMENT.moment / k, rtol=1e-12, atol=0)
    # the tip is the midpoint sum of the arc: sin(M l) / M times (M a / 2) / sin(M a / 2)
    half = MOMENT.moment / (2 * n)
    arc = continuum.tip_moment(MOMENT.moment)
    np.testing.assert_allclose(
        solved.tip()[:2], np.array([arc.x, arc.y]) * half / np.sin(half), rtol=1e-12, atol=1e-15
    )
    # the last link's angle is the arc's at its centre, l - a / 2
    assert solved.tip()[2] == pytest.approx(MOMENT.moment * (1 - 0.5 / n), rel=1e-12)


@pytest.mark.parametrize("loading", [TRANSVERSE, HEAVY], ids=["transverse", "own weight"])
def test_chain_in_si_units_gives_the_same_dimensionless_tip(loading: Loading) -> None:
    length, stiffness = 0.6, 2.0  # m, N m^2: loads F ~ EI/l^2, q ~ EI/l^3, link masses in kg
    unit = load_chain(loading, 20).tip()
    si = load_chain(loading, 20, length=length, stiffness=stiffness, gravity=9.81).tip()
    np.testing.assert_allclose(si / np.array([length, length, 1.0]), unit, rtol=0, atol=1e-12)


class LoadedStateLike(Protocol):
    """What this file reads of a ``LoadedState``."""

    @property
    def theta(self) -> FloatArray: ...
    @property
    def stable(self) -> bool: ...
    @property
    def message(self) -> str: ...
    @property
    def status(self) -> Status: ...


def _loaded_equilibrium() -> Callable[[Chain, LoadCase], LoadedStateLike] | str:
    """H1's ``stiffchain.continuation.loaded.loaded_equilibrium``, or why it cannot be had."""
    name = "stiffchain.continuation.loaded.loaded_equilibrium (H1)"
    try:
        module = importlib.import_module("stiffchain.continuation.loaded")
    except ImportError as exc:
        return f"{name} cannot be imported in this tree: {exc}"
    found: Callable[[Chain, LoadCase], LoadedStateLike] | None = getattr(module, "loaded_equilibrium", None)
    return found if found is not None else f"{name} is not in this tree"


@pytest.mark.parametrize("loading", LOADINGS, ids=lambda loading: loading.name.split(",")[0])
def test_loaded_equilibrium_reaches_the_same_state(loading: Loading) -> None:
    loaded_equilibrium = _loaded_equilibrium()
    if isinstance(loaded_equilibrium, str):
        pytest.skip(loaded_equilibrium)
    mine = load_chain(loading, 20)
    chain = mine.potential.chain
    state = loaded_equilibrium(chain, chain_load(loading, chain, 1.0, 0.0))
    assert state.status == Status.SUCCESS and state.stable, state.message
    # a buckled column may bend to either side: the mirror image -theta is the same state
    theta = state.theta if not loading.buckles or state.theta[-1] * mine.theta[-1] > 0 else -state.theta
    np.testing.assert_allclose(theta, mine.theta, rtol=0, atol=AGREE_H1)
