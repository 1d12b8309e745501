"""critical_load_factor with a pinned or clamped tip: rigid links refused, axial springs exact.

A rigid chain held at both ends is statically indeterminate along its axis; with axial springs
the held tip's support takes a tip force applied there, so ``compression`` (the real link force)
is checked against the core potential's extensions, and a tip force alone never buckles the
chain, at unit and SI scale.  The stiff-spring limit depends on the springs' ratios (why rigid
links are refused): shown against a dense eigensolve of the limit.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.linalg
from numpy.typing import NDArray

from stiffchain.critical import critical_load_factor
from stiffchain.critical.loads import axial_compression
from stiffchain.errors import InputError
from stiffchain.mechanics.loading import LoadCase, Potential
from stiffchain.model.chain import Chain

FloatArray = NDArray[np.float64]
HELD = ("pinned", "clamped")


def random_chain(rng: np.random.Generator, n: int, scale: float, axial: bool) -> Chain:
    """Lengths about ``scale``, joint stiffness about 1 / scale (SI-like when scale is small)."""
    lengths = scale * rng.uniform(0.3, 2.0, n)
    k = rng.uniform(0.2, 3.0, n) / scale
    a = rng.uniform(1e2, 1e3, n) / scale**3 if axial else None
    return Chain(lengths, k, axial_stiffness=a)


def random_loads(rng: np.random.Generator, chain: Chain, tip: str, scale: float) -> LoadCase:
    n = chain.n
    return LoadCase(
        tip,  # type: ignore[arg-type]
        force=(-rng.uniform(0.1, 1.0) / scale**2, 0.0),
        gravity=(-rng.uniform(0.5, 2.0), 0.0),
        link_mass=rng.uniform(0.1, 1.0, n) / scale**2,
        tip_mass=rng.uniform(0.0, 0.5) / scale**2,
        point=(chain.total_length * (1 - rng.uniform(0.0, 1e-4)), 0.0),
    )


def dense_smallest(k: FloatArray, compression: FloatArray, lengths: FloatArray, tip: str) -> float:
    """Smallest positive ``lam`` of ``K_theta x = lam G x`` on the held tip's lateral rows (dense)."""
    n = k.size
    d = np.eye(n) - np.eye(n, k=-1)
    rows = [lengths] + ([np.eye(n)[-1]] if tip == "clamped" else [])
    z = scipy.linalg.null_space(np.array(rows))
    mu = scipy.linalg.eigh(
        z.T @ np.diag(compression * lengths) @ z, z.T @ d.T @ np.diag(k) @ d @ z, eigvals_only=True
    )
    return float(1.0 / mu.max())


@pytest.mark.parametrize("tip", HELD)
def test_rigid_links_held_at_both_ends_are_refused_by_name(tip: str) -> None:
    rng = np.random.default_rng(1)
    for scale in (1.0, 1e-3):
        chain = random_chain(rng, 6, scale, axial=False)
        for case in (
            random_loads(rng, chain, tip, scale),
            LoadCase(tip, force=(-1.0, 0.0), point=(chain.total_length, 0.0)),  # type: ignore[arg-type]
        ):
            with pytest.raises(InputError) as info:
                critical_load_factor(chain, case)
            assert info.value.argument == "axial_stiffness"
            assert "statically indeterminate" in info.value.why


@pytest.mark.parametrize("tip", HELD)
@pytest.mark.parametrize("scale", [1.0, 1e-3, 1e2])
def test_compression_is_the_link_force_of_the_core_potential(tip: str, scale: float) -> None:
    """``compression`` = ``-a_j s_j`` of the core potential's straight state at ``lam = 1``, the
    multiplier found from its constraint alone; and the load factor is critical there (dense)."""
    rng = np.random.default_rng(int(scale * 1000) + len(tip))
    for _ in range(6):
        n = int(rng.integers(3, 10))
        chain = random_chain(rng, n, scale, axial=True)
        case = random_loads(rng, chain, tip, scale)
        result = critical_load_factor(chain, case)
        potential = Potential(chain, case)
        theta = np.zeros(n)
        zero = np.zeros(case.constraint_count)
        probe = np.abs(axial_compression(chain, case)).max() * np.eye(case.constraint_count)[0]
        c0, c1 = potential.constraints(theta, zero)[0], potential.constraints(theta, probe)[0]
        nu = -c0 / (c1 - c0) * probe  # the x row is linear in the reaction on the straight chain
        link_force = -chain.axial_stiffness * potential.extensions(theta, nu)
        atol = 1e-12 * abs(link_force).max()
        np.testing.assert_allclose(result.compression, link_force, rtol=1e-9, atol=atol)
        assert result.success, result.message
        # at lam_cr the state (its own compression and lengths) is critical: independent dense solve
        lam = result.critical_load_factor
        f = 1.0 / chain.axial_stiffness
        dead = lam * axial_compression(chain, case)
        c = dead + (chain.total_length - case.held_point(chain)[0] - dead @ f) / f.sum()
        assert abs(dense_smallest(chain.joint_stiffness, c, chain.link_lengths - c * f, tip) - 1) < 1e-9


