"""critical_load_factor: straight chains under axial tip loads and gravity, with and without axial springs.

References: ``critical_force`` (a tip load alone), an independent dense generalised eigensolve in
absolute angles (``scipy.linalg.eigh`` of ``G x = mu K_theta x`` on the null space of the tip rows),
the continuum heavy column (first zero of ``J_{-1/3}``) and the column under its weight and a tip
load (Airy functions), the closed form of the uniform chain with axial springs, and the
stability index of the nonlinear potential on both sides of the critical load factor.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import pytest
import scipy.linalg
import scipy.special
from numpy.typing import NDArray
from scipy.optimize import brentq

from stiffchain.critical import BucklingMode, LoadFactorResult, buckling, critical_force, critical_load_factor
from stiffchain.critical.loads import axial_compression
from stiffchain.errors import InputError
from stiffchain.mechanics.loading import LoadCase, Potential
from stiffchain.mechanics.stability import classify
from stiffchain.model.chain import Chain

FloatArray = NDArray[np.float64]
TIPS = ("free", "roller", "pinned", "clamped")
RIGID_TIPS = ("free", "roller")  # a rigid chain held at both ends is refused (statically indeterminate)


def case_for(tip: str, chain: Chain, **loads: object) -> LoadCase:
    """A load case with the tip held (where it is held) at the straight chain's tip."""
    point = (chain.total_length, 0.0) if tip != "free" else (0.0, 0.0)
    return LoadCase(tip, point=point, **loads)  # type: ignore[arg-type]


def dense_load_factors(chain: Chain, tip: str, compression: FloatArray, lengths: FloatArray) -> FloatArray:
    """Positive ``lam`` of ``K_theta x = lam G x`` on the tip rows, ascending: dense, in absolute angles."""
    n = chain.n
    d = np.eye(n) - np.eye(n, k=-1)  # q = D theta
    k_theta = d.T @ np.diag(chain.joint_stiffness) @ d
    g = np.diag(compression * lengths)
    rows = []
    if tip != "free":
        rows.append(lengths)
    if tip == "clamped":
        rows.append(np.eye(n)[-1])
    z = scipy.linalg.null_space(np.array(rows)) if rows else np.eye(n)
    mu = scipy.linalg.eigh(z.T @ g @ z, z.T @ k_theta @ z, eigvals_only=True)
    mu = mu[mu > 1e-12 * np.abs(mu).max()]
    return np.sort(1.0 / mu)


def random_chain(rng: np.random.Generator, n: int, tip: str) -> Chain:
    lengths = rng.uniform(0.3, 2.0, n)
    k = rng.uniform(0.2, 3.0, n)
    return Chain(lengths, k, tip="free" if tip == "free" else "roller")


def random_case(rng: np.random.Generator, chain: Chain, tip: str, *, compress: bool = False) -> LoadCase:
    """Random masses, gravity along the axis of either sign (``compress``: towards the base), a
    compressive tip load or none."""
    n = chain.n
    force = -rng.uniform(0.0, 1.0) if rng.random() < 0.7 else 0.0
    sign = -1.0 if compress else rng.choice([-1.0, 1.0])
    return case_for(
        tip,
        chain,
        force=(force, 0.0),
        gravity=(sign * rng.uniform(0.5, 2.0), 0.0),
        link_mass=rng.uniform(0.0, 1.0, n),
        joint_mass=rng.uniform(0.0, 0.5, n),
        tip_mass=rng.uniform(0.0, 0.5),
    )


# --- a tip load alone: the critical force ----------------------------------------------------


@pytest.mark.parametrize("n", [2, 3, 7, 40, 500])
@pytest.mark.parametrize("tip", ["roller", "free"])
def test_tip_load_alone_is_critical_force(n: int, tip: str) -> None:
    rng = np.random.default_rng(n)
    chain = random_chain(rng, n, tip)
    load = 0.37
    result = critical_load_factor(chain, case_for(tip, chain, force=(-load, 0.0)))
    assert result.success
    assert abs(result.critical_load_factor * load / critical_force(chain) - 1.0) < 1e-10


def test_passive_joint_under_roller_is_critical_force() -> None:
    chain = Chain([1.0, 0.7, 1.3, 0.9], [0.0, 1.0, 2.0, 0.5])
    result = critical_load_factor(chain, case_for("roller", chain, force=(-2.0, 0.0)), modes=3)
    assert_rel(result.load_factors * 2.0, np.array([m.load for m in _modes(chain)]), 1e-10)


