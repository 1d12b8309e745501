"""The loaded Cartesian stiffness of the tip (:func:`cartesian_stiffness`) against independent answers.

* finite differences of the equilibrium solver: the tip pinned (clamped, for the 3x3 matrix)
  at ``p + h e_i`` by the core's Newton, the reactions differenced;
* unloaded: the dense ``(J K^-1 J^T + sum e e^T / a)^-1`` in relative angles;
* one and two links in closed form (a square ``J``: ``K = J^-T H J^-1``);
* units: ``k -> c_k k``, ``L -> c_l L`` scales ``K`` as ``c_k / c_l^2`` (the moment row as
  ``c_k / c_l`` and ``c_k``);
* the roller's tangent stiffness is ``matrix[0, 0]`` on traced paths, and ``curve`` writes
  the matrix on every point (JSON ``stiffness_matrix``, CSV ``k_xx, k_xy, k_yy``).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose
from numpy.typing import NDArray

from stiffchain import solve_equilibrium, trace_path
from stiffchain.cli import main
from stiffchain.mechanics.loading import LoadCase, Potential
from stiffchain.mechanics.newton import KKTSystem, NewtonOptions, newton
from stiffchain.mechanics.stiffness import cartesian_stiffness, tangent_stiffness, tip_stiffness
from stiffchain.model.chain import Chain
from stiffchain.model.kinematics import relative_angles, tip_jacobian

FloatArray = NDArray[np.float64]
#: Load patterns (keywords of LoadCase) the finite-difference checks run; sizes in units of k / L.
LOADS: dict[str, dict[str, object]] = {
    "force": {"force": (-0.8, 0.5)},
    "moment": {"moment": 0.7},
    "gravity": {"gravity": (0.1, -0.4), "link_mass": 0.4, "joint_mass": 0.2, "tip_mass": 0.5},
    "all": {"force": (0.4, -0.3), "moment": -0.5, "gravity": (0.0, -0.4), "link_mass": 0.3, "tip_mass": 0.2},
}


def _bent_chain(seed: int, n: int, axial: float | None) -> Chain:
    rng = np.random.default_rng(seed)
    return Chain(
        rng.uniform(0.6, 1.4, n),
        rng.uniform(1.0, 3.0, n),
        rng.uniform(-0.5, 0.5, n),
        "free",
        axial_stiffness=axial,
    )


def _held(
    chain: Chain,
    loads: dict[str, object],
    point: FloatArray,
    theta: FloatArray,
    nu: FloatArray,
    angle: float | None,
) -> tuple[Potential, FloatArray, FloatArray]:
    """The equilibrium with the tip pinned at ``point`` (clamped at ``angle`` too), by the core's Newton."""
    if angle is None:
        case = LoadCase("pinned", point=point, **loads)  # type: ignore[arg-type]
    else:
        case = LoadCase("clamped", point=point, tip_angle=angle, **loads)  # type: ignore[arg-type]
    pot = Potential(chain, case)
    out = newton(KKTSystem(pot), theta, nu, NewtonOptions(tol=1e-13, max_iter=60))
    assert out.converged, out.message
    return pot, out.theta, out.z


def _tip_load(pot: Potential, nu: FloatArray) -> FloatArray:
    """The force (and moment) acting on the tip: the dead tip loads plus the reactions."""
    return np.append(pot.tip_force(nu), pot.case.moment + pot.reaction_moment(nu))


def _state(chain: Chain, loads: dict[str, object]) -> tuple[Potential, FloatArray, FloatArray]:
    """A loaded equilibrium: the unloaded pose's tip pinned where it is, the chain let settle."""
    theta0 = np.cumsum(chain.initial_angles)
    point = Potential(chain, LoadCase("free")).tip(theta0)
    return _held(chain, loads, point, theta0, np.zeros(2), None)


