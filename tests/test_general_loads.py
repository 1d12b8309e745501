"""The general-loads core (issue 9): tip force at any angle, tip moment, gravity on link, joint and
tip masses, axial springs and the four tip conditions, each derivative of the one Potential checked
against finite differences of the function below it, on random chains and in SI units."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from numpy.typing import NDArray

import stiffchain
from stiffchain.errors import InputError
from stiffchain.mechanics.loading import LoadCase, Potential
from stiffchain.mechanics.newton import KKTSystem, NewtonOptions, newton
from stiffchain.mechanics.stability import classify
from stiffchain.model.chain import Chain

FloatArray = NDArray[np.float64]
TIPS = ("free", "roller", "pinned", "clamped")
Case = tuple[Chain, LoadCase, FloatArray, FloatArray]


def _random_case(
    rng: np.random.Generator, n: int, tip: str, axial: bool, scale: tuple[float, float] = (1.0, 1.0)
) -> Case:
    length, stiffness = scale
    lengths = length * rng.uniform(0.5, 1.5, n)
    k = stiffness * rng.uniform(0.5, 2.0, n)
    q0 = rng.uniform(-0.4, 0.4, n)
    a = stiffness / length**2 * rng.uniform(20.0, 200.0, n) if axial else None
    chain = Chain(lengths, k, q0, "free", axial_stiffness=a)
    force = stiffness / length * rng.uniform(-0.3, 0.3, 2)
    case = LoadCase(
        tip,  # type: ignore[arg-type]
        force=force,
        point=length * rng.uniform(-1, 1, 2),
        roller_angle=float(rng.uniform(-1, 1)),
        moment=float(stiffness * rng.uniform(-0.2, 0.2)),
        gravity=(stiffness / length * rng.uniform(-0.1, 0.1), -stiffness / length * 0.2),
        link_mass=rng.uniform(0.0, 1.0, n),
        joint_mass=rng.uniform(0.0, 0.5, n),
        tip_mass=float(rng.uniform(0.0, 1.0)),
        tip_angle=float(rng.uniform(-1, 1)),
    )
    theta = np.cumsum(q0) + rng.uniform(-0.3, 0.3, n)
    nu = stiffness / length * rng.uniform(-0.5, 0.5, case.constraint_count)
    if tip == "clamped":
        nu[-1] *= length
    return chain, case, theta, nu


def _fd(f: Callable[[FloatArray], object], x: FloatArray, h: float) -> FloatArray:
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = h
        cols.append((np.asarray(f(x + e)) - np.asarray(f(x - e))) / (2 * h))
    return np.asarray(np.array(cols).T, dtype=np.float64)


@pytest.mark.parametrize("tip", TIPS)
@pytest.mark.parametrize("axial", [False, True])
@pytest.mark.parametrize("scale", [(1.0, 1.0), (0.3, 500.0)])
@pytest.mark.parametrize("n", [1, 2, 5])
def test_every_derivative_matches_finite_differences(
    tip: str, axial: bool, scale: tuple[float, float], n: int
) -> None:
    """Gradient, Hessian, constraint rows, the KKT symmetry and corner, the load-factor column."""
    rng = np.random.default_rng(7 + TIPS.index(tip) + 10 * axial + 100 * n)
    chain, case, theta, nu = _random_case(rng, n, tip, axial, scale)
    pot = Potential(chain, case)
    k, h = scale[1], 1e-6
    g = pot.gradient(theta, nu)
    if not axial:
        # the Lagrangian V + nu . c (with axial springs the extensions are eliminated at
        # (theta, nu), and the gradient is checked through the Hessian and the free tip's test)
        g_fd = _fd(lambda t: pot.energy(t, nu) + float(np.dot(nu, pot.constraints(t, nu))), theta, h)
        np.testing.assert_allclose(g, g_fd, rtol=1e-6, atol=1e-7 * k)
    d, e = pot.hessian(theta, nu)
    hess = np.diag(d) + np.diag(e, 1) + np.diag(e, -1)
    np.testing.assert_allclose(hess, _fd(lambda t: pot.gradient(t, nu), theta, h), rtol=1e-6, atol=1e-7 * k)
    b = pot.constraint_rows(theta, nu)
    if pot.m:
        b_fd = _fd(lambda t: pot.constraints(t, nu), theta, h)
        np.testing.assert_allclose(b, b_fd, rtol=1e-6, atol=1e-8)
        # the KKT matrix is symmetric: d(gradient)/d nu = B^T; d(constraints)/d nu = corner
        hn = 1e-2 * k  # gradient and constraints are quadratic in nu: central differences are exact
        np.testing.assert_allclose(_fd(lambda v: pot.gradient(theta, v), nu, hn), b.T, rtol=1e-6, atol=1e-8)
        c_nu = _fd(lambda v: pot.constraints(theta, v), nu, hn)
        np.testing.assert_allclose(c_nu, pot.corner(theta), rtol=1e-6, atol=1e-12 / k)
    # the load factor's column
    dg, dc = pot.load_derivative(theta, nu, case)

    def at(t: float) -> tuple[FloatArray, FloatArray]:
        p = Potential(chain, case.scaled(t))
        return p.gradient(theta, nu), p.constraints(theta, nu)

    ht = 1e-6
    (gp, cp), (gm, cm) = at(1 + ht), at(1 - ht)
    np.testing.assert_allclose(dg, (gp - gm) / (2 * ht), rtol=1e-6, atol=1e-8 * k)
    np.testing.assert_allclose(dc, (cp - cm) / (2 * ht), rtol=1e-6, atol=1e-9 * scale[0])


def test_axial_gradient_is_the_energy_gradient_of_a_free_tip() -> None:
    """Free tip: the reduced energy's gradient is the gradient (the extensions at their optimum)."""
    rng = np.random.default_rng(3)
    for n in (1, 3, 6):
        chain, case, theta, nu = _random_case(rng, n, "free", True)
        pot = Potential(chain, case)
        g_fd = _fd(pot.energy, theta, 1e-6)
        np.testing.assert_allclose(pot.gradient(theta, nu), g_fd, rtol=1e-6, atol=1e-8)