@pytest.mark.parametrize("tip", ["roller", "pinned", "clamped"])
@pytest.mark.parametrize("passive", [0, 2, 4])
def test_passive_joint_under_held_tips_matches_dense_eigensolve(tip: str, passive: int) -> None:
    rng = np.random.default_rng(passive)
    k = rng.uniform(0.5, 2.0, 5)
    k[passive] = 0.0
    axial = rng.uniform(50.0, 200.0, 5) if tip != "roller" else None
    chain = Chain(rng.uniform(0.5, 1.5, 5), k, axial_stiffness=axial)
    case = random_case(rng, chain, tip, compress=True)
    result = critical_load_factor(chain, case, modes=2)
    assert result.success
    for i, lam in enumerate(result.load_factors):
        compression, lengths = held_state(chain, case, lam)
        assert abs(dense_load_factors(chain, tip, compression, lengths)[i] - 1.0) < 1e-9


def held_state(chain: Chain, case: LoadCase, lam: float) -> tuple[FloatArray, FloatArray]:
    """Independently: the links' compressions and lengths at ``lam``; a held tip's axial reaction keeps
    the sum of the spring-shortened lengths at the held point."""
    compression = lam * axial_compression(chain, case)
    if case.tip in ("pinned", "clamped"):
        f = 1.0 / chain.axial_stiffness
        shortening = chain.total_length - case.held_point(chain)[0]
        compression = compression + (shortening - compression @ f) / f.sum()
    return compression, chain.link_lengths - compression / chain.axial_stiffness


def _modes(chain: Chain) -> tuple[BucklingMode, ...]:
    return buckling(chain).modes


def assert_rel(actual: FloatArray, expected: FloatArray, rtol: float) -> None:
    np.testing.assert_allclose(actual, expected, rtol=rtol, atol=0.0)


# --- any axial load pattern: against the dense generalised eigensolve -----------------------


@pytest.mark.parametrize("tip", RIGID_TIPS)
def test_random_chains_and_masses_match_dense_eigensolve(tip: str) -> None:
    rng = np.random.default_rng({"free": 1, "roller": 2, "pinned": 3, "clamped": 4}[tip])
    for _ in range(25):
        n = int(rng.integers(3, 14))
        chain = random_chain(rng, n, tip)
        case = random_case(rng, chain, tip)
        modes = min(2, n - {"free": 0, "roller": 1, "pinned": 1, "clamped": 2}[tip])
        result = critical_load_factor(chain, case, modes=modes)
        reference = dense_load_factors(chain, tip, result.compression, chain.link_lengths)
        expected = np.full(modes, np.inf)
        expected[: min(modes, reference.size)] = reference[:modes]
        found = result.load_factors
        assert np.array_equal(np.isinf(found), np.isinf(expected)), (found, expected)
        finite = np.isfinite(expected)
        assert_rel(found[finite], expected[finite], 1e-9)
        assert result.success, result.message


def test_compression_is_the_weight_carried_beyond_each_link() -> None:
    chain = Chain.uniform(3, tip="free")
    case = LoadCase(
        "free",
        force=(-1.0, 0.0),
        gravity=(-2.0, 0.0),
        link_mass=[1.0, 2.0, 3.0],
        joint_mass=[5.0, 0.5, 0.25],
        tip_mass=0.125,
    )
    result = critical_load_factor(chain, case)
    # N_j = P + g (m_j / 2 + sum_{i>j} (m_i + M_i) + M_tip)
    expected = 1.0 + 2.0 * np.array([0.5 + 2 + 3 + 0.5 + 0.25, 1.0 + 3 + 0.25, 1.5]) + 2.0 * 0.125
    assert_rel(result.compression, expected, 1e-14)