@pytest.mark.parametrize("axial", [None, 40.0], ids=["rigid", "axial"])
@pytest.mark.parametrize("name", sorted(LOADS))
@pytest.mark.parametrize("seed", [1, 2])
def test_matrix_is_the_derivative_of_the_reactions(seed: int, name: str, axial: float | None) -> None:
    chain = _bent_chain(seed, 5, axial)
    loads = LOADS[name]
    pot, theta, nu = _state(chain, loads)
    point = pot.tip(theta, nu)
    out = cartesian_stiffness(pot, theta, nu)
    h = 1e-6
    for i in range(2):
        step = h * np.eye(2)[i]
        plus = _held(chain, loads, point + step, theta, nu, None)
        minus = _held(chain, loads, point - step, theta, nu, None)
        slope = (plus[0].tip_force(plus[2]) - minus[0].tip_force(minus[2])) / (2 * h)
        assert_allclose(out.matrix[:, i], slope, rtol=1e-6, atol=1e-7 * np.abs(out.matrix).max())
    assert_allclose(out.matrix, out.matrix.T, rtol=0, atol=1e-12 * np.abs(out.matrix).max())
    # the 3x3 matrix: clamp the tip's angle too (reaction moment 0 at the pinned state)
    angle = float(theta[-1])
    nu3 = np.append(nu, 0.0)
    for i in range(3):
        step = h * np.eye(3)[i]
        plus = _held(chain, loads, point + step[:2], theta, nu3, angle + step[2])
        minus = _held(chain, loads, point - step[:2], theta, nu3, angle - step[2])
        slope = (_tip_load(*plus[0::2]) - _tip_load(*minus[0::2])) / (2 * h)
        assert_allclose(out.matrix_3[:, i], slope, rtol=1e-6, atol=1e-7 * np.abs(out.matrix_3).max())
    # with the tip free to rotate, the 2x2 matrix is the 3x3 one condensed on its moment
    k3 = out.matrix_3
    assert_allclose(out.matrix, k3[:2, :2] - np.outer(k3[:2, 2], k3[2, :2]) / k3[2, 2], rtol=1e-9, atol=1e-12)
    assert out.compliance is not None and out.compliance_3 is not None
    assert_allclose(out.compliance @ out.matrix, np.eye(2), atol=1e-9)
    assert_allclose(out.compliance_3 @ out.matrix_3, np.eye(3), atol=1e-9)


@pytest.mark.parametrize("axial", [None, 25.0], ids=["rigid", "axial"])
def test_unloaded_is_the_classical_formula(axial: float | None) -> None:
    chain = _bent_chain(7, 6, axial)
    theta = np.cumsum(chain.initial_angles)
    out = cartesian_stiffness(Potential(chain, LoadCase("free")), theta, np.zeros(0))
    jac = tip_jacobian(chain.link_lengths, chain.initial_angles)
    compliance = jac @ np.diag(1.0 / chain.joint_stiffness) @ jac.T
    if axial is not None:
        e = np.vstack([np.cos(theta), np.sin(theta)])
        compliance = compliance + e @ e.T / axial
    assert_allclose(out.matrix, np.linalg.inv(compliance), rtol=1e-11)
    assert out.compliance is not None
    assert_allclose(out.compliance, compliance, rtol=1e-11)
    assert_allclose(out.elastic, out.matrix, rtol=1e-12)
    assert_allclose(out.geometric, 0.0, atol=1e-12 * np.abs(out.matrix).max())


@pytest.mark.parametrize("axial", [None, 30.0], ids=["rigid", "axial"])
def test_elastic_part_is_the_springs_at_the_loaded_pose(axial: float | None) -> None:
    """Loaded, the elastic part is the classical formula at the loaded angles and extensions."""
    chain = _bent_chain(3, 5, axial)
    pot, theta, nu = _state(chain, LOADS["all"])
    out = cartesian_stiffness(pot, theta, nu)
    lengths = chain.link_lengths + pot.extensions(theta, nu)
    jac = tip_jacobian(lengths, relative_angles(theta))
    compliance = jac @ np.diag(1.0 / chain.joint_stiffness) @ jac.T
    if axial is not None:
        e = np.vstack([np.cos(theta), np.sin(theta)])
        compliance = compliance + e @ e.T / axial
    assert_allclose(out.elastic, np.linalg.inv(compliance), rtol=1e-11)
    assert_allclose(out.geometric, out.matrix - out.elastic, rtol=1e-12)
    assert np.abs(out.geometric).max() > 1e-3 * np.abs(out.elastic).max()  # the loads do matter here