@pytest.mark.parametrize("tip", HELD)
@pytest.mark.parametrize("scale", [1.0, 0.1, 1e-3, 1e3])
def test_a_tip_force_at_a_held_tip_compresses_no_link(tip: str, scale: float) -> None:
    """Held at the unloaded tip, the support takes a tip force: ``inf``, status 0, compression 0 at
    every scale (it was status 1, "no positive eigenvalue", at some scales)."""
    rng = np.random.default_rng(3)
    for _ in range(10):
        n = int(rng.integers(3, 15))
        chain = random_chain(rng, n, scale, axial=True)
        case = LoadCase(tip, force=(-rng.uniform(0.01, 10) / scale**2, 0.0))  # type: ignore[arg-type]
        result = critical_load_factor(chain, case)
        assert result.success and result.critical_load_factor == np.inf, result
        assert np.all(result.compression == 0.0)


def test_stiff_spring_limit_depends_on_the_springs_ratios() -> None:
    """Why rigid links are refused: as ``a -> inf`` the load factor tends to the rigid eigenproblem
    under ``N - <N>_w`` (the mean weighted by the flexibilities ``w_j``), which differs between two
    ratios of the same stiff springs."""
    chain = Chain.uniform(10, length=0.1, stiffness=10.0, base_stiffness=20.0)
    case = LoadCase("pinned", gravity=(-1.0, 0.0), link_mass=0.1)
    dead = axial_compression(chain, case)
    limits = []
    for ratio in (np.ones(10), np.linspace(1.0, 4.0, 10)):
        w = 1.0 / ratio
        limit = dense_smallest(chain.joint_stiffness, dead - dead @ w / w.sum(), chain.link_lengths, "pinned")
        springs = Chain(chain.link_lengths, chain.joint_stiffness, axial_stiffness=1e10 * ratio)
        found = critical_load_factor(springs, case).critical_load_factor
        assert abs(found / limit - 1) < 1e-6
        limits.append(limit)
    assert abs(limits[0] - 321.53) < 0.01  # the figure (equal springs)
    assert abs(limits[1] / limits[0] - 1) > 1e-2


def cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    from stiffchain.cli import main

    code = main(["critical", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_rigid_held_tip_is_one_line_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ("--links", "10", "--length", "0.1", "--stiffness", "10", "--base-stiffness", "20")
    loads = ("--gravity", "-1", "0", "--link-mass", "0.1")
    for tip in HELD:
        code, out, err = cli(capsys, *argv, *loads, "--tip", tip)
        assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
        assert "--axial-stiffness" in err and "statically indeterminate" in err


@pytest.mark.parametrize(
    ("length", "force", "axial"), [("1", "-0.1", "1e4"), ("0.1", "-1", "1e6"), ("0.001", "-1e4", "1e12")]
)
def test_cli_tip_force_at_a_pinned_tip_is_inf_at_every_scale(
    capsys: pytest.CaptureFixture[str], length: str, force: str, axial: str
) -> None:
    argv = ("--links", "10", "--length", length, "--stiffness", "10", "--base-stiffness", "20")
    code, out, err = cli(
        capsys, *argv, "--tip", "pinned", "--force", force, "0", "--axial-stiffness", axial, "--json"
    )
    data = json.loads(out)
    assert code == 0 and err == "" and data["status"] == 0
    assert data["critical_load_factor"] is None and "no link is compressed" in data["message"] + str(data)
    assert data["load_factor"]["compression"] == [0.0] * 10