def test_modes_are_the_dense_eigenvectors() -> None:
    rng = np.random.default_rng(7)
    rigid = random_chain(rng, 9, "clamped")
    chain = Chain(rigid.link_lengths, rigid.joint_stiffness, axial_stiffness=rng.uniform(100.0, 300.0, 9))
    case = random_case(rng, chain, "clamped", compress=True)
    result = critical_load_factor(chain, case, modes=3)
    n = chain.n
    d = np.eye(n) - np.eye(n, k=-1)
    k_theta = d.T @ np.diag(chain.joint_stiffness) @ d
    assert result.success and np.all(np.isfinite(result.load_factors))
    for mode in result.modes:
        compression, lengths = held_state(chain, case, mode.load_factor)
        assert_rel(mode.lengths, lengths, 1e-12)
        g = np.diag(compression * lengths)
        theta = mode.link_angles
        assert abs(np.linalg.norm(theta) - 1) < 1e-14 and abs(np.linalg.norm(mode.joint_angles) - 1) < 1e-14
        assert_rel(np.cumsum(mode.joint_angles) / np.linalg.norm(np.cumsum(mode.joint_angles)), theta, 1e-12)
        # K_theta x - lam G x lies in the span of the tip rows (the reactions)
        rows = np.array([lengths, np.eye(n)[-1]])
        assert abs(rows @ theta).max() < 1e-13
        r = k_theta @ theta - g @ theta
        reaction = np.linalg.lstsq(rows.T, r, rcond=None)[0]
        assert np.linalg.norm(r - rows.T @ reaction) < 1e-10 * np.linalg.norm(k_theta @ theta)


def test_long_chain_lanczos_matches_dense() -> None:
    rng = np.random.default_rng(11)
    chain = random_chain(rng, 400, "roller")
    case = random_case(rng, chain, "roller", compress=True)
    result = critical_load_factor(chain, case, modes=3)
    assert "lanczos" in result.solver or "arpack" in result.solver
    reference = dense_load_factors(chain, "roller", result.compression, chain.link_lengths)
    assert_rel(result.load_factors, reference[:3], 1e-9)


@pytest.mark.parametrize("tip", RIGID_TIPS)
def test_scale_invariance(tip: str) -> None:
    """``lam`` depends on k / (N L): k -> a k, L -> b L, the loads kept, gives lam -> (a / b) lam."""
    rng = np.random.default_rng(5)
    chain = random_chain(rng, 6, tip)
    lam = critical_load_factor(
        chain, random_case(np.random.default_rng(9), chain, tip, compress=True)
    ).critical_load_factor
    assert np.isfinite(lam)
    for a, b in ((1e3, 1.0), (1.0, 1e-3), (1e-2, 1e2)):
        scaled = Chain(chain.link_lengths * b, chain.joint_stiffness * a, tip=chain.tip)
        case = random_case(np.random.default_rng(9), scaled, tip, compress=True)
        got = critical_load_factor(scaled, case).critical_load_factor
        assert abs(got / (lam * a / b) - 1) < 1e-12


def test_hanging_chain_never_buckles_and_tension_stiffens() -> None:
    chain = Chain.uniform(8, tip="free", base_stiffness=2.0)
    hanging = LoadCase("free", gravity=(1.0, 0.0), link_mass=1.0)  # gravity along +x: every link in tension
    result = critical_load_factor(chain, hanging, modes=2)
    assert result.success and np.all(np.isinf(result.load_factors))
    tip_only = LoadCase("free", force=(-1.0, 0.0))
    both = LoadCase("free", force=(-1.0, 0.0), gravity=(0.05, 0.0), link_mass=1.0)
    lam_tip = critical_load_factor(chain, tip_only).critical_load_factor
    lam_both = critical_load_factor(chain, both).critical_load_factor
    assert lam_both > lam_tip
    reference = dense_load_factors(
        chain, "free", critical_load_factor(chain, both).compression, chain.link_lengths
    )
    assert_rel(np.array([lam_both]), reference[:1], 1e-10)


# --- the heavy column: the continuum --------------------------------------------------------


def heavy_column_critical() -> float:
    """``q L^3 / EI`` of the clamped-free column under its weight: ``(9/4) j^2``, ``J_{-1/3}(j) = 0``."""
    j = brentq(lambda x: scipy.special.jv(-1.0 / 3.0, x), 1.0, 2.5, xtol=1e-15)
    return float(2.25 * j * j)