def test_principal_stiffnesses_and_directions() -> None:
    chain = _bent_chain(4, 4, None)
    pot, theta, nu = _state(chain, LOADS["force"])
    out = cartesian_stiffness(pot, theta, nu)
    values, vectors = out.principal_stiffness, out.principal_directions
    assert values[0] <= values[1]
    assert_allclose(out.matrix @ vectors, vectors * values, atol=1e-12 * np.abs(values).max())
    assert_allclose(vectors.T @ vectors, np.eye(2), atol=1e-12)
    # the weakest direction: no unit push moves the tip less stiffly
    angles = np.linspace(0, np.pi, 20001)
    u = np.vstack([np.cos(angles), np.sin(angles)])
    assert values[0] == pytest.approx(np.min(np.einsum("ik,ij,jk->k", u, out.matrix, u)), rel=1e-5)


def test_single_link_in_closed_form() -> None:
    """One link (L, k) at angle a under a dead tip force F: stiffness H / L^2 across the link.

    ``H = k + L e . F`` (the moment of F about the base changes with the angle); along the
    link the tip cannot move: infinite stiffness, zero compliance.
    """
    length, k, force = 0.8, 2.5, np.array([0.6, -0.9])
    for angle in (0.0, 0.7):
        chain = Chain([length], [k], [angle], "free")
        e, across = np.array([np.cos(angle), np.sin(angle)]), np.array([-np.sin(angle), np.cos(angle)])
        theta = np.array([angle])
        # the pinned tip carries the reaction that balances the spring: any F is an equilibrium
        pot = Potential(chain, LoadCase("pinned", point=length * e, force=force))
        nu = np.zeros(2)
        hessian = k + length * float(e @ force)
        out = cartesian_stiffness(pot, theta, nu)
        assert out.compliance is not None
        assert_allclose(out.compliance, np.outer(across, across) * length**2 / hessian, atol=1e-15)
        assert_allclose(out.principal_stiffness, [hessian / length**2, np.inf], rtol=1e-13)
        assert_allclose(np.abs(out.principal_directions[:, 0]), np.abs(across), atol=1e-13)
        if angle == 0.0:  # along x: the stiffness matrix itself, infinite on its diagonal
            assert out.matrix[0, 0] == np.inf and out.matrix[0, 1] == 0.0
            assert out.matrix[1, 1] == pytest.approx(hessian / length**2, rel=1e-13)
        else:  # a slanted link: the infinite stiffness has no finite entries
            assert np.all(np.isnan(out.matrix))
        assert np.all(np.isnan(out.matrix_3[1:, 1:]))  # the tip's position and angle are one motion


def test_two_links_in_closed_form() -> None:
    """Two links under a dead tip force: ``K = J^-T H J^-1`` with the square Jacobian ``J``."""
    lengths, k = np.array([1.1, 0.7]), np.array([3.0, 1.5])
    theta = np.array([0.4, -0.5])
    force = np.array([-0.7, 0.3])
    chain = Chain(lengths, k, relative_angles(theta), "free")
    c, s = np.cos(theta), np.sin(theta)
    hessian = np.array(
        [
            [k[0] + k[1] + lengths[0] * (c[0] * force[0] + s[0] * force[1]), -k[1]],
            [-k[1], k[1] + lengths[1] * (c[1] * force[0] + s[1] * force[1])],
        ]
    )
    jac = np.array([-lengths * s, lengths * c])
    expected = np.linalg.inv(jac).T @ hessian @ np.linalg.inv(jac)
    tip = jac.sum(axis=1) * 0 + np.array([np.dot(lengths, c), np.dot(lengths, s)])
    pot = Potential(chain, LoadCase("pinned", point=tip, force=force))
    out = cartesian_stiffness(pot, theta, np.zeros(2))
    assert_allclose(out.matrix, expected, rtol=1e-12)
    elastic = (
        np.linalg.inv(jac).T
        @ (hessian - np.diag(lengths * (c * force[0] + s * force[1])))
        @ np.linalg.inv(jac)
    )
    assert_allclose(out.elastic, elastic, rtol=1e-12)
    # two rigid links cannot take three tip coordinates: no 3x3 stiffness, a compliance of rank 2
    assert np.all(np.isnan(out.matrix_3))
    assert out.compliance_3 is not None
    rows = np.vstack([jac, [0.0, 1.0]])
    assert_allclose(out.compliance_3, rows @ np.linalg.inv(hessian) @ rows.T, rtol=1e-12)


