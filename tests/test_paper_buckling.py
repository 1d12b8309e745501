"""The paper's buckling results: eq. 2, eq. 16 and 20, Tables 2 and 3."""

from __future__ import annotations

from typing import Literal

import numpy as np
import pytest
from numpy.testing import assert_allclose

from stiffchain import Chain, buckling, load_model
from stiffchain.critical.modes import paper_matrices

Method = Literal["structured", "dense"]
METHODS: list[Method] = ["structured", "dense"]


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(("k", "length"), [(1.0, 1.0), (3.0, 0.5), (0.2, 2.0)])
def test_two_link_critical_force_eq2(method: Method, k: float, length: float) -> None:
    chain = Chain([length, length], [0.0, k])
    result = buckling(chain, method=method)
    assert_allclose(result.critical_force, 2 * k / length, rtol=1e-13)
    assert result.modes[0].stable


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(("k", "length"), [(1.0, 1.0), (2.5, 0.7)])
def test_three_link_u_and_z_forces_eq16_eq20(method: Method, k: float, length: float) -> None:
    result = buckling(Chain([length] * 3, [0.0, k, k]), method=method)
    u, z = result.modes
    assert_allclose([u.load, z.load], [k / length, 3 * k / length], rtol=1e-13)
    assert (u.shape, z.shape) == ("U", "Z")
    # the paper's configurations (phi, -phi, -phi) and (phi, -3 phi, 3 phi)
    assert_allclose(u.joint_angles / u.joint_angles[0], [1, -1, -1], atol=1e-12)
    assert_allclose(z.joint_angles / z.joint_angles[0], [1, -3, 3], atol=1e-12)
    assert u.stable and not z.stable


TABLE_3 = [  # force, shape, energy factor as printed; the Z force is printed as 3.5199
    (0.9240, "U", 0.9240),
    (2.3057, "ZU", 2.3057),
    (3.5203, "Z", 3.5203),
]


@pytest.mark.parametrize("method", METHODS)
def test_four_link_table_3(method: Method) -> None:
    result = buckling(load_model("paper-four-link").chain, method=method)
    for mode, (force, shape, factor) in zip(result.modes, TABLE_3, strict=True):
        assert_allclose(mode.load, force, atol=5e-5)
        assert_allclose(mode.energy_factor, factor, atol=5e-5)
        assert mode.shape == shape
    # the printed 3.5199 is off by 4e-4: a misprint, the energy factor is right
    assert abs(result.modes[2].load - 3.5199) > 3e-4
    assert [m.index for m in result.modes] == [0, 1, 2]
    # Table 3 names the shapes by joint-angle signs (case 2, q1 > 0): U +---, ZU +--+, Z +-+-
    assert [m.sign_pattern for m in result.modes] == ["+---", "+--+", "+-+-"]


def test_four_link_table_2_eigenvectors() -> None:
    """Table 2 lists eigenvectors of B^-1 A as (q1..q4, Fy); compare up to scale."""
    table = {
        -1.0822: [0.5185, -0.0902, -0.6156, -0.5721, -0.1296],
        -0.4337: [0.3863, -0.6009, -0.2026, 0.6628, -0.0966],
        -0.2841: [0.2062, -0.5713, 0.6623, -0.4356, -0.0516],
    }
    a, b = paper_matrices(load_model("paper-four-link").chain)
    values, vectors = np.linalg.eig(np.linalg.solve(b, a))
    for lam, expected in table.items():
        i = int(np.argmin(np.abs(values.real - lam)))
        assert_allclose(values[i].real, lam, atol=5e-5)
        v = vectors[:, i].real
        v = v / np.linalg.norm(v) * np.sign(v @ expected)
        assert_allclose(v, expected, atol=2e-4)


@pytest.mark.parametrize(
    ("chain", "slope"),
    [
        # 2 links: F = 2kq / (L sin q), shortening 2L(1 - cos q)  ->  dF/d(dx) = k / (3 L^2)
        (Chain([1.5, 1.5], [0.0, 2.0]), 2.0 / (3 * 1.5**2)),
        # 3 links, U branch: F = k phi / (L sin phi), shortening 2L(1 - cos phi) -> k / (6 L^2)
        (Chain([0.5] * 3, [0.0, 3.0, 3.0]), 3.0 / (6 * 0.5**2)),
    ],
)
def test_postbuckling_slope_of_exact_branches(chain: Chain, slope: float) -> None:
    mode = buckling(chain).modes[0]
    assert_allclose(mode.postbuckling_slope, slope, rtol=1e-12)
    assert mode.stable


def test_postbuckling_slope_tends_to_elastica() -> None:
    """Euler's elastica, pinned-pinned: P / P_E = 1 + delta / (2 l) + ..., so dP/d(delta) -> pi^2 / 2."""
    errors = []
    for n in (50, 100, 200):
        a = 1.0 / n
        mode = buckling(Chain.uniform(n, length=a, stiffness=1 / a, base_stiffness=0.0), modes=1).modes[0]
        errors.append(abs(mode.postbuckling_slope - np.pi**2 / 2))
    assert errors[-1] < 1e-3
    assert_allclose(np.log2(errors[0] / errors[1]), 2.0, atol=0.1)