def column_with_tip_load_critical(ei: float, length: float, weight: float, load: float) -> float:
    """Load factor of a clamped-free column under ``lam`` times a weight per length and a tip load.

    The slope ``theta(s)`` from the tip obeys ``EI theta'' + (P + q s) theta = 0``, ``theta'(0) = 0``,
    ``theta(L) = 0``: Airy functions of ``-z``, ``z = (q / EI)^(1/3) (s + P / q)``.
    """

    def det(lam: float) -> float:
        alpha = (lam * weight / ei) ** (1.0 / 3.0)
        z0, z1 = alpha * load / weight, alpha * (length + load / weight)
        _, aip0, _, bip0 = scipy.special.airy(-z0)
        ai1, _, bi1, _ = scipy.special.airy(-z1)
        return float(aip0 * bi1 - bip0 * ai1)

    grid = np.linspace(1e-6, 50.0, 5001)
    values = np.array([det(t) for t in grid])
    i = int(np.flatnonzero(np.sign(values[:-1]) != np.sign(values[1:]))[0])
    return float(brentq(det, grid[i], grid[i + 1], xtol=1e-15))


def hencky_column(n: int, ei: float, length: float) -> Chain:
    """``k = EI/a`` and the clamp ``2 EI/a``: second-order convergence to the continuum."""
    a = length / n
    return Chain.uniform(n, length=a, stiffness=ei / a, base_stiffness=2 * ei / a, tip="free")


def test_heavy_column_bessel_closed_form_matches_its_value() -> None:
    assert abs(heavy_column_critical() - 7.8373) < 1e-4


def test_heavy_column_converges_at_second_order() -> None:
    ei, length, density, g = 2.0, 3.0, 0.5, 1.5
    exact = heavy_column_critical()
    sizes = np.array([16, 32, 64, 128])
    errors = []
    for n in sizes:
        chain = hencky_column(int(n), ei, length)
        case = LoadCase("free", gravity=(-g, 0.0), link_mass=density * length / n)  # gravity compresses
        value = critical_load_factor(chain, case).critical_load_factor * density * g * length**3 / ei
        errors.append(abs(value / exact - 1))
    slope = np.polyfit(np.log(sizes), np.log(errors), 1)[0]
    assert -2.05 < slope < -1.95
    assert errors[-1] < 5e-5


def test_weight_and_tip_load_converge_to_airy_closed_form() -> None:
    ei, length, density, g, load = 2.0, 3.0, 0.5, 1.0, 0.3
    exact = column_with_tip_load_critical(ei, length, density * g, load)
    # the two limits of the closed form: Euler's pi^2 EI / (4 L^2) and the heavy column
    assert (
        abs(column_with_tip_load_critical(ei, length, 1e-9, 1.0) / (np.pi**2 * ei / (4 * length**2)) - 1)
        < 1e-6
    )
    sizes = np.array([16, 32, 64, 128])
    errors = []
    for n in sizes:
        case = LoadCase("free", force=(-load, 0.0), gravity=(-g, 0.0), link_mass=density * length / n)
        lam = critical_load_factor(hencky_column(int(n), ei, length), case).critical_load_factor
        errors.append(abs(lam / exact - 1))
    slope = np.polyfit(np.log(sizes), np.log(errors), 1)[0]
    assert -2.05 < slope < -1.95
    assert errors[-1] < 5e-5


# --- axial (prismatic) springs ---------------------------------------------------------------


def uniform_axial_closed_form(critical: float, axial: float, length: float) -> float:
    """``P`` with ``P (L - P / a) = P_cr0 L`` (smaller root, stable form); ``inf`` without one."""
    disc = 1.0 - 4.0 * critical / (axial * length)
    return float(2.0 * critical / (1.0 + np.sqrt(disc))) if disc >= 0 else np.inf


@pytest.mark.parametrize("tip", ["roller", "free"])
@pytest.mark.parametrize("axial", [1e6, 100.0, 20.0, 3.0])
def test_uniform_chain_with_axial_springs_meets_closed_form(
    tip: Literal["roller", "free"], axial: float
) -> None:
    chain = Chain.uniform(6, length=0.5, stiffness=2.0, tip=tip, axial_stiffness=axial)
    rigid = critical_force(Chain.uniform(6, length=0.5, stiffness=2.0, tip=tip))
    load = 0.5
    result = critical_load_factor(chain, case_for(tip, chain, force=(-load, 0.0)))
    expected = uniform_axial_closed_form(rigid, axial, 0.5)
    if np.isfinite(expected):
        assert result.modes[0].success
        assert abs(result.critical_load_factor * load / expected - 1) < 1e-12
    else:
        assert np.isinf(result.critical_load_factor)