@pytest.mark.parametrize("axial", [None, 40.0], ids=["rigid", "axial"])
def test_units(axial: float | None) -> None:
    """k = 500 N m/rad and L = 0.3 m against the unit chain: forces scale as k/L, moments as k."""
    ck, cl = 500.0, 0.3
    unit = _bent_chain(5, 5, axial)
    si = Chain(
        unit.link_lengths * cl,
        unit.joint_stiffness * ck,
        unit.initial_angles,
        "free",
        axial_stiffness=None if axial is None else axial * ck / cl**2,
    )
    base = LOADS["all"]
    force, gravity = np.asarray(base["force"]), np.asarray(base["gravity"])
    scaled = dict(base, force=force * ck / cl, moment=float(base["moment"]) * ck, gravity=gravity * ck / cl)  # type: ignore[arg-type]
    pot_u, theta_u, nu_u = _state(unit, base)
    pot_s, theta_s, nu_s = _state(si, scaled)
    assert_allclose(theta_s, theta_u, atol=1e-12)
    a, b = cartesian_stiffness(pot_u, theta_u, nu_u), cartesian_stiffness(pot_s, theta_s, nu_s)
    assert_allclose(b.matrix, a.matrix * ck / cl**2, rtol=1e-9)
    units = np.array([1.0 / cl, 1.0 / cl, 1.0])
    assert_allclose(b.matrix_3, a.matrix_3 * ck * np.outer(units, units), rtol=1e-9)
    assert_allclose(b.elastic, a.elastic * ck / cl**2, rtol=1e-9)
    assert a.compliance is not None and b.compliance is not None
    assert_allclose(b.compliance, a.compliance * cl**2 / ck, rtol=1e-9)
    assert_allclose(b.principal_stiffness, a.principal_stiffness * ck / cl**2, rtol=1e-9)


def test_straight_chain_is_infinitely_stiff_along_itself() -> None:
    chain = Chain.uniform(4, tip="free")
    pot = Potential(chain, LoadCase("pinned", point=(4.0, 0.0), force=(-0.5, 0.0)))
    out = cartesian_stiffness(pot, np.zeros(4), np.zeros(2))
    assert out.matrix[0, 0] == np.inf and out.matrix[0, 1] == 0.0 and np.isfinite(out.matrix[1, 1])
    assert out.compliance is not None and out.compliance[0, 0] == 0.0
    assert out.principal_stiffness[1] == np.inf
    assert_allclose(out.principal_directions, [[0.0, 1.0], [1.0, 0.0]])
    # an axial spring makes it finite: the links in series, 1 / sum(1 / a)
    soft = Chain.uniform(4, tip="free", axial_stiffness=50.0)
    pot = Potential(soft, LoadCase("pinned", point=(4.0, 0.0), force=(-0.5, 0.0)))
    out = cartesian_stiffness(pot, np.zeros(4), pot.case.force * 0.0)
    assert out.matrix[0, 0] == pytest.approx(50.0 / 4, rel=1e-12)


