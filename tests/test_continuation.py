"""Path following: closed-form branches, critical loads, the elastica limit, events, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import brentq
from scipy.special import ellipe, ellipk

from stiffchain import Chain, InputError, buckling, load_model
from stiffchain.continuation import (
    TraceOptions,
    arclength,
    bifurcation_branches,
    buckled_branches,
    curve,
    trace_path,
)
from stiffchain.continuation import events as event_module
from stiffchain.continuation.solve import solve_equilibrium
from stiffchain.continuation.tracer import Node, Tracer
from stiffchain.mechanics.equilibrium import energy
from stiffchain.model.kinematics import unloaded_tip
from stiffchain.results import Branch, Event, Status


def _kinds(branch: Branch, kind: str) -> list[Event]:
    return [e for e in branch.events if e.kind == kind]


# ---------------------------------------------------------------- closed forms


def test_two_link_straight_curve_eq1() -> None:
    """alpha = 0: straight up to F = 2k/L (eq. 2), then F = 2kq/(L sin q), Delta = 2L(1 - cos q)."""
    chain = load_model("paper-two-link").chain
    q = np.array([0.2, 0.6, 1.0, 1.4])
    dx = 2.0 * (1.0 - np.cos(q))
    branch = curve(chain, np.concatenate([[0.0], dx]))
    assert [p.dx for p in branch.points[:2]] == [0.0, 0.0]
    assert_allclose([p.fx for p in branch.points[:2]], [0.0, -2.0], atol=1e-12)
    assert_allclose([p.dx for p in branch.points[2:]], dx, rtol=1e-12)
    assert_allclose([-p.fx for p in branch.points[2:]], 2.0 * q / np.sin(q), rtol=1e-10)
    assert all(p.stable for p in branch.points[2:])
    assert [e.kind for e in branch.events][:1] == ["bifurcation"]
    assert_allclose(branch.events[0].fx, -2.0, rtol=1e-12)


def test_two_link_bent_curve_eq1_compression_and_tension() -> None:
    """alpha = pi/6: F(Delta) through the origin, also for negative Delta (tension)."""
    alpha = np.pi / 6
    chain = load_model("paper-two-link-bent").chain
    q = np.array([-0.3, -0.1, 0.1, 0.5, 1.0])
    dx = 2.0 * (np.cos(alpha) - np.cos(alpha + q))
    branch = curve(chain, dx)
    assert branch.status == 0
    assert_allclose([p.dx for p in branch.points], dx, rtol=1e-12, atol=1e-14)
    assert_allclose([-p.fx for p in branch.points], 2.0 * q / np.sin(alpha + q), rtol=1e-10)
    assert branch.points[0].fx > 0  # tension
    assert not branch.events


def test_three_link_exact_u_branch_along_the_trace() -> None:
    chain = load_model("paper-three-link").chain
    branch = buckled_branches(chain, modes=1, dx_max=1.5, signs=(1,))[0]
    assert branch.label == "U+" and branch.status == 0
    phi = np.array([abs(p.joint_angles[0]) for p in branch.points[1:]])
    assert_allclose([p.dx for p in branch.points[1:]], 2.0 * (1.0 - np.cos(phi)), rtol=1e-11)
    assert_allclose([-p.fx for p in branch.points[1:]], phi / np.sin(phi), rtol=1e-11)
    assert_allclose(branch.max_residual, 0.0, atol=1e-12)


def test_three_link_force_control_bifurcations() -> None:
    """The straight path under a dead load meets U at k/L and Z at 3k/L (eq. 16, 20)."""
    branch = trace_path(load_model("paper-three-link").chain, control="force", force_max=-3.5, steps=20)
    bif = _kinds(branch, "bifurcation")
    assert_allclose([e.fx for e in bif], [-1.0, -3.0], rtol=1e-10)
    assert [e.detail for e in bif] == ["index 0 -> 1", "index 1 -> 2"]
    assert len(_kinds(branch, "stability_change")) == 1


@pytest.mark.parametrize(
    "model,forces,paper,indices",
    [
        ("paper-three-link", [1.0, 3.0], [1.0, 3.0], [0, 1]),
        ("paper-four-link", None, [0.9240, 2.3057, 3.5203], [0, 1, 2]),
    ],
)
def test_critical_loads_reached_by_the_branches(
    model: str, forces: list[float] | None, paper: list[float], indices: list[int]
) -> None:
    chain = load_model(model).chain
    branches = buckled_branches(chain, dx_max=0.2, steps=20)
    exact = buckling(chain).forces if forces is None else np.array(forces)
    start = np.array([-b.points[0].fx for b in branches])
    assert_allclose(start, np.repeat(exact, 2), rtol=1e-10)
    assert_allclose(start, np.repeat(paper, 2), atol=6e-5)
    assert [b.points[-1].index for b in branches] == list(np.repeat(indices, 2))
    assert [b.sign for b in branches] == [1, -1] * len(paper)
    assert all(b.status == 0 for b in branches)
    # both signs of a mode are mirror images: same force, opposite joint angles
    for plus, minus in zip(branches[::2], branches[1::2], strict=True):
        assert plus.label[:-1] == minus.label[:-1] and plus.label[-1] == "+" and minus.label[-1] == "-"
        assert_allclose(plus.points[-1].fx, minus.points[-1].fx, rtol=1e-9)
        assert_allclose(plus.points[-1].joint_angles, -minus.points[-1].joint_angles, atol=1e-9)


def _elastica_force(shortening: float) -> float:
    m = brentq(lambda m: 2.0 * (1.0 - ellipe(m) / ellipk(m)) - shortening, 1e-15, 1 - 1e-15)
    return float(4.0 * ellipk(m) ** 2)  # P / (EI / l^2), pinned-pinned


def test_hencky_chain_tends_to_the_elastica() -> None:
    """Pinned-pinned, n links, k = EI/a: error in P at given shortening ~ 1/n^2."""
    sizes = np.array([8, 16, 32, 64])
    shortening = [0.1, 0.5]
    errors = []
    for n in sizes:
        chain = Chain.uniform(int(n), length=1.0 / n, stiffness=float(n), base_stiffness=0.0)
        branch = curve(chain, shortening)
        errors.append(
            [abs(-p.fx / _elastica_force(s) - 1.0) for p, s in zip(branch.points, shortening, strict=True)]
        )
    errors_arr = np.array(errors)
    for column in errors_arr.T:
        slope = np.polyfit(np.log(sizes), np.log(column), 1)[0]
        assert_allclose(slope, -2.0, atol=0.05)
    assert errors_arr[-1].max() < 3e-4


# ---------------------------------------------------------------- the paper's four-link chains


CHORD_TURN = 1e-5  # 1 - cos of the angle between tangent and centred chord (seen: 1e-7 at most)


def test_older_nodes_keep_no_tangent_and_the_events_solve_it_again(monkeypatch: pytest.MonkeyPatch) -> None:
    """A trace keeps the tangents of its newest two nodes only; the one solved again at an older
    node (as the quasi-buckling refinement does) is the path's direction there: the centred
    chord through its neighbours, to second order in the step."""
    seen: list[tuple[Tracer, list[Node]]] = []
    real = event_module.quasi_buckling_events

    def spy(tr: Tracer, nodes: list[Node]) -> list[Event]:
        seen.append((tr, list(nodes)))
        return real(tr, nodes)

    monkeypatch.setattr(arclength, "quasi_buckling_events", spy)
    trace_path(load_model("paper-four-link-z").chain, dx_max=1.0, steps=100)
    tr, nodes = seen[0]
    assert all(nd.direction is None for nd in nodes[:-2])
    assert all(nd.direction is not None for nd in nodes[-2:])
    with pytest.raises(RuntimeError):
        _ = nodes[0].tangent
    for i in (5, len(nodes) // 2, len(nodes) - 4):
        a, m, b = nodes[i - 1 : i + 2]
        chord = np.append(b.u - a.u, b.lam - a.lam)
        chord /= np.sqrt(tr.dot(chord, chord))
        t = tr.tangent(m.u, m.lam, chord)
        assert tr.dot(t, t) == pytest.approx(1.0, rel=1e-12)
        assert 1.0 - tr.dot(t, chord) < CHORD_TURN


def test_four_link_u_smooth_no_quasi_buckling() -> None:
    branch = trace_path(load_model("paper-four-link-u").chain, dx_max=1.5, steps=100)
    assert branch.status == 0 and not branch.events
    fx, kt = branch.array("fx"), branch.array("tangent_stiffness")
    assert np.all(np.diff(fx) < 0) and np.all(kt > 0)
    assert np.all(np.diff(kt) < 0)  # the stiffness decreases continuously (Fig. 12)
    assert all(p.stable for p in branch.points)


def test_four_link_z_quasi_buckling_where_stiffness_drops() -> None:
    branch = trace_path(load_model("paper-four-link-z").chain, dx_max=1.0, steps=100)
    quasi = _kinds(branch, "quasi_buckling")
    assert len(quasi) == 1
    event = quasi[0]
    assert event.point is not None
    assert 0.1 < event.dx < 0.25 and event.point.stable
    dx, mu, kt = branch.array("dx"), branch.array("min_eigenvalue"), branch.array("tangent_stiffness")
    # sharp: at most the documented fraction of the neighbouring peaks, never zero
    fraction = TraceOptions().quasi_buckling_fraction
    assert 0 < event.point.min_eigenvalue <= fraction * min(mu[0], mu.max())
    # refined by minimisation: not above the sampled minimum, and close to it
    assert mu.min() * 0.98 <= event.point.min_eigenvalue <= mu.min()
    # Fig. 14: the stiffness is high before and an order of magnitude lower after the event
    assert kt[0] > 5.0 and np.all(kt[dx > 0.3] < 0.25)
    assert kt[np.argmin(np.abs(dx - event.dx))] > kt[np.argmin(np.abs(dx - 0.3))]
    assert [e.detail for e in _kinds(branch, "shape_change")] == ["Z -> U"]


def test_fold_under_force_control_is_a_force_maximum() -> None:
    """Under a dead load the four-link U chain snaps where -fx peaks: dfx/dx = 0 there."""
    chain = load_model("paper-four-link-u").chain
    branch = trace_path(chain, control="force", force_max=-2.0, steps=50)
    folds = _kinds(branch, "fold")
    assert folds, branch.events
    fold = folds[0]
    assert fold.point is not None
    assert fold.detail.startswith("force turns back; index 0 -> 1")
    assert_allclose(fold.point.tangent_stiffness, 0.0, atol=1e-6)
    around = curve(chain, [fold.dx - 0.01, fold.dx, fold.dx + 0.01])
    assert all(-p.fx <= -fold.fx + 1e-12 for p in around.points)
    assert_allclose(around.points[1].fx, fold.fx, rtol=1e-9)


def test_branches_from_a_bifurcation_of_a_bent_chain() -> None:
    """The three-link Z chain loses stability at a symmetry-breaking bifurcation; both new
    branches are stable U shapes, mirror images with the same force."""
    branches = bifurcation_branches(load_model("paper-three-link-z").chain, dx_max=0.5, steps=50)
    assert [b.label for b in branches] == ["followed", "U+", "U-"]
    followed, plus, minus = branches
    assert followed.points[-1].index == 1
    assert plus.points[-1].stable and minus.points[-1].stable
    assert_allclose(plus.points[-1].fx, minus.points[-1].fx, rtol=1e-9)
    assert_allclose(plus.points[0].dx, _kinds(followed, "bifurcation")[0].dx, rtol=1e-12)


# ---------------------------------------------------------------- exactness and consistency


def test_points_are_solved_exactly_at_the_requested_dx() -> None:
    chain = load_model("paper-four-link-z").chain
    values = [0.013, 0.2, 0.37, 0.6]
    branch = curve(chain, values)
    assert_allclose([p.dx for p in branch.points], values, rtol=0, atol=1e-12)
    for p in branch.points:
        other = solve_equilibrium(chain, tip=p.tip, initial_guess=p.joint_angles)
        assert_allclose(other.force, p.force, rtol=1e-10, atol=1e-12)
        assert other.index == p.index and p.residual < 1e-12


def test_energy_slope_along_the_curve_is_minus_fx() -> None:
    chain = load_model("paper-four-link-u").chain
    h = 1e-5
    branch = curve(chain, [0.6 - h, 0.6, 0.6 + h])
    e = [energy(chain, p.joint_angles) for p in branch.points]
    assert_allclose((e[2] - e[0]) / (2 * h), -branch.points[1].fx, rtol=1e-7)


def test_tangent_stiffness_along_the_curve_matches_differences() -> None:
    chain = load_model("paper-four-link-z").chain
    h = 1e-6
    branch = curve(chain, [0.15 - h, 0.15, 0.15 + h])
    slope = -(branch.points[2].fx - branch.points[0].fx) / (2 * h)  # x = x0 - dx
    assert_allclose(branch.points[1].tangent_stiffness, slope, rtol=1e-5)


def test_large_chain_is_fast_and_accurate() -> None:
    n = 2000
    chain = Chain.uniform(n, length=1.0 / n, stiffness=float(n), base_stiffness=0.0)
    branch = curve(chain, [0.25])
    assert_allclose(-branch.points[-1].fx, _elastica_force(0.25), rtol=1e-6)
    assert branch.points[-1].residual < 1e-12 and branch.points[-1].index == 0


# ---------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "call,argument",
    [
        (lambda c: curve(c, [7.0]), "dx_values"),  # the tip would be 4 from the base; the chain is 3 long
        (lambda c: curve(c, [-0.1]), "dx_values"),  # a straight chain of rigid links cannot lengthen
        (lambda c: curve(c, [np.nan]), "dx_values"),
        (lambda c: trace_path(c, dx_max=0.5), "control"),  # straight chain under dx control
        (lambda c: trace_path(c, control="force"), "force_max"),
        (lambda c: trace_path(c, control="torque", force_max=1.0), "control"),  # type: ignore[arg-type]
        (lambda c: trace_path(c, control="force", force_max=np.inf), "force_max"),
        (lambda c: buckled_branches(c, dx_max=-0.1), "dx_max"),
        (lambda c: buckled_branches(c, dx_max=0.1, modes=3), "modes"),
        (lambda c: buckled_branches(c, dx_max=0.1, signs=(2,)), "signs"),
        (lambda c: trace_path(c, control="force", force_max=-1.0, steps=0), "steps"),
    ],
)
def test_bad_input_names_the_argument(call: object, argument: str) -> None:
    chain = load_model("paper-three-link").chain
    with pytest.raises(InputError) as info:
        call(chain)  # type: ignore[operator]
    assert info.value.argument == argument


def test_free_tip_chain_is_rejected() -> None:
    with pytest.raises(InputError, match="roller"):
        trace_path(Chain.uniform(3, tip="free", initial_angles=[0.1, 0, 0]), dx_max=0.1)


def test_bent_chain_unreachable_tension() -> None:
    chain = load_model("paper-two-link-bent").chain  # x0 = 2 cos(pi/6) = 1.732
    with pytest.raises(InputError, match="beyond the reach"):
        curve(chain, [-0.3])


# ---------------------------------------------------------------- the protocol and its derivatives


def test_roller_problem_derivatives_and_extended_solve() -> None:
    """R_u and R_lam by central differences; ``solve`` inverts the bordered matrix they make."""
    from stiffchain.continuation import ContinuationProblem, RollerProblem

    rng = np.random.default_rng(7)
    chain = load_model("paper-four-link-z").chain
    problem: ContinuationProblem = RollerProblem(chain, 0.0)
    u, lam = rng.normal(0.0, 0.5, problem.size), -0.7
    h = 1e-6
    jac = np.column_stack(
        [
            (problem.residual(u + h * ei, lam) - problem.residual(u - h * ei, lam)) / (2 * h)
            for ei in np.eye(problem.size)
        ]
    )
    dlam = (problem.residual(u, lam + h) - problem.residual(u, lam - h)) / (2 * h)
    assert_allclose(problem.parameter_derivative(u, lam), dlam, atol=1e-8)
    row_u, row_lam = rng.normal(size=problem.size), 0.3
    full = np.block([[jac, dlam[:, None]], [row_u[None, :], np.array([[row_lam]])]])
    rhs, last = rng.normal(size=problem.size), 0.2
    du, dl = problem.solve(u, lam, row_u, row_lam, rhs, last)
    assert_allclose(np.append(du, dl), np.linalg.solve(full, np.append(rhs, last)), rtol=1e-6, atol=1e-8)


def test_trace_from_a_given_start_under_force_control() -> None:
    """Start from a solved roller equilibrium and continue the load: the same path as from zero."""
    chain = load_model("paper-four-link-u").chain
    start = solve_equilibrium(chain, axial_force=-0.3)
    branch = trace_path(chain, control="force", force_max=-0.6, steps=20, start=start, targets=[-0.5])
    assert branch.status == 0 and branch.points[0].loading == "roller"
    assert_allclose(branch.points[-1].fx, -0.6, rtol=1e-12)
    reference = solve_equilibrium(chain, axial_force=-0.5)
    hit = branch.points[branch.targets[0]]
    assert_allclose(hit.joint_angles, reference.joint_angles, atol=1e-10)
    with pytest.raises(InputError):
        trace_path(chain, control="force", force_max=-0.6, start=solve_equilibrium(chain, tip=(3.0, 0.5)))


def test_followed_curve_switches_to_the_stable_branch() -> None:
    """The three-link Z chain: where its Z path loses stability at the bifurcation, the
    followed curve goes on along the stable U branch (the exact same equilibria as
    solving at the points from a U-shaped guess)."""
    chain = load_model("paper-three-link-z").chain
    branch = curve(chain, [0.02, 0.1, 0.3])
    assert [p.shape for p in branch.points] == ["Z", "U", "U"]
    assert all(p.stable for p in branch.points)
    bif = _kinds(branch, "bifurcation")
    assert len(bif) == 1 and "stable branch U" in bif[0].detail
    assert 0.02 < bif[0].dx < 0.1
    for p in branch.points[1:]:
        other = solve_equilibrium(chain, tip=p.tip, initial_guess=p.joint_angles + 0.01)
        assert_allclose(other.joint_angles, p.joint_angles, atol=1e-9)
    # the connected Z path itself is unstable beyond the bifurcation
    assert trace_path(chain, dx_max=0.1, steps=20).points[-1].index == 1


def test_followed_curve_agrees_with_the_global_minimum_after_switching() -> None:
    equilibria = pytest.importorskip("stiffchain.search")
    chain = load_model("paper-three-link-z").chain
    mine = curve(chain, [0.1, 0.3])
    other = equilibria.global_path(chain, [0.1, 0.3])
    assert_allclose([p.fx for p in mine.points], [p.fx for p in other.points], rtol=1e-8)


# --- hardening (issue 3): snaps under displacement control, the pinned-base point ----------

SNAPPING = Chain(
    link_lengths=np.ones(3),
    joint_stiffness=np.array([3.794, 0.258, 0.301]),
    initial_angles=np.array([0.637, -0.504, -0.161]),
)


@pytest.mark.slow  # about 4 s: in the slow run
def test_followed_curve_snaps_at_folds_like_the_reduced_search() -> None:
    from stiffchain.search import followed_path

    grid = np.linspace(0.0, 3.6, 11)
    branch = curve(SNAPPING, grid)
    assert branch.status == 0, branch.message
    assert len(branch.points) == grid.size
    assert all(p.stable for p in branch.points)  # never continues on the unstable side of a fold
    folds, jumps = _kinds(branch, "fold"), _kinds(branch, "jump")
    assert len(folds) == 2 and len(jumps) == 2
    assert_allclose([j.dx for j in jumps], [f.dx for f in folds], rtol=0, atol=1e-12)
    reference = followed_path(SNAPPING, grid)
    assert_allclose(branch.array("fx"), reference.array("fx"), rtol=0, atol=1e-9)
    assert_allclose(
        [j.dx for j in jumps], [e.dx for e in reference.events if e.kind == "jump"], rtol=0, atol=1e-5
    )


def test_damped_descent_lands_where_the_reduced_search_does() -> None:
    from stiffchain.continuation.followed_curve import land_at

    snap_step = TraceOptions().snap_step
    for jump in _kinds(curve(SNAPPING, [3.0]), "jump"):
        assert jump.point is not None and jump.target is not None
        landed = land_at(SNAPPING, jump.point, jump.point.dx + snap_step * SNAPPING.total_length)
        assert landed is not None and landed.stable
        assert_allclose(landed.joint_angles, jump.target.joint_angles, rtol=0, atol=1e-9)
        assert landed.residual < 1e-12


@pytest.mark.parametrize("model", ["paper-three-link-u", "paper-three-link"])
def test_tip_passing_the_pinned_base_turns_the_chain_over(model: str) -> None:
    chain = load_model(model).chain
    x0 = float(unloaded_tip(chain)[0])
    d = 0.2
    branch = curve(chain, [x0 - d, x0 + d])
    assert branch.status == 0, branch.message
    before, after = branch.points[-2:]
    assert before.stable and after.stable
    # pinned base, roller line through it: E(x) = E(-x), the far side is the mirror image
    assert_allclose(after.fx, -before.fx, rtol=1e-9)
    jumps = _kinds(branch, "jump")
    assert len(jumps) == 1 and abs(jumps[0].dx - x0) < 1e-9 and "pinned base" in jumps[0].detail
    with pytest.raises(InputError, match="pinned base"):
        curve(chain, [x0])


def test_branches_at_the_pinned_base_do_not_stall() -> None:
    chain = load_model("paper-three-link-u").chain
    branches = bifurcation_branches(chain, dx_max=2.5, steps=50)
    assert [b.status for b in branches] == [0]
    assert "pinned base" in branches[0].message


def test_near_full_extension_matches_eq1_and_the_edge_is_refused() -> None:
    chain = load_model("paper-two-link-bent").chain  # alpha = pi/6, k = 1, L = 1
    alpha = np.pi / 6
    dx = -0.267949  # 2 - 2 cos(alpha) = 0.2679491924: the tip 1.6e-7 from full extension
    phi = np.arccos(np.cos(alpha) - dx / 2)  # alpha + q of eq. 1
    branch = curve(chain, [dx])
    assert branch.status == 0, branch.message
    assert_allclose(branch.points[0].fx, -2 * (phi - alpha) / np.sin(phi), rtol=1e-8)
    with pytest.raises(InputError, match="fully stretched"):
        curve(chain, [2 * np.cos(alpha) - 2])


def test_imperfect_column_knee_is_not_jumped() -> None:
    """A long pinned-pinned chain with random tiny initial angles: under displacement control
    its force rises steeply, turns a sharp knee below the Euler load and then follows the
    elastica.  Long predictor steps across the knee used to land on another branch (a
    spurious fold, then a chain "locking up" at forces far above pi^2)."""
    n = 2000
    a = 1.0 / n
    rng = np.random.default_rng(0)
    chain = Chain.uniform(
        n, length=a, stiffness=1 / a, base_stiffness=0.0, initial_angles=rng.normal(0.0, 1e-4, n)
    )
    branch = curve(chain, dx_max=0.3, points=11)
    dxs = np.linspace(0.0, 0.3, 11)[1:]
    assert branch.status == 0, branch.message
    assert not _kinds(branch, "fold") and not _kinds(branch, "jump")
    # independent: Newton at each dx, stepping from the unloaded chain in small increments
    x0, y0 = unloaded_tip(chain)
    q = chain.initial_angles.copy()
    expected = {}
    for dx in np.unique(np.concatenate([np.geomspace(1e-7, 0.3, 60), dxs])):
        e = solve_equilibrium(chain, tip=(x0 - dx, y0), initial_guess=q)
        q = e.joint_angles
        expected[float(dx)] = e.fx
    got = {p.dx: p.fx for p in branch.points}
    for target in dxs:
        key = min(got, key=lambda d: abs(d - target))
        assert_allclose(key, target, rtol=0.0, atol=1e-11)
        # fx is ill-conditioned in dx near the straight state (d fx/dx ~ 1e6 here)
        assert_allclose(got[key], expected[float(target)], rtol=1e-7)
    assert all(p.stable for p in branch.points)
    assert -branch.points[-1].fx < 1.2 * np.pi**2


def test_small_requested_shortenings_after_buckling_are_solved() -> None:
    """The first step off a pitchfork shortens the chain by ~ds^2; targets below it were skipped."""
    branch = curve(load_model("paper-three-link").chain, [0.001, 0.01, 0.1])
    assert branch.status == 0, branch.message
    assert_allclose([p.dx for p in branch.points], [0.001, 0.01, 0.1], rtol=1e-9)
    # exact 3-link U branch: F = k phi / (L sin phi) at shortening 2 L (1 - cos phi)
    phi = np.arccos(1 - np.array([0.001, 0.01, 0.1]) / 2)
    assert_allclose([-p.fx for p in branch.points], phi / np.sin(phi), rtol=1e-9)
    n = 50
    (u_plus,) = buckled_branches(
        Chain.uniform(n, length=1 / n, stiffness=n, base_stiffness=0.0),
        modes=1,
        dx_max=0.1,
        targets=[1e-4, 1e-3],
        signs=(1,),
    )
    dxs = [p.dx for p in u_plus.points]
    for target in (1e-4, 1e-3, 0.1):
        assert min(abs(d - target) for d in dxs) < 1e-12


def test_dense_targets_do_not_look_like_a_lock_up() -> None:
    """fault-and-input-testing M6: with many steps asked for, each step moves the control little,
    and the stall test (less than 1e-3 of the way left in 40 steps) called it a lock-up.  The
    test is now relative to the step asked for: here the trace just runs out of max_steps."""
    (branch,) = buckled_branches(
        Chain.uniform(4), modes=1, dx_max=0.5, steps=100_000, max_steps=120, signs=(1,)
    )
    assert branch.status == 1 and "locks up" not in branch.message, branch.message
    bent = Chain.uniform(4, initial_angles=[0.1, -0.2, 0.1, 0.05])
    path = trace_path(bent, dx_max=1.0, steps=100_000, max_steps=120)
    assert path.status == 1 and "locks up" not in path.message, path.message


# ---------------------------------------------------------------- step control, failed refinement


def test_failed_event_refinement_is_reported_not_hidden(monkeypatch: pytest.MonkeyPatch) -> None:
    """When the root finder fails, the events stay at a step's end point and say so."""
    chain = load_model("paper-three-link").chain

    def failing(*args: object, **kwargs: object) -> float:
        raise ValueError("forced failure of the bracketing root finder")

    monkeypatch.setattr(event_module, "brentq", failing)
    branch = trace_path(chain, control="force", force_max=-3.5, steps=20)
    bif = _kinds(branch, "bifurcation")
    assert len(bif) == 2
    for e in bif:
        assert not e.success and e.status == Status.UNCERTAIN
        assert "not refined" in e.detail and "not refined" in e.message
        # the location is an accepted point of the path, not the refined bifurcation
        assert any(e.point is p for p in branch.points)
        assert abs(e.fx - round(e.fx)) > 1e-6
    assert branch.status == Status.UNCERTAIN and not branch.success
    # the two bifurcations and the loss of stability at the first
    assert "3 event(s) not refined" in branch.message and branch.message.startswith("completed")
    # with the root finder working, the same path is a success with refined events
    monkeypatch.undo()
    good = trace_path(chain, control="force", force_max=-3.5, steps=20)
    assert good.status == Status.SUCCESS and all(e.success for e in good.events)