def test_axial_compliance_shifts_the_critical_force_at_first_order() -> None:
    """The relative rise of the critical force is ``P_cr0 / (a L)`` (the axial strain) to first order."""
    length, k = 1.0, 1.0
    rigid = critical_force(Chain.uniform(5, length=length, stiffness=k))
    for axial in (1e2, 1e3, 1e4):
        chain = Chain.uniform(5, length=length, stiffness=k, axial_stiffness=axial)
        lam = critical_load_factor(chain, case_for("roller", chain, force=(-1.0, 0.0))).critical_load_factor
        strain = rigid / (axial * length)
        shift = lam / rigid - 1
        assert abs(shift / strain - 1) < 3 * strain  # the next term: 2 strain^2


@pytest.mark.parametrize("tip", ["free", "roller"])
def test_nonlinear_stability_changes_at_the_axial_critical_factor(tip: str) -> None:
    rng = np.random.default_rng(3)
    n = 5
    chain = Chain(
        rng.uniform(0.5, 1.5, n),
        rng.uniform(0.5, 2.0, n),
        tip="free" if tip == "free" else "roller",
        axial_stiffness=rng.uniform(20.0, 60.0, n),
    )
    case = case_for(tip, chain, force=(-0.3, 0.0), gravity=(-1.0, 0.0), link_mass=rng.uniform(0.1, 0.5, n))
    lam = critical_load_factor(chain, case).critical_load_factor
    rigid = critical_load_factor(Chain(chain.link_lengths, chain.joint_stiffness, tip=chain.tip), case)
    assert lam > rigid.critical_load_factor * (1 + 1e-3)  # the shift is visible at these rates
    theta = np.zeros(n)
    nu = np.zeros(case.constraint_count)
    for factor, index in ((1 - 1e-6, 0), (1 + 1e-6, 1)):
        state = classify(Potential(chain, case.scaled(lam * factor)), theta, nu)
        assert state.index == index, (factor, state)


def test_axial_springs_match_a_dense_root() -> None:
    """Random chain, gravity and tip load, axial springs: the root of the dense ``mu_1(lam) = 1``."""
    rng = np.random.default_rng(21)
    n = 7
    chain = Chain(
        rng.uniform(0.5, 1.5, n), rng.uniform(0.5, 2.0, n), axial_stiffness=rng.uniform(1.0, 4.0, n)
    )
    case = case_for(
        "roller", chain, force=(-0.4, 0.0), gravity=(-1.0, 0.0), joint_mass=rng.uniform(0.0, 0.5, n)
    )
    result = critical_load_factor(chain, case)
    compression = result.compression

    def excess(lam: float) -> float:
        lengths = chain.link_lengths - lam * compression / chain.axial_stiffness
        return float(1.0 / dense_load_factors(chain, "roller", lam * compression, lengths)[0] - 1.0)

    rigid = dense_load_factors(chain, "roller", compression, chain.link_lengths)[0]
    expected = brentq(excess, 0.5 * rigid, rigid * 1.5, xtol=1e-14)
    assert result.success
    assert abs(result.critical_load_factor / expected - 1) < 1e-10
    assert_rel(
        result.modes[0].lengths, chain.link_lengths - expected * compression / chain.axial_stiffness, 1e-9
    )


def test_pinned_tip_with_axial_springs_carries_the_tip_load_itself() -> None:
    """Held at the unloaded tip, the pin takes the whole tip load: the chain is never compressed."""
    chain = Chain.uniform(4, axial_stiffness=10.0)
    tip_load = LoadCase("pinned", force=(-1.0, 0.0), point=(4.0, 0.0))
    assert np.isinf(critical_load_factor(chain, tip_load).critical_load_factor)
    # held short of the tip by 0.01: the links carry 0.01 a / n... = the precompression; weight adds to it
    weight = LoadCase("pinned", gravity=(-1.0, 0.0), link_mass=1.0, point=(3.9, 0.0))
    result = critical_load_factor(chain, weight)
    assert np.isfinite(result.critical_load_factor) and result.success