def test_no_compliance_where_the_hessian_is_singular() -> None:
    """A free straight chain at its buckling load: K is singular across it, C does not exist."""
    chain = Chain.uniform(3, stiffness=2.0, tip="free")
    d0 = np.diag([4.0, 4.0, 2.0]) - np.diag([2.0, 2.0], 1) - np.diag([2.0, 2.0], -1)
    load = float(np.linalg.eigvalsh(d0)[0])  # H = D^T K D - P L I singular
    pot = Potential(chain, LoadCase("free", force=(-load, 0.0)))
    out = cartesian_stiffness(pot, np.zeros(3), np.zeros(0))
    assert out.compliance is None and out.compliance_3 is None
    assert abs(out.matrix[1, 1]) < 1e-10 and out.matrix[0, 0] == np.inf
    assert out.principal_stiffness[0] == pytest.approx(0.0, abs=1e-10)
    # the legacy view agrees
    assert tip_stiffness(pot, np.zeros(3), np.zeros(0)).compliance is None


@pytest.mark.parametrize("model", ["four-link-z", "two-link-bent"])
def test_roller_tangent_stiffness_is_the_xx_entry(model: str) -> None:
    chains = {
        "four-link-z": Chain.uniform(4, initial_angles=[0.1, -0.2, 0.2, -0.1]),
        "two-link-bent": Chain.uniform(2, initial_angles=[0.3, -0.3]),
    }
    chain = chains[model]
    branch = trace_path(chain, dx_max=0.3 * chain.total_length, steps=20)
    checked = 0
    for p in branch.points:
        theta = p.link_angles
        out = cartesian_stiffness(Potential(chain, LoadCase("pinned", point=p.tip)), theta, -p.force)
        assert out.matrix[0, 0] == pytest.approx(p.tangent_stiffness, rel=1e-10, abs=1e-12)
        assert p.stiffness_matrix is not None  # the tracer's, at every point
        assert_allclose(p.stiffness_matrix, out.matrix, rtol=1e-10, atol=1e-12)
        assert out.matrix[0, 0] == pytest.approx(
            tangent_stiffness(chain, theta, p.force), rel=1e-10, abs=1e-12
        )
        checked += 1
    assert checked > 10


def test_held_chain_at_its_bifurcation_has_a_compliance_but_no_finite_stiffness() -> None:
    """The straight roller chain at its critical force: ``K_yy`` has a pole, ``C_yy`` is zero."""
    chain = Chain.uniform(3, stiffness=1.0)
    d0 = np.diag([2.0, 2.0, 1.0]) - np.diag([1.0, 1.0], 1) - np.diag([1.0, 1.0], -1)
    # the lateral row sum(theta) = 0 held: the critical force makes D^T K D - P I singular on it
    basis = np.linalg.svd(np.ones((1, 3)))[2][1:].T
    load = float(np.linalg.eigvalsh(basis.T @ d0 @ basis)[0])
    pot = Potential(chain, LoadCase("pinned", point=(3.0, 0.0), force=(-load, 0.0)))
    out = cartesian_stiffness(pot, np.zeros(3), np.zeros(2))
    assert out.matrix[0, 0] == np.inf and np.isnan(out.matrix[1, 1])
    assert out.compliance is not None
    assert_allclose(out.compliance, 0.0, atol=1e-12)
    assert out.principal_stiffness.tolist() == [np.inf, np.inf]
    # just below it the stiffness is finite and large, and negative: past the free tip's
    # critical force the chain pushes sideways and only the roller holds it
    pot = Potential(chain, LoadCase("pinned", point=(3.0, 0.0), force=(-0.999 * load, 0.0)))
    below = cartesian_stiffness(pot, np.zeros(3), np.zeros(2))
    assert below.matrix[1, 1] < -100 * out.elastic[1, 1] < 0