def test_gravity_work_equals_the_sum_over_masses() -> None:
    """The link-load formula against the potential of every mass summed directly."""
    rng = np.random.default_rng(11)
    n = 6
    lengths = rng.uniform(0.5, 1.5, n)
    chain = Chain(lengths, np.ones(n), tip="free")
    links, joints, tip = rng.uniform(0, 1, n), rng.uniform(0, 1, n), 0.7
    g = np.array([0.3, -9.81])
    case = LoadCase("free", gravity=g, link_mass=links, joint_mass=joints, tip_mass=tip)
    theta = rng.uniform(-1, 1, n)
    ends = np.vstack(
        [[0.0, 0.0], np.cumsum(lengths[:, None] * np.column_stack([np.cos(theta), np.sin(theta)]), axis=0)]
    )
    height = -(links @ (0.5 * (ends[:-1] + ends[1:])) + joints @ ends[:-1] + tip * ends[-1]) @ g
    pot = Potential(chain, case)
    assert pot.energy(theta) - pot.strain_energy(theta) == pytest.approx(height, rel=1e-12)


def test_tip_moment_on_a_uniform_chain_is_exact() -> None:
    """A tip moment m bends every joint by m / k_i exactly, in any units."""
    for length, k in ((1.0, 1.0), (0.3, 500.0)):
        kk = k * np.array([2.0, 1.0, 1.5, 1.0])
        chain = Chain(length * np.ones(4), kk, tip="free")
        m = 0.7 * k
        pot = Potential(chain, LoadCase("free", moment=m))
        out = newton(KKTSystem(pot), np.zeros(4), np.zeros(0), NewtonOptions(tol=1e-14))
        assert out.converged
        np.testing.assert_allclose(np.diff(out.theta, prepend=0.0), m / kk, rtol=1e-13)
        assert classify(pot, out.theta, out.z).index == 0


def test_clamped_tip_holds_position_and_angle() -> None:
    chain = Chain.uniform(5, tip="free", base_stiffness=2.0)
    target = np.array([0.1, 0.25, 0.35, 0.4, 0.3])
    point = Potential(chain, LoadCase("free")).tip(target)
    case = LoadCase("clamped", point=point, tip_angle=0.3, gravity=(0, -0.1), link_mass=1.0)
    pot = Potential(chain, case)
    out = newton(KKTSystem(pot), target + 0.05, np.zeros(3), NewtonOptions(tol=1e-13))
    assert out.converged
    np.testing.assert_allclose(pot.tip(out.theta), point, atol=1e-12)
    assert out.theta[-1] == pytest.approx(0.3, abs=1e-13)
    assert pot.residual_norm(out.theta, out.z) < 1e-12
    # the base joint carries the moment of every load about the base, the clamp's included
    ends = np.cumsum(np.column_stack([np.cos(out.theta), np.sin(out.theta)]), axis=0)
    centres = ends - 0.5 * np.column_stack([np.cos(out.theta), np.sin(out.theta)])
    force = pot.tip_force(out.z)
    about_base = float(np.sum(centres[:, 0] * -0.1)) + ends[-1, 0] * force[1] - ends[-1, 1] * force[0]
    about_base += pot.reaction_moment(out.z)
    assert 2.0 * out.theta[0] == pytest.approx(about_base, rel=1e-11)