# --- bad input -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("loads", "argument"),
    [
        ({"force": (-1.0, 0.1)}, "force"),
        ({"force": (-1.0, 0.0), "moment": 0.5}, "moment"),
        ({"gravity": (-1.0, 0.2), "link_mass": 1.0}, "gravity"),
    ],
)
def test_transverse_loads_are_refused_by_name(loads: dict[str, object], argument: str) -> None:
    chain = Chain.uniform(4, tip="free")
    with pytest.raises(InputError) as info:
        critical_load_factor(chain, LoadCase("free", **loads))  # type: ignore[arg-type]
    assert info.value.argument == argument


def test_tip_conditions_off_the_axis_are_refused_by_name() -> None:
    chain = Chain.uniform(4)
    bad = {
        "roller_angle": LoadCase("roller", force=(-1.0, 0.0), point=(4.0, 0.0), roller_angle=0.3),
        "point": LoadCase("pinned", force=(-1.0, 0.0), point=(4.0, 0.5)),
        "tip_angle": LoadCase("clamped", force=(-1.0, 0.0), point=(4.0, 0.0), tip_angle=0.1),
    }
    for argument, case in bad.items():
        with pytest.raises(InputError) as info:
            critical_load_factor(chain, case)
        assert info.value.argument == argument
    with pytest.raises(InputError) as info:
        critical_load_factor(
            Chain.uniform(4, initial_angles=0.1), LoadCase("roller", force=(-1.0, 0.0), point=(4, 0))
        )
    assert info.value.argument == "initial_angles"
    with pytest.raises(InputError) as info:
        critical_load_factor(chain, case_for("roller", chain, force=(-1.0, 0.0)), modes=4)
    assert info.value.argument == "modes"


def test_result_to_dict_is_plain_data() -> None:
    chain = Chain.uniform(3, tip="free")
    result = critical_load_factor(chain, LoadCase("free", force=(-1.0, 0.0)), modes=2)
    assert isinstance(result, LoadFactorResult)
    data = result.to_dict()
    assert data["critical_load_factor"] == result.critical_load_factor
    assert len(data["modes"]) == 2  # type: ignore[arg-type]


@pytest.mark.parametrize("tip", RIGID_TIPS)
def test_nonlinear_stability_changes_at_the_rigid_critical_factor(tip: str) -> None:
    """The core potential's stability index of the straight state: 0 just below ``lam_cr``, 1 just above."""
    rng = np.random.default_rng(17)
    chain = random_chain(rng, 6, tip)
    case = random_case(rng, chain, tip, compress=True)
    lam = critical_load_factor(chain, case).critical_load_factor
    assert np.isfinite(lam)
    theta = np.zeros(chain.n)
    nu = np.zeros(case.constraint_count)
    for factor, index in ((1 - 1e-7, 0), (1 + 1e-7, 1)):
        assert classify(Potential(chain, case.scaled(lam * factor)), theta, nu).index == index


@pytest.mark.parametrize("tip", ["pinned", "clamped"])
def test_held_tip_with_axial_springs_against_the_core_potential(tip: str) -> None:
    """Held short of its tip, the chain is precompressed by the reaction ``R(lam)``: with ``nu = (R, 0..)``
    the straight state meets the core potential's constraints exactly and its index flips at ``lam_cr``."""
    rng = np.random.default_rng(2)
    n = 5
    chain = Chain(rng.uniform(0.5, 1.5, n), rng.uniform(0.5, 2, n), axial_stiffness=rng.uniform(20, 60, n))
    held = chain.total_length - 0.01
    link_mass = rng.uniform(0.1, 0.5, n)
    case = LoadCase(tip, force=(-0.2, 0), gravity=(-1, 0), link_mass=link_mass, point=(held, 0))  # type: ignore[arg-type]
    result = critical_load_factor(chain, case)
    assert result.success
    lam = result.critical_load_factor
    flexibility = 1.0 / chain.axial_stiffness
    for factor, index in ((1 - 1e-6, 0), (1 + 1e-6, 1)):
        t = lam * factor
        dead = axial_compression(chain, case)
        reaction = (chain.total_length - held - t * dead @ flexibility) / flexibility.sum()
        nu = np.zeros(case.constraint_count)
        nu[0] = reaction
        potential = Potential(chain, case.scaled(t))
        assert abs(potential.constraints(np.zeros(n), nu)).max() < 1e-14
        assert potential.residual_norm(np.zeros(n), nu) < 1e-14
        assert classify(potential, np.zeros(n), nu).index == index