def test_curve_points_carry_the_stiffness_matrix(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """JSON: ``stiffness_matrix`` on every point (null where infinite); CSV: ``k_xx, k_xy, k_yy``."""
    assert main(["curve", "paper-three-link", "--at", "0", "0.2", "--json"]) == 0
    points = json.loads(capsys.readouterr().out)["points"]
    assert "dfx/dx" not in points[0] and "dfx_dx" not in points[0]
    straight, bent = points[0]["stiffness_matrix"], points[-1]["stiffness_matrix"]
    # x: infinite; y: zero, the base joint is a pin and the tip free to rotate
    assert straight == [[None, 0.0], [0.0, pytest.approx(0.0, abs=1e-12)]]
    assert bent[0][0] == pytest.approx(points[-1]["tangent_stiffness"], rel=1e-14)
    assert bent[0][1] == pytest.approx(bent[1][0], rel=1e-12)
    target = tmp_path / "c.csv"
    assert main(["curve", "paper-three-link", "--at", "0", "0.2", "--csv", str(target)]) == 0
    table = capsys.readouterr().out
    assert "k_xx" in table.splitlines()[3] and "d(-fx)/ddx" not in table
    rows = list(csv.DictReader(target.read_text(encoding="utf-8").splitlines()))
    assert "tangent_stiffness" not in rows[0] and rows[0]["k_xx"] == "inf" and rows[0]["k_xy"] == "0.0"
    assert [float(rows[-1][k]) for k in ("k_xx", "k_xy", "k_yy")] == pytest.approx(
        [bent[0][0], bent[0][1], bent[1][1]], rel=1e-15
    )


@pytest.mark.parametrize(
    ("tip", "loads"),
    [("roller", {"tip": (3.6, 0.2)}), ("roller", {"axial_force": -0.5}), ("free", {"force": (-0.1, 0.05)})],
)
def test_solve_equilibrium_reports_the_matrix(tip: str, loads: dict[str, object]) -> None:
    """The front door's equilibrium carries the same matrix as cartesian_stiffness at its state."""
    chain = Chain.uniform(4, initial_angles=[0.1, -0.2, 0.2, -0.1], tip=tip)  # type: ignore[arg-type]
    eq = solve_equilibrium(chain, **loads)  # type: ignore[arg-type]
    assert eq.success and eq.stiffness_matrix is not None
    held = Potential(chain, LoadCase("pinned", point=eq.tip))
    out = cartesian_stiffness(held, eq.link_angles, -eq.force)
    assert_allclose(eq.stiffness_matrix, out.matrix, rtol=1e-10)
    assert eq.tangent_stiffness == eq.stiffness_matrix[0, 0]


def test_random_chains_against_the_loaded_formula_in_relative_angles() -> None:
    """300 random bent chains under a tip force: ``(J_q (K - H_F)^-1 J_q^T)^-1`` (VJM, loaded mode).

    The state ``(q, F)`` is made an equilibrium by choosing ``q0 = q - K^-1 J_q^T F``; ``H_F``
    is the Hessian of the work ``F . p(q)``, written in relative angles from scratch.
    """
    rng = np.random.default_rng(2024)
    checked = 0
    for _ in range(300):
        n = int(rng.integers(2, 9))
        lengths, k = rng.uniform(0.5, 1.5, n), rng.uniform(0.5, 3.0, n)
        q = rng.uniform(-0.8, 0.8, n)
        force = rng.normal(size=2) * rng.uniform(0.01, 1.0)
        theta = np.cumsum(q)
        c, s = np.cos(theta), np.sin(theta)
        lower = np.tril(np.ones((n, n)))  # d theta / d q
        jac_q = np.vstack([-lengths * s, lengths * c]) @ lower
        q0 = q - (jac_q.T @ force) / k
        work = lower.T @ np.diag(-lengths * (c * force[0] + s * force[1])) @ lower  # d^2 (F . p) / dq^2
        hessian_q = np.diag(k) - work
        if np.linalg.cond(hessian_q) > 1e8:
            continue
        expected = np.linalg.inv(jac_q @ np.linalg.solve(hessian_q, jac_q.T))
        chain = Chain(lengths, k, q0, "free")
        tip = np.array([np.dot(lengths, c), np.dot(lengths, s)])
        out = cartesian_stiffness(Potential(chain, LoadCase("pinned", point=tip)), theta, -force)
        assert_allclose(out.matrix, expected, rtol=1e-8, atol=1e-10 * np.abs(expected).max())
        checked += 1
    assert checked > 250
