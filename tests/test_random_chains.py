"""Random bent chains: the followed curve against an independent small-step reference.

The reference is written here from the model equations and shares no code with the
tracer: natural continuation in small equal steps of the shortening ``dx`` (secant
predictor, dense Newton on the KKT system in relative joint angles, the tip held at
``(x0 - dx, y0)``), stability from the eigenvalues of the Hessian of the Lagrangian on
the null space of the tip Jacobian.  All chains with the same number of links are
continued at once (stacked dense solves).  Where the reference path loses stability (a
fold or a bifurcation of the chain's own path) it stops being the chain's history, so a
chain is compared only up to there, and the curve must report that loss.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy.optimize import minimize

from stiffchain import Chain
from stiffchain.continuation import curve

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
FRACTIONS = np.array([0.02, 0.1, 0.3, 0.5])  # requested shortenings, in units of stroke(chain)
REF_STEPS = 300  # reference steps from dx = 0 to the last fraction (the targets lie on this grid)
MAX_DQ = 0.05  # largest joint-angle change (rad) of one reference step; above it the step is refined
MAX_DEIG = 0.02  # largest change of the smallest reduced eigenvalue (/ max k) in one step, likewise


@dataclass
class Reference:
    """The reference at the targets of one chain; ``lost`` is the first unstable step (or None)."""

    q: FloatArray  # (targets, n)
    force: FloatArray  # (targets, 2)
    stable_until: float  # dx (fraction of the length) up to which the path is stable
    min_eig: float  # smallest reduced eigenvalue (scaled by the stiffness) met on the stable part


def random_chains(count: int, seed: int) -> list[Chain]:
    """Bent roller chains: n = 3..6, length ratios up to 10, stiffness ratios up to 25,
    initial angles up to +-0.8 rad; one in five has a pinned base."""
    rng = np.random.default_rng(seed)
    out: list[Chain] = []
    while len(out) < count:
        n = int(rng.integers(3, 7))
        lengths = rng.uniform(0.1, 1.0, n) * 10.0 ** rng.uniform(-0.5, 0.5)
        lengths[rng.integers(n)] = 0.1 * 10.0 ** rng.uniform(-0.5, 0.5)  # spread up to 10
        lengths = lengths / lengths.max() * rng.uniform(0.5, 2.0)
        k = rng.uniform(0.2, 5.0, n)
        if rng.random() < 0.2:
            k[0] = 0.0
        amplitude = 0.8 if rng.random() < 0.5 else 0.1
        q0 = rng.uniform(-amplitude, amplitude, n)
        chain = Chain(lengths.tolist(), k.tolist(), initial_angles=q0.tolist())
        if _clear_of_inner_reach(chain):
            out.append(chain)
    return out


def _clear_of_inner_reach(chain: Chain) -> bool:
    """The tip's way to the last target stays clear of the hole in the reach (a long last link)."""
    lengths = chain.link_lengths
    inner = max(0.0, 2 * float(lengths.max()) - chain.total_length)
    theta = np.cumsum(chain.initial_angles)
    x0, y0 = float(np.dot(lengths, np.cos(theta))), float(np.dot(lengths, np.sin(theta)))
    x_end = x0 - FRACTIONS[-1] * stroke(chain)
    nearest = abs(y0) if x_end <= 0 <= x0 else min(np.hypot(x0, y0), np.hypot(x_end, y0))
    return bool(nearest > 1.1 * inner)


def stroke(chain: Chain) -> float:
    """The length unit of the targets: the total length, or the tip's travel to the far reach."""
    lengths, theta = chain.link_lengths, np.cumsum(chain.initial_angles)
    x0, y0 = float(np.dot(lengths, np.cos(theta))), float(np.dot(lengths, np.sin(theta)))
    return min(chain.total_length, x0 + float(np.sqrt(chain.total_length**2 - y0**2)))