# --- the command line -------------------------------------------------------------------------


def cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    from stiffchain.cli import main

    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_reports_the_load_factor_beside_the_buckling_keys(capsys: pytest.CaptureFixture[str]) -> None:
    import json

    argv = (
        "--links",
        "12",
        "--length",
        "0.25",
        "--stiffness",
        "8",
        "--base-stiffness",
        "16",
        "--tip",
        "free",
    )
    loads = ("--force", "-0.5", "0", "--gravity", "-2", "0", "--link-mass", "0.1", "--tip-mass", "0.3")
    code, out, err = cli(capsys, "critical", *argv, *loads, "--json")
    assert code == 0 and err == ""
    data = json.loads(out)
    chain = Chain.uniform(12, length=0.25, stiffness=8.0, base_stiffness=16.0, tip="free")
    case = LoadCase("free", force=(-0.5, 0.0), gravity=(-2.0, 0.0), link_mass=0.1, tip_mass=0.3)
    assert data["critical_load_factor"] == critical_load_factor(chain, case).critical_load_factor
    assert data["critical_force"] == buckling(chain).critical_force  # the existing keys stay
    assert data["load_factor"]["modes"][0]["status"] == 0 and data["status"] == 0
    code, out, _ = cli(capsys, "critical", *argv, *loads)
    assert code == 0 and f"critical load factor: {data['critical_load_factor']:.12g}" in out


@pytest.mark.parametrize(
    ("extra", "flag"),
    [
        (("--force", "-1", "0.2"), "--force"),
        (("--force", "-1", "0", "--moment", "0.1"), "--moment"),
        (("--gravity", "-1", "0.5", "--link-mass", "1"), "--gravity"),
        (("--link-mass", "1"), "--link-mass"),
        (("--tip", "clamped"), "loads"),
        (("--force", "-1", "0", "--tip", "roller", "--roller-angle", "0.2"), "--roller-angle"),
    ],
)
def test_cli_bad_input_is_one_line_and_exit_2(
    capsys: pytest.CaptureFixture[str], extra: tuple[str, ...], flag: str
) -> None:
    code, out, err = cli(capsys, "critical", "--links", "5", "--stiffness", "1", *extra)
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and flag in err


def test_cli_held_tip_with_axial_springs_reports_the_load_factor(capsys: pytest.CaptureFixture[str]) -> None:
    import json

    argv = ("--links", "6", "--stiffness", "1", "--tip", "clamped", "--at", "5.999", "0")
    loads = ("--gravity", "-1", "0", "--link-mass", "0.2", "--axial-stiffness", "200")
    code, out, _ = cli(capsys, "critical", *argv, *loads, "--json")
    chain = Chain.uniform(6, axial_stiffness=200.0)
    case = LoadCase("clamped", gravity=(-1.0, 0.0), link_mass=0.2, point=(5.999, 0.0))
    expected = critical_load_factor(chain, case)
    assert code == 0 and expected.success and np.isfinite(expected.critical_load_factor)
    assert json.loads(out)["critical_load_factor"] == expected.critical_load_factor


@pytest.mark.parametrize("tip", ["free", "roller"])
@pytest.mark.parametrize("axial", [False, True])
def test_load_path_bifurcates_at_the_critical_load_factor(tip: str, axial: bool) -> None:
    """An independent method: the core's load-controlled path refines its bifurcation at ``lam_cr``."""
    from stiffchain.continuation.loaded import load_path

    rng = np.random.default_rng(3)
    n = 6
    chain = Chain(
        rng.uniform(0.5, 1.5, n),
        rng.uniform(0.5, 2, n),
        tip="free" if tip == "free" else "roller",
        axial_stiffness=rng.uniform(20, 60, n) if axial else None,
    )
    case = case_for(tip, chain, force=(-0.3, 0), gravity=(-1, 0), link_mass=rng.uniform(0.1, 0.5, n))
    lam = critical_load_factor(chain, case).critical_load_factor
    path = load_path(chain, case, load_max=1.5 * lam, steps=30)
    assert path.critical_kind == "bifurcation"
    assert abs(path.critical_load_factor / lam - 1) < 1e-9
