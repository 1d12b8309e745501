"""All equilibria at a tip position, global/followed paths and hysteresis (stiffchain.search)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from stiffchain import Chain, InputError
from stiffchain.model.files import load_model
from stiffchain.model.kinematics import joint_distance, tip_jacobian, tip_position, unloaded_tip
from stiffchain.search import (
    all_equilibria,
    equilibrium_near,
    followed_path,
    global_path,
    hysteresis,
)
from stiffchain.search.paths import track_branch
from stiffchain.search.reference import hessian

STRAIGHT3 = Chain.from_lists([1, 1, 1], [0, 1, 1])
# found by a random scan: a bent three-link chain whose axial loading snaps (loading and
# unloading jump at different shortenings), a closed hysteresis loop
SNAP = Chain.from_lists(
    [1, 1, 1],
    [3.601063494209201, 2.7685279516026866, 2.1626288773676037],
    [0.9644191013828403, -1.2517457331251074, 0.7001321938066845],
)


def _model(name: str) -> Chain:
    return load_model(name).chain


# ----------------------------------------------------------------- two links: eq. 1


@pytest.mark.parametrize("alpha", [0.0, np.pi / 6])
@pytest.mark.parametrize("q", [0.1, 0.4, 0.9])
def test_two_link_configurations_and_eq1_force(alpha: float, q: float) -> None:
    # the paper's k is our k: the middle joint turns by -2 (alpha + q), so E = 2 k q^2
    chain = _model("paper-two-link" if alpha == 0 else "paper-two-link-bent")
    found = all_equilibria(chain, dx=2 * (np.cos(alpha) - np.cos(alpha + q)))
    assert found.complete and len(found) == 2
    by_base = sorted(found.equilibria, key=lambda e: -e.joint_angles[0])
    upper = by_base[0]
    assert_allclose(upper.joint_angles, [alpha + q, -2 * (alpha + q)], atol=1e-12)
    assert_allclose(-upper.fx, 2 * q / np.sin(alpha + q), rtol=1e-10)
    assert_allclose(upper.fy, 0.0, atol=1e-10)
    assert_allclose(chain.strain_energy(upper.joint_angles), 2 * q * q, rtol=1e-12)
    # the mirror image, the other elbow (its spring angle taken within half a turn of q0)
    mirror = by_base[1].joint_angles
    assert_allclose(mirror[0], -(alpha + q), atol=1e-12)
    assert_allclose(np.cos(mirror[1]), np.cos(2 * (alpha + q)), atol=1e-12)
    assert_allclose(np.sin(mirror[1]), np.sin(2 * (alpha + q)), atol=1e-12)
    assert abs(mirror[1] - chain.initial_angles[1]) <= np.pi
    assert all(e.residual < 1e-11 for e in found.equilibria)


# ----------------------------------------------------------------- three links


def test_straight_three_link_small_shortening_has_u_and_z_pairs() -> None:
    found = all_equilibria(STRAIGHT3, dx=1e-4)
    assert [e.shape for e in found.equilibria] == ["U", "U", "Z", "Z"]
    assert [e.index for e in found.equilibria] == [0, 0, 1, 1]
    assert_allclose([-e.fx for e in found.equilibria], [1, 1, 3, 3], rtol=1e-3)  # k/L and 3k/L
    z = found.equilibria[2].joint_angles
    assert_allclose(z / z[0], [1, -3, 3], rtol=1e-3)  # the paper's (phi, -3 phi, 3 phi)


@pytest.mark.parametrize("phi", [0.05, 0.3, 0.8, 1.3])
def test_three_link_exact_u_branch(phi: float) -> None:
    found = all_equilibria(STRAIGHT3, dx=2 * (1 - np.cos(phi)))
    u = [e for e in found.equilibria if e.stable]
    assert len(u) == 2
    for e in u:
        s = np.sign(e.joint_angles[0])
        assert_allclose(e.joint_angles, s * phi * np.array([1, -1, -1]), atol=1e-10)
        assert_allclose(-e.fx, phi / np.sin(phi), rtol=1e-10)
        assert_allclose(e.fy, 0.0, atol=1e-10)


def test_reduced_and_multistart_find_the_same_set() -> None:
    for name, dx in [("paper-four-link-u", 0.4), ("paper-four-link-z", 0.4), ("paper-three-link-u", 0.3)]:
        chain = _model(name)
        reduced = all_equilibria(chain, dx=dx)
        multi = all_equilibria(chain, dx=dx, method="multistart")
        assert reduced.complete and not multi.complete and "incomplete" in multi.message
        assert_allclose(multi.energies, reduced.energies, rtol=1e-9)
        for a, b in zip(reduced.equilibria, multi.equilibria, strict=True):
            assert a.index == b.index
            assert_allclose(a.force, b.force, rtol=1e-8, atol=1e-10)


@pytest.mark.slow  # about 3 s: in the slow run
def test_five_links_reduced_matches_multistart() -> None:
    chain = Chain.uniform(5, initial_angles=[0.3, -0.2, 0.25, -0.35, 0.1])
    reduced = all_equilibria(chain, dx=0.3)
    multi = all_equilibria(chain, dx=0.3, method="multistart", starts=400)
    assert len(reduced) >= 2
    assert_allclose(reduced.energies, multi.energies, rtol=1e-9)
    assert [e.index for e in reduced.equilibria] == [e.index for e in multi.equilibria]


# a pair of index-1 equilibria born at a fold of the inner-stationary set between two outer
# grid nodes (review R2 F1): the sign test had no match for them and the set said complete
FOLD_PAIR = Chain(
    [0.8180031978622823, 0.61271699172287, 1.126611819328121, 1.2974581753663332],
    [1.1470479744060584, 2.629584934280584, 2.45224266468455, 0.6486724419806769],
    None,
    "roller",
)
FOLD_DX, FOLD_DY = 1.4780405750595886, 0.014854342913497038


def test_reduced_finds_a_pair_born_between_grid_nodes() -> None:
    found = all_equilibria(FOLD_PAIR, dx=FOLD_DX, dy=FOLD_DY)
    assert found.complete and found.success
    assert len(found) == 8
    for guess in ([0.63181556, 2.56162622, 2.67523984, 0.42777173], [-0.619, -2.560, -2.676, -0.427]):
        e = equilibrium_near(FOLD_PAIR, guess, dx=FOLD_DX, dy=FOLD_DY)
        assert e.index == 1
        assert min(joint_distance(FOLD_PAIR, e.joint_angles, f.joint_angles) for f in found.equilibria) < 1e-6


def test_reduced_finds_a_branch_that_crosses_the_domain_edge_between_grid_nodes() -> None:
    """An inner branch wound past half a turn of joint 2 between two outer nodes: the nodes
    keep their count, but the nearest-point match is not mutual (found by the class test)."""
    chain = Chain(
        [0.292570067893756, 0.2275677036940167, 0.2261505619107343, 0.43616627768253124],
        [573.9056930869613, 1322.2612210860786, 952.9486274283297, 1473.7015732323478],
        [-0.20633682726846217, -0.1482271857494325, -0.05366616628132267, -0.43358316619960324],
        "roller",
    )
    dx, dy = 0.502914438707057, 0.058258785284524404
    found = all_equilibria(chain, dx=dx, dy=dy)
    e = equilibrium_near(chain, [-1.149, -2.977, -2.617, -0.358], dx=dx, dy=dy)
    assert e.index == 1 and len(found) == 10
    assert min(joint_distance(chain, e.joint_angles, f.joint_angles) for f in found.equilibria) < 1e-6


def _random_case(rng: np.random.Generator, trial: int) -> tuple[Chain, float, float] | None:
    """A random 3- or 4-link roller chain (straight or bent, SI or unit scale, a passive base
    every fifth) and a reachable tip displacement (lateral every fourth but one), or None."""
    n = int(rng.integers(3, 5))
    length, stiffness = (0.3, 500.0) if trial % 2 else (1.0, 1.0)
    lengths = length * rng.uniform(0.5, 1.5, n)
    k = stiffness * rng.uniform(0.3, 3.0, n)
    if trial % 5 == 0:
        k[0] = 0.0
    q0 = rng.normal(0.0, 0.3, n) if trial % 3 else np.zeros(n)
    chain = Chain(lengths, k, q0, "roller")
    x0, y0 = unloaded_tip(chain)
    dx = rng.uniform(0.0, 0.6) * chain.total_length
    dy = rng.normal(0.0, 0.1) * chain.total_length if trial % 4 else 0.0
    reach = float(np.hypot(x0 - dx, y0 + dy))
    if reach > chain.total_length or reach < max(0.0, 2 * float(np.max(lengths)) - chain.total_length):
        return None
    return chain, dx, dy


def _check_complete_against_multistart(seed: int, trials: int, starts: int) -> int:
    """Every equilibrium a many-start multistart finds is in the reduced set, which says
    complete; returns how many cases were tried."""
    rng = np.random.default_rng(seed)
    tried = 0
    for trial in range(trials):
        case = _random_case(rng, trial)
        if case is None:
            continue
        chain, dx, dy = case
        tried += 1
        reduced = all_equilibria(chain, dx=dx, dy=dy)
        brute = all_equilibria(chain, dx=dx, dy=dy, method="multistart", starts=starts, seed=trial)
        assert reduced.complete and reduced.success
        for e in brute.equilibria:
            nearest = min(joint_distance(chain, e.joint_angles, f.joint_angles) for f in reduced.equilibria)
            assert nearest < 1e-5, (seed, trial, e.joint_angles)
    return tried


@pytest.mark.slow  # about 12 s of CPU: in the slow run, beside its 4 x 40 trials below
def test_reduced_is_complete_on_random_chains() -> None:
    assert _check_complete_against_multistart(seed=21, trials=6, starts=300) >= 4


@pytest.mark.slow
@pytest.mark.parametrize("seed", [11, 12])
def test_reduced_is_complete_on_many_random_chains(seed: int) -> None:
    """Seeds 11 and 12 held three cases with misses before the fold and match seeding."""
    assert _check_complete_against_multistart(seed=seed, trials=24, starts=800) >= 15


# ----------------------------------------------------------------- derivatives by finite differences


def _lagrangian_gradient(chain: Chain, q: np.ndarray, force: np.ndarray) -> np.ndarray:
    return np.asarray(
        chain.joint_stiffness * (q - chain.initial_angles) - tip_jacobian(chain.link_lengths, q).T @ force
    )


@pytest.mark.parametrize("name", ["paper-three-link-z", "paper-four-link-u", "paper-four-link-z"])
def test_hessian_of_lagrangian_by_finite_differences(name: str) -> None:
    chain = _model(name)
    rng = np.random.default_rng(3)
    q = chain.initial_angles + rng.normal(0, 0.4, chain.n)
    force = rng.normal(0, 1, 2)
    h = 1e-6

    def grad(x: np.ndarray) -> np.ndarray:
        return _lagrangian_gradient(chain, x, force)

    numeric = np.column_stack([(grad(q + h * e) - grad(q - h * e)) / (2 * h) for e in np.eye(chain.n)])
    assert_allclose(hessian(chain, q, force), numeric, atol=1e-8)


@pytest.mark.parametrize(
    "name,dx",
    [
        ("paper-three-link-u", 0.5),
        ("paper-four-link-z", 0.3),
        ("paper-four-link-u", 0.8),
        ("paper-three-link", 0.2),
    ],
)
def test_energy_slope_and_tangent_stiffness_by_finite_differences(name: str, dx: float) -> None:
    chain = _model(name)
    for e in all_equilibria(chain, dx=dx).equilibria:
        h = 1e-5
        plus = equilibrium_near(chain, e.joint_angles, dx=dx + h)
        minus = equilibrium_near(chain, e.joint_angles, dx=dx - h)
        # dE/d(dx) = -fx along a branch (the force is the multiplier of the tip constraint)
        slope = (chain.strain_energy(plus.joint_angles) - chain.strain_energy(minus.joint_angles)) / (2 * h)
        assert_allclose(slope, -e.fx, rtol=1e-6, atol=1e-8)
        # tangent stiffness d fx / d x = -d fx / d(dx)
        assert_allclose(-(plus.fx - minus.fx) / (2 * h), e.tangent_stiffness, rtol=1e-5, atol=1e-6)


def test_stability_index_matches_the_reduced_energy_curvature() -> None:
    # n = 3 with a pinned base: the reduced energy E(q1) (last two angles from the IK) is
    # a function of one variable; its second derivative has the sign of the index
    chain = _model("paper-three-link-u")
    dx = 0.3
    found = all_equilibria(chain, dx=dx)
    x0, y0 = unloaded_tip(chain)
    target = np.array([x0 - dx, y0])
    for e in found.equilibria:
        elbow = 1 if np.sin(e.joint_angles[2]) > 0 else -1

        def reduced(q1: float, elbow: int = elbow) -> float:
            d = target - np.array([np.cos(q1), np.sin(q1)])
            c = (d @ d - 2) / 2
            q3 = elbow * np.arccos(c)
            t2 = np.arctan2(d[1], d[0]) - np.arctan2(np.sin(q3), 1 + np.cos(q3))
            q = np.array([q1, t2 - q1, q3])
            q0 = chain.initial_angles[1:]
            q[1:] = q0 + (q[1:] - q0 + np.pi) % (2 * np.pi) - np.pi
            assert_allclose(tip_position(chain.link_lengths, q), target, atol=1e-12)
            return chain.strain_energy(q)

        q1, h = e.joint_angles[0], 1e-4
        first = (reduced(q1 + h) - reduced(q1 - h)) / (2 * h)
        second = (reduced(q1 + h) - 2 * reduced(q1) + reduced(q1 - h)) / h**2
        assert abs(first) < 1e-6
        assert (second > 0) == (e.index == 0)


# ----------------------------------------------------------------- the paper's cases


def test_paper_three_link_u_no_jump_followed_equals_global() -> None:
    chain = _model("paper-three-link-u")
    dxs = np.linspace(0, 1.5, 16)
    followed = followed_path(chain, dxs)
    glob = global_path(chain, dxs)
    assert not [e for e in followed.events if e.kind in ("jump", "bifurcation")]
    assert not [e for e in glob.events if e.kind == "jump"]
    assert_allclose(followed.array("fx"), glob.array("fx"), rtol=1e-9, atol=1e-12)
    assert all(p.stable and p.shape == "U" for p in followed.points[1:])
    assert np.all(np.diff(followed.array("fx")) < 0)  # the compressive force grows smoothly
    # four equilibria at a moderate shortening: the observed U and three others (Fig. 7)
    found = all_equilibria(chain, dx=0.2)
    assert len(found) == 4 and found.equilibria[0] is not None
    assert_allclose(found.global_minimum.fx, followed.points[2].fx, rtol=1e-9)


def test_paper_three_link_z_symmetric_branch_bifurcates() -> None:
    # The Fig. 8 chain is point-symmetric (alpha2 = -alpha1).  Under displacement control
    # the symmetric Z branch loses stability at a pitchfork; the observed path turns onto
    # the asymmetric branch (a kink in F(dx), no jump) and its shape then turns from Z to U.
    chain = _model("paper-three-link-z")
    path = followed_path(chain, np.linspace(0, 0.5, 11))
    kinds = [e.kind for e in path.events]
    assert kinds == ["bifurcation", "shape_change"]
    bif = path.events[0]
    assert_allclose(bif.dx, 0.040735, atol=2e-6)
    assert_allclose(bif.fx, -1.01225, atol=1e-4)
    # independent check: the symmetric branch changes index across the located point
    start = equilibrium_near(chain, chain.initial_angles, dx=0.0)
    before, _ = track_branch(chain, start, bif.dx - 1e-4, 0.0, require_stable=False)
    assert before is not None
    after, _ = track_branch(chain, before, bif.dx + 1e-4, 0.0, require_stable=False)
    assert before is not None and after is not None
    assert (before.index, after.index) == (0, 1)
    assert abs(before.min_eigenvalue) < 2e-3
    # the global path sees the same branching, and no jump
    glob = global_path(chain, np.linspace(0, 0.5, 11))
    assert [e.kind for e in glob.events] == ["bifurcation", "shape_change"]
    assert_allclose(glob.array("fx"), path.array("fx"), rtol=1e-8)


def test_paper_four_link_z_quasi_buckling_and_global_switch() -> None:
    chain = _model("paper-four-link-z")
    dxs = np.linspace(0, 1.0, 21)
    followed = followed_path(chain, dxs)
    assert not [e for e in followed.events if e.kind == "jump"]
    stiffness = followed.array("tangent_stiffness")
    eig = followed.array("min_eigenvalue")
    # quasi-buckling: the smallest eigenvalue dips without reaching zero, stiffness collapses
    dip = int(np.argmin(eig[1:8])) + 1
    assert 0 < eig[dip] < 0.2 and eig[dip - 1] > eig[dip] < eig[dip + 1]
    assert stiffness[0] > 5 and stiffness[6] < 0.5
    # the global minimum switches to another branch later (the followed path does not)
    glob = global_path(chain, dxs)
    jumps = [e for e in glob.events if e.kind == "jump"]
    assert len(jumps) == 1
    j = jumps[0]
    assert j.point is not None and j.target is not None
    assert_allclose(j.dx, 0.77346, atol=1e-4)
    assert_allclose(
        chain.strain_energy(j.point.joint_angles), chain.strain_energy(j.target.joint_angles), rtol=1e-5
    )  # Maxwell point: equal energies
    assert j.point.stable and j.target.stable
    assert abs(j.point.fx - j.target.fx) > 0.02


# ----------------------------------------------------------------- hysteresis


@pytest.mark.slow  # about 5 s: in the slow run
def test_hysteresis_loop_area_equals_the_energy_dropped_at_the_jumps() -> None:
    cycle = hysteresis(SNAP, 1.711, 121)
    loading = [e for e in cycle.loading.events if e.kind == "jump"]
    unloading = [e for e in cycle.unloading.events if e.kind == "jump"]
    assert len(loading) == 1 and len(unloading) == 1
    assert_allclose(loading[0].dx, 1.271815, atol=1e-5)
    assert_allclose(unloading[0].dx, 1.036735, atol=1e-5)
    assert unloading[0].dx < loading[0].dx
    assert cycle.dissipated_energy > 0 and cycle.jump_energy > 0
    assert_allclose(cycle.dissipated_energy, cycle.jump_energy, rtol=2e-3)
    ((lo, hi),) = cycle.intervals
    assert lo <= unloading[0].dx + 0.02 and hi >= loading[0].dx - 0.02
    for e in (*loading, *unloading):
        assert e.point is not None and e.target is not None
        assert e.target.stable
        # at a fold under displacement control the reduced Hessian is singular
        assert abs(e.point.min_eigenvalue) < 1e-2
        assert SNAP.strain_energy(e.target.joint_angles) < SNAP.strain_energy(e.point.joint_angles)


@pytest.mark.slow  # two hysteresis loops of 31 and 121 points: seconds
def test_hysteresis_area_converges_with_the_grid() -> None:
    coarse = hysteresis(SNAP, 1.711, 31)
    fine = hysteresis(SNAP, 1.711, 121)
    err_coarse = abs(coarse.dissipated_energy - coarse.jump_energy)
    err_fine = abs(fine.dissipated_energy - fine.jump_energy)
    assert err_fine < err_coarse / 4


def test_straight_chain_followed_from_rest_buckles_into_u() -> None:
    path = followed_path(STRAIGHT3, np.linspace(0, 0.5, 6))
    assert path.events[0].kind == "bifurcation" and path.events[0].dx == 0.0
    assert [p.shape for p in path.points] == ["straight"] + ["U"] * 5
    phi = np.arccos(1 - path.array("dx")[1:] / 2)
    assert_allclose(-path.array("fx")[1:], phi / np.sin(phi), rtol=1e-10)


def test_no_hysteresis_without_jumps() -> None:
    cycle = hysteresis(_model("paper-four-link-u"), 1.0, 11)
    assert cycle.intervals == () and cycle.jumps == ()
    assert abs(cycle.dissipated_energy) < 1e-9


# ----------------------------------------------------------------- the other solver


def test_agrees_with_solve_equilibrium() -> None:
    equilibrium = pytest.importorskip("stiffchain.continuation.solve")
    for name, dx in [("paper-four-link-u", 0.4), ("paper-four-link-z", 0.4), ("paper-three-link-u", 0.5)]:
        chain = _model(name)
        for e in all_equilibria(chain, dx=dx).equilibria:
            other = equilibrium.solve_equilibrium(
                chain, tip=e.tip, loading="position", initial_guess=e.joint_angles
            )
            assert_allclose(other.joint_angles, e.joint_angles, atol=1e-9)
            assert_allclose(other.force, e.force, rtol=1e-8, atol=1e-10)
            assert other.index == e.index
            assert_allclose(other.tangent_stiffness, e.tangent_stiffness, rtol=1e-6, atol=1e-9)


# ----------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "kwargs,argument",
    [
        ({"dx": 6.5}, "dx"),  # tip 3.5 behind the base: beyond reach of three unit links
        ({"dx": -0.1}, "dx"),  # a straight chain cannot be stretched
        ({"dx": float("nan")}, "dx"),
        ({"dx": 0.1, "dy": float("inf")}, "dy"),
        ({"dx": 0.1, "dy": 5.0}, "dy"),
        ({"dx": "abc"}, "dx"),
        ({"dx": 0.1, "method": "brute"}, "method"),
        ({"dx": 0.1, "samples": 3}, "samples"),
    ],
)
def test_bad_input_names_the_argument(kwargs: dict[str, object], argument: str) -> None:
    with pytest.raises(InputError) as info:
        all_equilibria(STRAIGHT3, **kwargs)  # type: ignore[arg-type]
    assert info.value.argument == argument


def test_reduced_refuses_long_chains_and_paths_validate() -> None:
    with pytest.raises(InputError) as info:
        all_equilibria(Chain.uniform(6), dx=0.1)
    assert info.value.argument == "method"
    with pytest.raises(InputError) as info:
        hysteresis(STRAIGHT3, 0.0)
    assert info.value.argument == "dx_max"
    with pytest.raises(InputError) as info:
        hysteresis(STRAIGHT3, 6.5)
    assert info.value.argument == "dx"
    with pytest.raises(InputError) as info:
        followed_path(STRAIGHT3, [0.1, float("nan")])
    assert info.value.argument == "dx_values"
    with pytest.raises(InputError) as info:
        followed_path(STRAIGHT3, [0.1, 0.2], direction="sideways")  # type: ignore[arg-type]
    assert info.value.argument == "direction"


def test_search_strain_energy_is_a_deprecated_alias_of_the_chain_method() -> None:
    import stiffchain.search as search

    chain = _model("paper-three-link-u")
    q = chain.initial_angles + np.array([0.1, -0.2, 0.3])
    with pytest.warns(DeprecationWarning, match="chain.strain_energy"):
        alias = search.strain_energy
    assert alias(chain, q) == chain.strain_energy(q)
    with pytest.raises(AttributeError):
        _ = search.no_such_name