def test_failed_refinement_makes_the_followed_curve_uncertain(monkeypatch: pytest.MonkeyPatch) -> None:
    def failing(*args: object, **kwargs: object) -> float:
        raise ValueError("forced failure of the bracketing root finder")

    monkeypatch.setattr(event_module, "brentq", failing)
    branch = curve(SNAPPING, [1.0, 3.0])
    assert branch.status == Status.UNCERTAIN and "not refined" in branch.message
    assert any(not e.success for e in branch.events)


def test_trace_options_are_used() -> None:
    """A stricter quasi-buckling fraction drops the four-link Z event; the options are checked."""
    chain = load_model("paper-four-link-z").chain
    strict = trace_path(chain, dx_max=1.0, steps=100, options=TraceOptions(quasi_buckling_fraction=0.01))
    assert strict.status == 0 and not _kinds(strict, "quasi_buckling")
    short = trace_path(chain, dx_max=1.0, steps=100, options=TraceOptions(force_limit=0.5))
    assert short.status == Status.TURNED_BACK and "locks up" in short.message
    with pytest.raises(InputError, match=r"options\.max_turn"):
        TraceOptions(max_turn=-1.0)
    with pytest.raises(InputError, match=r"options\.stall_steps"):
        TraceOptions(stall_steps=0)
    with pytest.raises(InputError, match="options"):
        trace_path(chain, dx_max=1.0, options={"max_turn": 0.1})  # type: ignore[arg-type]


def test_old_module_constants_warn_and_keep_their_values() -> None:
    import stiffchain.continuation as continuation

    with pytest.warns(DeprecationWarning, match="TraceOptions"):
        assert continuation.QUASI_BUCKLING_FRACTION == 0.5
    with pytest.warns(DeprecationWarning, match="force_limit"):
        assert continuation.FORCE_LIMIT == TraceOptions().force_limit
    with pytest.raises(AttributeError):
        continuation.NO_SUCH_NAME  # noqa: B018
