"""Load-controlled path following under general loads (issue 9 items 5 and 6).

Every number is checked against an independent method: the core Newton from a mode-shaped
guess, the roller chain's force-controlled trace, the buckling eigenproblem, the exact
discrete solution of a tip moment, the linearised eigenproblem of a heavy column.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.linalg import eigh

from stiffchain.continuation import trace_path
from stiffchain.continuation.loaded import LoadPathOptions, load_path, loaded_equilibrium
from stiffchain.critical.modes import buckling, critical_force
from stiffchain.errors import InputError
from stiffchain.mechanics.loading import LoadCase, Potential, TipSupport
from stiffchain.mechanics.newton import KKTSystem, NewtonOptions, newton
from stiffchain.mechanics.stability import classify
from stiffchain.model.chain import Chain
from stiffchain.model.kinematics import absolute_angles, unloaded_tip
from stiffchain.results import LoadPath, Status


def cantilever(n: int, length: float = 1.0, stiffness: float = 1.0) -> Chain:
    """A straight free cantilever of ``n`` links with the clamp spring ``2k`` (second order)."""
    return Chain.uniform(n, length=length, stiffness=stiffness, base_stiffness=2.0 * stiffness, tip="free")


def test_straight_cantilever_buckles_onto_its_stable_branch_with_no_guess() -> None:
    chain = cantilever(6)
    p_c = critical_force(chain)
    case = LoadCase("free", force=(-p_c, 0.0))
    path = load_path(chain, case, load_max=1.6, steps=40, branches=True)
    assert path.success, path.message
    assert [e.kind for e in path.events] == ["bifurcation"]
    end = path.points[-1]
    assert end.load_factor == pytest.approx(1.6, abs=1e-14)
    assert end.stable and end.success
    # independent: the core Newton at the final load from the first mode (the same sign)
    mode = buckling(chain, modes=1).modes[0].joint_angles
    guess = absolute_angles(0.5 * mode / np.max(np.abs(mode)))
    if np.dot(guess, end.theta) < 0:
        guess = -guess
    pot = Potential(chain, case.scaled(1.6))
    solved = newton(KKTSystem(pot), guess, np.zeros(0), NewtonOptions(tol=1e-13))
    assert solved.converged
    assert classify(pot, solved.theta, solved.z).index == 0
    assert_allclose(end.tip, pot.tip(solved.theta), atol=1e-11 * chain.total_length)
    assert abs(end.tip[1]) > 0.3 * chain.total_length  # far off the straight state
    # the other side is the mirror image
    assert len(path.branches) == 1
    mirror = path.branches[0][-1]
    assert mirror.load_factor == pytest.approx(1.6, abs=1e-14)
    assert_allclose(mirror.tip, [end.tip[0], -end.tip[1]], atol=1e-10)
    # the side taken has the positive first mode entry; the mode is the buckling mode
    assert path.critical_mode is not None
    assert path.critical_mode[0] > 0 and np.dot(path.critical_mode, end.theta) > 0
    expected = absolute_angles(mode)
    expected = expected / np.linalg.norm(expected) * np.sign(expected[0])
    assert_allclose(path.critical_mode, expected, atol=1e-6)


@pytest.mark.parametrize(
    "chain",
    [
        cantilever(5),
        Chain.uniform(5, stiffness=1.0, base_stiffness=0.0, tip="roller"),
        Chain([1.0, 0.7, 1.3, 0.5], [3.0, 1.0, 2.0, 1.5], tip="roller"),
        Chain([1.0, 0.7, 1.3, 0.5], [3.0, 1.0, 2.0, 1.5], tip="free"),
    ],
    ids=["cantilever", "pinned-roller", "mixed-roller", "mixed-free"],
)
def test_bifurcation_load_of_a_straight_chain_is_its_critical_force(chain: Chain) -> None:
    p_c = critical_force(chain)
    tip: TipSupport = "free" if chain.tip == "free" else "roller"
    case = LoadCase(tip, force=(-p_c, 0.0), point=unloaded_tip(chain))
    path = load_path(chain, case, load_max=1.3, steps=20)
    assert path.critical_kind == "bifurcation"
    assert abs(path.critical_load_factor - 1.0) < 1e-8
    assert path.points[-1].stable
    assert path.events[0].point.load_factor == path.critical_load_factor


@pytest.mark.parametrize("q0", [[0.0, 0.3, -0.6, 0.3], [0.05, 0.1, 0.1, 0.05]])
def test_fold_of_a_bent_roller_chain_matches_the_force_controlled_trace(q0: list[float]) -> None:
    chain = Chain.uniform(4, stiffness=1.0, initial_angles=q0)
    traced = trace_path(chain, control="force", force_max=-3.0, steps=100)
    fold = next(e for e in traced.events if e.kind == "fold")
    case = LoadCase("roller", force=(-1.0, 0.0), point=unloaded_tip(chain))
    path = load_path(chain, case, load_max=3.0, steps=60)
    assert path.success, path.message
    assert path.critical_kind == "fold"
    assert path.critical_load_factor == pytest.approx(-fold.fx, rel=1e-9)
    kinds = [e.kind for e in path.events]
    assert kinds[:2] == ["fold", "jump"]
    jump = path.events[1]
    assert jump.target is not None and jump.target.stable
    # the chain lands just past the fold load, far from where it was
    assert jump.target.load_factor == pytest.approx(path.critical_load_factor, rel=1e-5)
    assert np.max(np.abs(jump.target.theta - jump.point.theta)) > 0.3
    assert all(p.stable for p in path.points if p is not jump.point)
    assert path.points[-1].load_factor == pytest.approx(3.0, abs=1e-14)


def test_scale_invariance() -> None:
    """``k -> 500 k`` and ``L -> 0.3 L`` (forces by ``k / L``): the same angles and load factors."""
    q0 = [0.0, 0.2, -0.4, 0.1, 0.3]
    unit = Chain.uniform(5, initial_angles=q0, tip="free")
    scaled = Chain.uniform(5, length=0.3, stiffness=500.0, initial_angles=q0, tip="free")
    force = np.array([-0.8, 0.3])
    a = load_path(unit, LoadCase("free", force=force, moment=0.2), load_max=2.0, steps=30)
    b = load_path(scaled, LoadCase("free", force=force * 500 / 0.3, moment=0.2 * 500), load_max=2.0, steps=30)
    assert len(a.points) == len(b.points)
    assert_allclose(a.load_factors, b.load_factors, rtol=1e-12, atol=1e-14)
    assert_allclose([p.theta for p in a.points], [p.theta for p in b.points], atol=1e-10)
    assert_allclose(b.points[-1].tip, 0.3 * a.points[-1].tip, atol=1e-10)
    assert [e.kind for e in a.events] == [e.kind for e in b.events]
    assert a.critical_load_factor == pytest.approx(b.critical_load_factor, rel=1e-9)


@pytest.mark.parametrize("stiffness", [[2.0, 2.0, 2.0, 2.0], [3.0, 1.0, 0.5, 2.0]])
def test_tip_moment_bends_each_joint_by_its_exact_angle(stiffness: list[float]) -> None:
    chain = Chain([1.0, 1.0, 1.0, 1.0], stiffness, tip="free")
    m = 1.1
    path = load_path(chain, LoadCase("free", moment=m), steps=25)
    assert path.success and not path.events
    assert path.critical_load_factor == np.inf and path.critical_kind is None
    for p in path.points:
        assert_allclose(p.joint_angles, p.load_factor * m / np.asarray(stiffness), atol=1e-12)
        assert p.stable
    assert path.points[-1].load_factor == 1.0
    data = json.loads(json.dumps(path.to_dict(), allow_nan=False))  # strict JSON: no inf
    assert data["critical_load_factor"] is None and data["critical_kind"] is None


def test_hanging_column_stays_straight_and_stable() -> None:
    n = 8
    chain = Chain.uniform(
        n, length=0.1, stiffness=5.0, tip="free", initial_angles=[-np.pi / 2] + [0.0] * (n - 1)
    )
    path = load_path(chain, LoadCase("free", gravity=(0.0, -9.81), link_mass=0.2, tip_mass=0.5), steps=10)
    assert path.success and not path.events
    end = path.points[-1]
    assert end.stable
    assert_allclose(end.tip, [0.0, -0.8], atol=1e-12)


def test_standing_column_buckles_at_the_linearised_critical_weight() -> None:
    """A column standing under its own weight: lam_c from ``K x = lam G x`` (dense, independent)."""
    n, g, link_mass, tip_mass = 8, 9.81, 0.3, 0.1
    chain = Chain.uniform(
        n,
        length=0.25,
        stiffness=2.0,
        base_stiffness=4.0,
        tip="free",
        initial_angles=[np.pi / 2] + [0.0] * (n - 1),
    )
    case = LoadCase("free", gravity=(0.0, -g), link_mass=link_mass, tip_mass=tip_mass)
    # the straight column: K_theta = D^T K D, G = diag(L_j * weight carried by link j)
    k = chain.joint_stiffness
    d_matrix = np.eye(n) - np.eye(n, k=-1)
    stiff = d_matrix.T @ np.diag(k) @ d_matrix
    carried = link_mass * (n - np.arange(n) - 0.5) + tip_mass
    lam_c = float(eigh(stiff, np.diag(chain.link_lengths * g * carried), eigvals_only=True)[0])
    path = load_path(chain, case, load_max=1.5 * lam_c, steps=30)
    assert path.success, path.message
    assert path.critical_kind == "bifurcation"
    assert path.critical_load_factor == pytest.approx(lam_c, rel=1e-8)
    assert path.points[-1].stable and abs(path.points[-1].tip[0]) > 0.05


@pytest.mark.parametrize(
    "case",
    [
        LoadCase("pinned", point=(3.2, 1.1), gravity=(0.0, -1.0), link_mass=1.0, moment=0.4),
        LoadCase("clamped", point=(3.3, 1.0), tip_angle=0.6, gravity=(0.0, -1.0), link_mass=1.0, moment=0.3),
        LoadCase("roller", point=(3.5, 1.2), roller_angle=0.7, force=(-0.5, -0.2)),
        LoadCase("free", force=(0.3, -0.6), gravity=(0.3, -1.0), joint_mass=0.5),
    ],
    ids=["pinned", "clamped", "roller-angle", "free-gravity"],
)
@pytest.mark.parametrize("axial", [None, 40.0], ids=["rigid", "axial"])
def test_every_tip_condition_reaches_a_checked_stable_state(case: LoadCase, axial: float | None) -> None:
    chain = Chain.uniform(4, stiffness=2.0, tip="free", initial_angles=0.2, axial_stiffness=axial)
    state = loaded_equilibrium(chain, case, steps=20)
    assert state.success, state.message
    assert state.stable and state.load_factor == 1.0
    pot = Potential(chain, case)
    assert pot.residual_norm(state.theta, state.reactions) < 1e-11
    assert_allclose(pot.constraints(state.theta, state.reactions), 0.0, atol=1e-11)
    # the same state from a path of other steps (the path is unique while it stays stable)
    other = loaded_equilibrium(chain, case, steps=7)
    assert_allclose(other.theta, state.theta, atol=1e-9)


def test_branches_and_json() -> None:
    chain = cantilever(4)
    path = load_path(
        chain, LoadCase("free", force=(-critical_force(chain), 0.0)), load_max=1.2, steps=10, branches=True
    )
    text = json.dumps(path.to_dict(), allow_nan=False)
    back = json.loads(text)
    assert back["critical_kind"] == "bifurcation"
    assert back["events"][0]["kind"] == "bifurcation"
    assert len(back["branches"]) == 1 and len(back["points"]) == len(path.points)
    assert isinstance(path, LoadPath) and "bifurcation" in repr(path)


def test_uncertain_when_the_path_cannot_reach_the_load() -> None:
    chain = cantilever(3)
    tiny = LoadPathOptions(first_step=1e-4, max_step=1e-4, min_step=1e-4, step_allowance=1)
    state = loaded_equilibrium(chain, LoadCase("free", force=(0.0, -1.0)), steps=5, options=tiny)
    assert state.status == Status.UNCERTAIN
    assert "stopped" in state.message


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [({"load_max": 0.0}, "load_max"), ({"load_max": float("nan")}, "load_max"), ({"steps": 0}, "steps")],
)
def test_bad_input_is_named(kwargs: dict[str, float], name: str) -> None:
    with pytest.raises(InputError) as info:
        load_path(cantilever(3), LoadCase("free", force=(-1.0, 0.0)), **kwargs)  # type: ignore[arg-type]
    assert info.value.argument == name


def test_no_load_is_refused() -> None:
    with pytest.raises(InputError) as info:
        load_path(cantilever(3), LoadCase("free"))
    assert info.value.argument == "case"


def test_tilted_roller_switches_onto_the_stable_side_of_a_transcritical_bifurcation() -> None:
    """A roller line tilted from the chain's axis makes the bifurcation asymmetric: one side
    loads up and is stable (taken), the other unloads and is unstable; tilting the other way
    mirrors everything."""
    chain = Chain.uniform(4, stiffness=1.0, base_stiffness=2.0, tip="roller")
    p_c = critical_force(chain)
    ends = []
    for alpha in (0.3, -0.3):
        case = LoadCase("roller", force=(-p_c, 0.0), point=unloaded_tip(chain), roller_angle=alpha)
        path = load_path(chain, case, load_max=1.4, steps=30, branches=True)
        assert path.success, path.message
        assert path.critical_kind == "bifurcation"
        assert abs(path.critical_load_factor - 1.0) < 1e-8  # the tilt does not move the critical load
        event = path.events[0]
        assert event.target is not None and event.target.stable
        assert event.target.load_factor > path.critical_load_factor
        (other,) = path.branches
        assert other[1].load_factor < path.critical_load_factor and not other[1].stable
        ends.append(path.points[-1])
        pot = Potential(chain, case.scaled(1.4))
        assert_allclose(pot.constraints(ends[-1].theta, ends[-1].reactions), 0.0, atol=1e-12)
    assert_allclose(ends[0].theta, -ends[1].theta, atol=1e-9)
    assert ends[0].stable and abs(ends[0].tip[1]) > 0.1


def test_fold_mode_is_the_null_vector_there() -> None:
    chain = Chain.uniform(5, stiffness=1.0, initial_angles=[0.0, 0.2, -0.4, 0.2, 0.1])
    case = LoadCase("roller", force=(-1.0, 0.0), point=unloaded_tip(chain))
    path = load_path(chain, case, load_max=3.0, steps=40)
    assert path.critical_kind == "fold" and path.critical_mode is not None
    fold = path.events[0]
    pot = Potential(chain, case.scaled(fold.load_factor))
    d, e = pot.hessian(fold.point.theta, fold.point.reactions)
    rows = pot.constraint_rows(fold.point.theta, fold.point.reactions)
    v = path.critical_mode
    hv = d * v
    hv[:-1] += e * v[1:]
    hv[1:] += e * v[:-1]
    # H v lies in the span of the constraint rows (reduced Hessian singular), and B v = 0
    reaction = np.linalg.lstsq(rows.T, hv, rcond=None)[0]
    assert np.linalg.norm(hv - rows.T @ reaction) < 1e-6 * np.max(np.abs(d))
    assert_allclose(rows @ v, 0.0, atol=1e-9)
    assert np.linalg.norm(v) == pytest.approx(1.0)
    assert fold.point.min_eigenvalue == pytest.approx(0.0, abs=1e-7)


def test_unreachable_held_point_is_named() -> None:
    with pytest.raises(InputError) as info:
        load_path(cantilever(3), LoadCase("pinned", point=(5.0, 0.0), moment=1.0))
    assert info.value.argument == "case.point"


@pytest.mark.parametrize("trial", range(12))
def test_critical_load_factor_of_straight_chains_matches_the_linearised_eigenproblem(trial: int) -> None:
    """Random straight chains under a tip force and gravity along their axis (tension and
    compression mixed), free, on a roller, and with axial springs pinned or clamped at the
    unloaded tip: the path's first bifurcation is ``critical_load_factor``'s (the loaded
    flexibility operator, an independent method)."""
    from stiffchain.critical.loads import critical_load_factor

    rng = np.random.default_rng(700 + trial)
    n = int(rng.integers(2, 7))
    axial = None if trial % 3 else float(rng.uniform(1e3, 1e4))
    chain = Chain(rng.uniform(0.5, 1.5, n), rng.uniform(0.5, 3.0, n), tip="free", axial_stiffness=axial)
    tips: tuple[TipSupport, ...] = ("free", "roller", "clamped", "pinned") if axial else ("free", "roller")
    case = LoadCase(
        tips[(trial // 3 if axial else trial) % len(tips)],
        force=(rng.uniform(-2.0, 0.5), 0.0),
        point=unloaded_tip(chain),
        gravity=(-1.0, 0.0),
        link_mass=rng.uniform(0.1, 1.0, n),
        tip_mass=rng.uniform(0.0, 1.0),
    )
    expected = critical_load_factor(chain, case).critical_load_factor
    path = load_path(chain, case, load_max=1.5 * expected, steps=20)
    assert path.success, path.message
    assert path.critical_kind == "bifurcation"
    assert path.critical_load_factor == pytest.approx(expected, rel=1e-9)
    assert path.points[-1].stable


def test_fold_with_axial_springs_under_a_roller_lands_and_tends_to_the_rigid_fold() -> None:
    q0 = [0.0, 0.3, -0.6, 0.3]
    rigid = Chain.uniform(4, stiffness=1.0, initial_angles=q0)
    case = LoadCase("roller", force=(-1.0, 0.0), point=unloaded_tip(rigid))
    lam_rigid = load_path(rigid, case, load_max=2.0, steps=30).critical_load_factor
    folds = []
    for axial in (1e7, 1e2):
        chain = Chain.uniform(4, stiffness=1.0, initial_angles=q0, axial_stiffness=axial)
        path = load_path(chain, case, load_max=2.0, steps=30)
        assert path.success, path.message
        assert [e.kind for e in path.events][:2] == ["fold", "jump"]
        target = path.events[1].target
        assert target is not None and target.stable
        pot = Potential(chain, case.scaled(target.load_factor))
        assert_allclose(pot.constraints(target.theta, target.reactions), 0.0, atol=1e-12)
        before = [p.load_factor for p in path.points[: path.points.index(path.events[0].point)]]
        assert max(before) <= path.critical_load_factor
        folds.append(path.critical_load_factor)
    assert folds[0] == pytest.approx(lam_rigid, rel=1e-5)  # compliance 1e-7: the rigid chain's fold
    assert abs(folds[1] - lam_rigid) > 1e-4 * lam_rigid  # compliance 1e-2 moves it


def test_subcritical_bifurcation_jumps() -> None:
    """Soft axial springs make the roller chain's pitchfork subcritical (the quartic term of the
    eliminated extensions, ``-P^2 theta^4 / 6a``, beats the links' ``P L theta^4 / 24`` once
    ``P / (a L) > 1/4``): both sides unload and are unstable, so the chain jumps."""
    from stiffchain.critical.loads import critical_load_factor

    chain = Chain([0.7, 0.7, 0.75], [2.8, 1.6, 1.8], tip="free", axial_stiffness=25.0)
    case = LoadCase("roller", force=(-1.0, 0.0), point=unloaded_tip(chain))
    expected = critical_load_factor(chain, case).critical_load_factor
    path = load_path(chain, case, load_max=8.0, steps=30, branches=True)
    assert path.success, path.message
    assert [e.kind for e in path.events] == ["bifurcation", "jump"]
    bifurcation, jump = path.events
    assert "subcritical" in bifurcation.detail and bifurcation.target is None
    assert path.critical_load_factor == pytest.approx(expected, rel=1e-9)
    assert jump.target is not None and jump.target.stable
    assert jump.target.load_factor == pytest.approx(expected, rel=1e-5)
    assert abs(jump.target.tip[1]) < 1e-12  # on the roller line, far from the straight state
    assert np.max(np.abs(jump.target.theta)) > 1.0
    sides = path.branches
    assert len(sides) == 2
    for side in sides:
        assert side[1].load_factor < expected and side[1].index >= 1
    assert_allclose(sides[0][1].theta, -sides[1][1].theta, atol=1e-9)
    assert path.points[-1].stable and path.points[-1].load_factor == pytest.approx(8.0, abs=1e-14)


def test_a_link_that_closes_stops_the_path() -> None:
    chain = Chain([0.5, 0.5], [2.0, 1.0], tip="free", axial_stiffness=5.0)
    path = load_path(chain, LoadCase("free", force=(-1.0, 0.0)), load_max=4.0, steps=20)
    assert path.status == Status.UNCERTAIN and "length vanishes" in path.message
    assert path.points[-1].load_factor < 2.5  # L a = 2.5: the links close before


def test_straight_chain_held_short_of_its_reach_starts_bent() -> None:
    chain = Chain.uniform(6, stiffness=2.0, tip="free")
    case = LoadCase("pinned", point=(5.7, 0.0), gravity=(0.0, -1.0), link_mass=0.5)
    path = load_path(chain, case, steps=15)
    assert path.success, path.message
    start = path.points[0]
    assert start.load_factor == 0.0 and start.stable
    assert_allclose(start.tip, [5.7, 0.0], atol=1e-12)
    assert np.max(np.abs(start.theta)) > 0.1  # bent to reach the point
    assert path.points[-1].stable


def si_chain() -> Chain:
    """A bent five-link chain in SI units (links of 5-15 cm, joints of 50-200 N m/rad)."""
    rng = np.random.default_rng(11)
    return Chain(
        link_lengths=rng.uniform(0.05, 0.15, 5),
        joint_stiffness=rng.uniform(50.0, 200.0, 5),
        initial_angles=rng.uniform(-0.2, 0.2, 5),
        tip="free",
    )


HUGE_LOADS = [
    pytest.param(*p, marks=pytest.mark.slow) if slow else p
    for p, slow in [
        (("unit", (0.0, -1.0), 1e12), False),
        (("unit", (0.0, -1.0), 1e47), False),
        (("si", (-1.0, -0.3), 1e12), False),
        (("si", (-1.0, -0.3), 1e47), False),
        *(
            ((w, d, m), True)
            for w in ("unit", "si")
            for d in ((0.0, -1.0), (-1.0, -0.3))
            for m in (1e2, 1e8, 1e20)
        ),
    ]
]


@pytest.mark.parametrize(("which", "direction", "load_max"), HUGE_LOADS)
def test_a_free_chain_aligning_with_a_huge_load_keeps_to_its_branch(
    load_max: float, direction: tuple[float, float], which: str
) -> None:
    # past lam ~ k / (F L) the chain's angles approach the load's direction like 1 / lam; in the
    # metric (lam counted in load_max) a step across that angle landed a short distance away on the
    # branch coming back from lam = -inf, and a negative critical load factor was reported
    chain = Chain.uniform(4, stiffness=1.0, tip="free") if which == "unit" else si_chain()
    force = 100.0 if which == "si" else 1.0
    case = LoadCase("free", force=(force * direction[0], force * direction[1]))
    path = load_path(chain, case, load_max=load_max, steps=60)
    lams = np.array([p.load_factor for p in path.points])
    assert np.all((lams >= 0.0) & (lams <= load_max))
    for e in path.events:
        assert 0.0 < e.load_factor <= load_max
    assert path.critical_load_factor == np.inf or 0.0 < path.critical_load_factor <= load_max
    assert path.events == [] and path.critical_kind is None  # a dead pull on a free chain: always stable
    if path.status != Status.SUCCESS:
        assert path.message  # UNCERTAIN says why (steps too short to round the corner at lam ~ 1e9)
        return
    assert np.all(np.diff(lams) >= 0.0) and lams[-1] == load_max
    assert all(p.success and p.stable for p in path.points)
    # the end against the core Newton from the chain laid along the load
    pot = Potential(chain, case.scaled(load_max))
    guess = np.full(chain.n, np.arctan2(direction[1], direction[0]))
    out = newton(KKTSystem(pot), guess, np.zeros(0), NewtonOptions(tol=1e-13))
    assert out.converged
    assert_allclose(path.points[-1].theta, out.theta, atol=1e-9)


@pytest.mark.parametrize(
    ("tip", "stiffness"), [("pinned", [1.0, 0.0, 1.0, 0.0]), ("clamped", [0.0, 0.0, 1.0, 0.0])]
)
def test_a_held_tip_with_passive_joints_takes_its_tip_force_undeformed(
    tip: str, stiffness: list[float]
) -> None:
    # the held tip carries a force applied at it: the chain keeps its unloaded shape, however many
    # of its joints are passive (the residual's joint stiffness was 0 / 0 there: the path stalled)
    q0 = np.array([0.2, 0.1, -0.1, 0.1])
    chain = Chain(np.ones(4), stiffness, q0, "roller", support=tip)
    theta0 = absolute_angles(q0)
    case = LoadCase(tip, force=(0.3, -0.1), tip_angle=float(theta0[-1]))  # type: ignore[arg-type]
    path = load_path(chain, case, load_max=1.0, steps=20)
    assert path.success, path.message
    end = path.points[-1]
    assert end.load_factor == 1.0 and end.stable
    assert_allclose(end.theta, theta0, atol=1e-12)