@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"gravity": (0.0, -9.81)}, "gravity"),
        ({"link_mass": 1.0}, "link_mass"),
        ({"tip_mass": 2.0}, "tip_mass"),
        ({"gravity": (0, -1), "link_mass": -1.0}, "link_mass"),
        ({"gravity": (0, -1), "joint_mass": [1.0, float("nan")]}, "joint_mass"),
        ({"moment": float("inf")}, "moment"),
        ({"tip": "glued"}, "tip"),
        ({"gravity": (0, -1), "tip_mass": [1.0, 2.0]}, "tip_mass"),
    ],
)
def test_bad_loads_name_their_argument(kwargs: dict[str, object], argument: str) -> None:
    with pytest.raises(InputError) as info:
        LoadCase(**kwargs)  # type: ignore[arg-type]
    assert info.value.argument == argument


def test_mass_lists_must_fit_the_chain() -> None:
    case = LoadCase("free", gravity=(0, -1), link_mass=[1.0, 2.0])
    with pytest.raises(InputError) as info:
        Potential(Chain.uniform(3, tip="free"), case)
    assert info.value.argument == "link_mass"


def test_axial_stiffness_scales_with_the_units() -> None:
    chain = Chain.uniform(3, length=0.3, stiffness=500.0, axial_stiffness=2e5, tip="free")
    unit = chain.in_units(0.3, 500.0)
    np.testing.assert_allclose(unit.axial_stiffness, 2e5 * 0.09 / 500.0)
    with pytest.raises(InputError) as info:
        Chain.uniform(3, axial_stiffness=-1.0)
    assert info.value.argument == "axial_stiffness"


@pytest.mark.parametrize(
    "call",
    [
        lambda c: stiffchain.buckling(c),
        lambda c: stiffchain.curve(c, 0.5),
        lambda c: stiffchain.trace_path(c, dx_max=0.5),
        lambda c: stiffchain.solve_equilibrium(c, force=(-0.1, 0.0)),
        lambda c: stiffchain.all_equilibria(c, dx=0.5),
        lambda c: stiffchain.global_path(c, [0.1]),
        lambda c: stiffchain.tolerance_band(c, stiffness_tolerance=0.05),
    ],
)
def test_rigid_link_solvers_refuse_axial_springs(call: Callable[[Chain], object]) -> None:
    """The paper's solvers model rigid links: axial springs are refused by name, not solved wrong."""
    chain = Chain.uniform(3, axial_stiffness=1e3)
    with pytest.raises(InputError) as info:
        call(chain)
    assert info.value.argument == "axial_stiffness"


def test_the_held_point_defaults_to_the_unloaded_tip() -> None:
    """A roller runs through the unloaded tip and a held tip stays where it is, as on the command line."""
    chain = Chain([0.3, 0.3, 0.3], [500.0, 500.0, 500.0], [0.5, -0.2, -0.6], "free")
    tip = Potential(chain, LoadCase("free")).tip(np.cumsum(chain.initial_angles))
    for name in ("roller", "pinned", "clamped"):
        pot = Potential(chain, LoadCase(name))
        np.testing.assert_allclose(pot.point, tip, rtol=0, atol=0)
        theta = np.cumsum(chain.initial_angles)
        np.testing.assert_allclose(pot.constraints(theta)[: pot.case.position_rows], 0.0, atol=1e-15)


@pytest.mark.parametrize("name", ["force", "moment", "gravity", "tip_mass"])
def test_loads_beyond_the_floating_point_range_are_refused(name: str) -> None:
    """Loads of 1e300 would overflow energies and squares: refused by name like chain values."""
    big: dict[str, object] = {
        "force": (1e300, 0.0),
        "moment": 1e300,
        "gravity": (0.0, -1e200),
        "tip_mass": 1e200,
    }
    extra: dict[str, object] = {"gravity": (0.0, -1.0)} if name == "tip_mass" else {}
    if name == "gravity":
        extra = {"link_mass": 1.0}
    with pytest.raises(InputError) as info:
        LoadCase("pinned", **{name: big[name]}, **extra)  # type: ignore[arg-type]
    assert info.value.argument == name


def test_the_front_door_offers_the_general_load_names() -> None:
    """The package's table of jobs names them; each is importable from the top and in __all__."""
    for name in (
        "LoadCase",
        "loaded_equilibrium",
        "load_path",
        "critical_load_factor",
        "cartesian_stiffness",
        "LoadedState",
        "LoadPath",
        "CartesianStiffness",
    ):
        assert name in stiffchain.__all__
        assert getattr(stiffchain, name) is not None
        assert name in (stiffchain.__doc__ or "") or name in ("LoadPath", "CartesianStiffness", "LoadedState")