def _kinematics(lengths: FloatArray, q: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Tip ``(m, 2)``, Jacobian ``(m, 2, n)`` in relative angles, ``theta`` for stacked chains."""
    theta = np.cumsum(q, axis=1)
    cx, sy = lengths * np.cos(theta), lengths * np.sin(theta)
    tip = np.stack([cx.sum(axis=1), sy.sum(axis=1)], axis=1)
    tail_x = np.cumsum(cx[:, ::-1], axis=1)[:, ::-1]
    tail_y = np.cumsum(sy[:, ::-1], axis=1)[:, ::-1]
    return tip, np.stack([-tail_y, tail_x], axis=1), theta


def _hessian(lengths: FloatArray, k: FloatArray, theta: FloatArray, force: FloatArray) -> FloatArray:
    w = lengths * (force[:, :1] * np.cos(theta) + force[:, 1:] * np.sin(theta))
    tail = np.cumsum(w[:, ::-1], axis=1)[:, ::-1]
    n = theta.shape[1]
    idx = np.arange(n)
    h = tail[:, np.maximum.outer(idx, idx)]
    h[:, idx, idx] += k
    return np.asarray(h)


def _reduced_min_eig(jac: FloatArray, h: FloatArray) -> FloatArray:
    _, _, vt = np.linalg.svd(jac)  # (m, n, n); rows 2.. span the null space of J
    z = np.swapaxes(vt[:, 2:, :], 1, 2)
    red = np.swapaxes(z, 1, 2) @ h @ z
    return np.asarray(np.linalg.eigvalsh(0.5 * (red + np.swapaxes(red, 1, 2)))[:, 0])


def _min_eig(lengths: FloatArray, k: FloatArray, q: FloatArray, force: FloatArray) -> FloatArray:
    """Smallest eigenvalue of the reduced Hessian, relative to the largest stiffness."""
    _, jac, theta = _kinematics(lengths, q)
    return np.asarray(_reduced_min_eig(jac, _hessian(lengths, k, theta, force)) / k.max(axis=1))


def _newton(
    lengths: FloatArray, k: FloatArray, q0: FloatArray, target: FloatArray, q: FloatArray, force: FloatArray
) -> tuple[FloatArray, FloatArray, BoolArray]:
    """Newton on ``K (q - q0) - J^T F = 0, p(q) = target`` to rounding; returns q, F, converged."""
    n = q.shape[1]
    done = np.zeros(q.shape[0], dtype=bool)
    for it in range(12):
        tip, jac, theta = _kinematics(lengths, q)
        torque = k * (q - q0)
        r = np.concatenate([torque - np.einsum("mij,mi->mj", jac, force), tip - target], axis=1)
        kkt = np.zeros((q.shape[0], n + 2, n + 2))
        kkt[:, :n, :n] = _hessian(lengths, k, theta, force)
        kkt[:, :n, n:] = -np.swapaxes(jac, 1, 2)
        kkt[:, n:, :n] = jac
        try:
            step = np.linalg.solve(kkt, -r[..., None])[..., 0]
        except np.linalg.LinAlgError:
            step = np.array([np.linalg.lstsq(a, -b, rcond=None)[0] for a, b in zip(kkt, r, strict=True)])
        step[~np.isfinite(step).all(axis=1)] = np.nan
        q, force = q + step[:, :n], force + step[:, n:]
        small = np.abs(step[:, :n]).max(axis=1) <= 1e-11 * (1 + np.abs(q).max(axis=1))  # then error ~ eps
        done = done | (small & (it > 0))
        if done.all():
            break
    return q, force, done


def reference(chains: list[Chain], steps: int = REF_STEPS) -> list[Reference]:
    """The reference of every chain (stacked by number of links)."""
    out: dict[int, Reference] = {}
    by_n: dict[int, list[int]] = {}
    for i, c in enumerate(chains):
        by_n.setdefault(c.n, []).append(i)
    for ids in by_n.values():
        for i, ref in zip(ids, _reference_group([chains[i] for i in ids], steps), strict=True):
            out[i] = ref
    return [out[i] for i in range(len(chains))]


def _reference_group(chains: list[Chain], steps: int) -> list[Reference]:
    lengths = np.array([c.link_lengths for c in chains])
    k = np.array([c.joint_stiffness for c in chains])
    q0 = np.array([c.initial_angles for c in chains])
    m = len(chains)
    total = np.array([stroke(c) for c in chains])
    tip0, _, _ = _kinematics(lengths, q0)
    q, force = q0.copy(), np.zeros((m, 2))
    q_prev, f_prev = q.copy(), force.copy()
    eig_prev = _min_eig(lengths, k, q, force)
    stable_until = np.full(m, FRACTIONS[-1])
    alive = np.ones(m, dtype=bool)
    min_eig = np.full(m, np.inf)
    at_q = np.full((m, FRACTIONS.size, q.shape[1]), np.nan)
    at_f = np.full((m, FRACTIONS.size, 2), np.nan)
    grid = np.concatenate(
        [
            [0.0],
            FRACTIONS[-1] * np.geomspace(1e-9, 1.0 / steps, 30)[:-1],
            np.linspace(0.0, FRACTIONS[-1], steps + 1)[1:],
        ]
    )
    marks = np.searchsorted(grid, FRACTIONS[-1] * np.rint(FRACTIONS / FRACTIONS[-1] * steps) / steps)
    for i in range(1, grid.size):
        ds = grid[i] - grid[i - 1]
        target = tip0 - np.outer(grid[i] * total, [1.0, 0.0])
        w = ds / (grid[i - 1] - grid[i - 2]) if i > 1 else 0.0
        guess_q, guess_f = q + w * (q - q_prev), force + w * (force - f_prev)
        q_new, f_new, ok = _newton(lengths, k, q0, target, guess_q, guess_f)
        ok &= np.isfinite(q_new).all(axis=1) & np.isfinite(f_new).all(axis=1)
        q_new[~ok], f_new[~ok] = q[~ok], force[~ok]
        eig = _min_eig(lengths, k, q_new, f_new)
        # a long step, a large correction of the secant predictor or a jump of the smallest
        # eigenvalue may have left the path (a sharp knee): refine the step for these chains
        bad = (
            ~ok
            | (np.abs(q_new - q).max(axis=1) > MAX_DQ)
            | (np.abs(q_new - guess_q).max(axis=1) > 0.2 * MAX_DQ)
            | (np.abs(eig - eig_prev) > MAX_DEIG)
        )
        for j in np.flatnonzero(bad & alive):
            q_new[j], f_new[j], ok[j], eig[j] = _fine_step(
                lengths[j], k[j], q0[j], tip0[j], total[j], grid[i - 1], ds, q[j], force[j], eig_prev[j]
            )
        for j in np.flatnonzero(alive & ok & (eig < 0)):  # Newton may have crossed to a near branch
            found = _stable_near(lengths[j], k[j], q0[j], target[j], q[j], force[j])
            if found is not None:
                q_new[j], f_new[j], eig[j] = found
        lost = alive & (~ok | (eig < 0))
        stable_until[lost] = grid[i - 1]
        alive &= ~lost
        min_eig = np.where(alive, np.minimum(min_eig, eig), min_eig)
        q_prev, f_prev, q, force, eig_prev = q, force, q_new, f_new, eig
        hit = np.flatnonzero(marks == i)
        if hit.size:
            at_q[alive, hit[0]] = q[alive]
            at_f[alive, hit[0]] = force[alive]
    return [Reference(at_q[j], at_f[j], float(stable_until[j]), float(min_eig[j])) for j in range(m)]


def _stable_near(
    lengths: FloatArray,
    k: FloatArray,
    q0: FloatArray,
    target: FloatArray,
    q: FloatArray,
    force: FloatArray,
    parts: int = 64,
) -> tuple[FloatArray, FloatArray, float] | None:
    """The stable state reached from the stable state ``q`` by constrained energy descent
    (SLSQP, polished by Newton) as the tip moves to ``target`` in ``parts`` substeps; None
    unless every substep ends stable and near the one before.

    Near an imperfect bifurcation an unstable branch passes close to the stable one and a
    Newton step can land on it; descent in short steps cannot end on a saddle."""
    start = _kinematics(lengths[None], q[None])[0][0]
    eig = np.nan
    for m in range(1, parts + 1):
        goal = start + (target - start) * m / parts

        def gap(x: FloatArray, goal: FloatArray = goal) -> FloatArray:
            return np.asarray(_kinematics(lengths[None], x[None])[0][0] - goal)

        res = minimize(
            lambda x: 0.5 * float(np.sum(k * (x - q0) ** 2)),
            q,
            jac=lambda x: k * (x - q0),
            constraints=[{"type": "eq", "fun": gap}],
            method="SLSQP",
            options={"ftol": 1e-15, "maxiter": 500},
        )
        qn, fn, ok = _newton(lengths[None], k[None], q0[None], goal[None], res.x[None], force[None])
        if not ok[0] or not np.isfinite(qn).all() or np.abs(qn[0] - q).max() > MAX_DQ:
            return None
        eig = float(_min_eig(lengths[None], k[None], qn, fn)[0])
        if eig <= 0:
            return None
        q, force = qn[0], fn[0]
    return q, force, eig


def _fine_step(
    lengths: FloatArray,
    k: FloatArray,
    q0: FloatArray,
    tip0: FloatArray,
    unit: float,
    start: float,
    ds: float,
    q: FloatArray,
    force: FloatArray,
    eig: float,
) -> tuple[FloatArray, FloatArray, bool, float]:
    """One reference step of one chain in adaptive substeps (a sharp knee): halved until the
    change, the correction of the secant predictor and the change of the smallest eigenvalue
    are small, down to 1e-12 of the step."""
    args = (lengths[None], k[None], q0[None])
    done, h = 0.0, ds / 16
    q_prev, f_prev, h_prev = q[None], force[None], 0.0
    qq, ff = q[None], force[None]
    while done < ds * (1 - 1e-12):
        h = min(h, ds - done)
        w = h / h_prev if h_prev else 0.0
        guess_q, guess_f = qq + w * (qq - q_prev), ff + w * (ff - f_prev)
        target = (tip0 - np.array([(start + done + h) * unit, 0.0]))[None]
        q_new, f_new, conv = _newton(*args, target, guess_q, guess_f)
        good = bool(
            conv[0]
            and np.isfinite(q_new).all()
            and np.abs(q_new - qq).max() <= MAX_DQ
            and np.abs(q_new - guess_q).max() <= 0.2 * MAX_DQ
        )
        eig_new = float(_min_eig(*args[:2], q_new, f_new)[0]) if good else np.nan
        if good and abs(eig_new - eig) <= 0.25 * MAX_DEIG:
            q_prev, f_prev, qq, ff, h_prev, eig = qq, ff, q_new, f_new, h, eig_new
            done += h
            h *= 2
        else:
            h *= 0.5
            if h < 1e-12 * ds:
                return q, force, False, eig
    return qq[0], ff[0], True, eig


def compare(chains: list[Chain], steps: int | None = None) -> dict[str, float]:
    """Follow every chain with :func:`curve` and check it against the reference."""
    refs = reference(chains)
    worst_f = worst_q = 0.0
    compared = truncated = 0
    problems: list[str] = []
    for idx, (chain, ref) in enumerate(zip(chains, refs, strict=True)):
        unit = stroke(chain)
        branch = curve(chain, FRACTIONS * unit, steps=steps)
        got = {round(p.dx / unit, 9): p for p in branch.points}
        stable = FRACTIONS <= ref.stable_until + 1e-12
        if not stable.all():
            truncated += 1
            if not any(e.kind in ("fold", "bifurcation", "stability_change") for e in branch.events):
                problems.append(
                    f"chain {idx}: the reference loses stability at dx/l={ref.stable_until:.4g}, "
                    f"the curve reports no event ({branch.message})"
                )
        elif branch.status != 0 or any(e.kind in ("bifurcation", "jump", "fold") for e in branch.events):
            problems.append(
                f"chain {idx}: stable reference, but status {branch.status} ({branch.message}), "
                f"events {[e.kind for e in branch.events]}"
            )
        for j in np.flatnonzero(stable):
            p = got.get(round(float(FRACTIONS[j]), 9))
            if p is None:
                problems.append(f"chain {idx}: no point at dx/l={FRACTIONS[j]} ({branch.message})")
                continue
            compared += 1
            scale = max(
                float(np.abs(ref.force[j]).max()), float(chain.joint_stiffness.max()) / chain.total_length
            )
            ef = float(np.abs(p.force - ref.force[j]).max()) / scale
            eq = float(np.abs(p.joint_angles - ref.q[j]).max())
            worst_f, worst_q = max(worst_f, ef), max(worst_q, eq)
            if ef > 1e-8 or eq > 1e-8 or not p.stable:
                problems.append(
                    f"chain {idx} at dx/l={FRACTIONS[j]}: force error {ef:.3g}, "
                    f"angle error {eq:.3g}, index {p.index}"
                )
    assert not problems, "\n".join(problems[:20]) + f"\n({len(problems)} problems)"
    return {
        "chains": len(chains),
        "points": compared,
        "truncated": truncated,
        "force": worst_f,
        "angle": worst_q,
    }


# numerical-verification.md: F1 (wrong start), F2 (knee jump), F2b (mirror buckle), F2c (false snap)
FINDINGS = {
    "F1": ([1.0514, 1.1397, 1.581], [4.568, 1.9333, 4.7823], [-0.7496, 0.0856, -0.0268]),
    "F2": (
        [1.0593779220229178, 0.7605691007150222, 1.9720139908814263, 1.9846893887442054],
        [1.5764884664466512, 2.5911177165764006, 3.0949947006248935, 1.515090918130264],
        [0.15602987927601147, 0.05849148445325009, 0.12773422107839183, -0.09553559078015536],
    ),
    "F2b": (
        [1.3873699921359908, 1.9589790348892668, 0.7968160131112606, 1.6932327704233079],
        [0.0, 3.8285471518386616, 2.0984351533807026, 4.252487818343782],
        [0.017427974807719446, -0.04801251636427948, 0.03815734742384572, -0.014523485911596315],
    ),
    "F2c": (
        [0.5971388482965292, 0.6497551540465281, 1.5040607007961524, 0.7969673535042074],
        [3.835806693401434, 1.1813432279318599, 4.303868743301001, 0.23623515625347322],
        [0.02414340967107667, 0.0003425333555024529, 0.025801347649755113, -0.04824899289635004],
    ),
}


@pytest.mark.parametrize("steps", [None, 8])
def test_the_reported_chains_follow_their_own_path(steps: int | None) -> None:
    chains = [Chain(lengths, k, initial_angles=q0) for lengths, k, q0 in FINDINGS.values()]
    stats = compare(chains, steps=steps)
    assert stats["points"] == 4 * len(chains)


@pytest.mark.parametrize("count", [30, pytest.param(250, marks=pytest.mark.slow)])
def test_random_bent_chains_follow_their_own_path(count: int) -> None:
    """``count`` chains, 4 points each, few steps (long predictor steps are the hard case); the
    default run takes the first 30 of the slow run's 250, and at least 95 % of the points of
    either must be compared (950 of 250 x 4)."""
    stats = compare(random_chains(count, seed=20261215), steps=8)
    assert stats["points"] > 0.95 * FRACTIONS.size * count


CAMPAIGN_CHAINS, CAMPAIGN_CHUNKS = 1200, 10  # in chunks, so the slow run's workers share it


@pytest.mark.slow
@pytest.mark.parametrize("chunk", range(CAMPAIGN_CHUNKS))
def test_random_bent_chains_follow_their_own_path_campaign(chunk: int) -> None:
    size = CAMPAIGN_CHAINS // CAMPAIGN_CHUNKS
    chains = random_chains(CAMPAIGN_CHAINS, seed=7)[chunk * size : (chunk + 1) * size]
    stats = compare(chains, steps=None)
    assert stats["points"] > 0.95 * FRACTIONS.size * size  # 95 % of the points of every part


def test_corrector_converges_to_rounding_with_soft_and_stiff_joints() -> None:
    """Stiffness ratios up to 1e8: each point of the curve is an equilibrium to rounding (the
    independent Newton from it moves the angles by ~eps), and the reported residual says so.
    The corrector's test used to scale every joint's torque imbalance by the stiffest joint."""
    rng = np.random.default_rng(5)
    worst = 0.0
    for _ in range(12):
        n = int(rng.integers(3, 7))
        lengths, k, q0 = rng.uniform(0.3, 1.5, n), 10.0 ** rng.uniform(-4, 4, n), rng.uniform(-0.5, 0.5, n)
        chain = Chain(lengths.tolist(), k.tolist(), initial_angles=q0.tolist())
        branch = curve(chain, [0.05 * stroke(chain), 0.2 * stroke(chain)])
        assert branch.status == 0, branch.message
        for p in branch.points:
            q, _, ok = _newton(
                lengths[None],
                k[None],
                q0[None],
                p.tip[None],
                p.joint_angles[None].copy(),
                p.force[None].copy(),
            )
            assert ok[0]
            worst = max(worst, float(np.abs(q[0] - p.joint_angles).max()))
            assert p.residual <= 1e-13
    assert worst <= 2e-14
