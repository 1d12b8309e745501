"""Sobol indices per parameter group (studies.sobol) against closed forms; no-effect groups give 0."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from numpy.testing import assert_allclose

from stiffchain.errors import InputError
from stiffchain.model.chain import Chain
from stiffchain.model.kinematics import unloaded_tip
from stiffchain.studies.sobol import sobol_indices

pytest.importorskip("SALib")


def product_indices(tk: float, tl: float) -> dict[str, float]:
    """Sobol indices of ``Y = A B``, ``A = 1 + tk U1``, ``B = 1 / (1 + tl U2)``, ``U`` uniform on [-1, 1].

    ``Var E[Y|A] = Var(A) E[B]^2`` and ``Var E[Y|B] = Var(B) E[A]^2`` with ``E[B] = atanh(tl) / tl``,
    ``E[B^2] = 1 / (1 - tl^2)``, ``E[A] = 1``, ``Var A = tk^2 / 3``.
    """
    var_a, mean_b = tk**2 / 3, np.arctanh(tl) / tl
    var_b = 1 / (1 - tl**2) - mean_b**2
    var_y = (1 + var_a) / (1 - tl**2) - mean_b**2
    return {
        "S_k": var_a * mean_b**2 / var_y,
        "ST_k": 1 - var_b / var_y,
        "S_L": var_b / var_y,
        "ST_L": 1 - var_a * mean_b**2 / var_y,
    }


@pytest.mark.parametrize(("tk", "tl"), [(0.1, 0.1), (0.3, 0.05)])
def test_one_link_product_against_closed_form(tk: float, tl: float) -> None:
    # one link under a free tip: P = k / L exactly, a product of independent factors
    exact = product_indices(tk, tl)
    result = sobol_indices(
        Chain([2.0], [3.0], tip="free"),
        stiffness_tolerance=tk,
        length_tolerance=tl,
        distribution="uniform",
        samples=2048,
        rng=1,
    )
    assert result.success, result.message
    assert result.groups == ("link_lengths", "joint_stiffness")
    assert_allclose(result.nominal, 1.5, rtol=1e-12)
    got = {
        "S_L": result.first_order[0],
        "S_k": result.first_order[1],
        "ST_L": result.total[0],
        "ST_k": result.total[1],
    }
    conf = {
        "S_L": result.first_order_conf[0],
        "S_k": result.first_order_conf[1],
        "ST_L": result.total_conf[0],
        "ST_k": result.total_conf[1],
    }
    for key, value in exact.items():
        assert abs(got[key] - value) <= max(2 * conf[key], 0.02), (key, got[key], value, conf[key])
        assert 0 < conf[key] < 0.1


def additive(chain: Chain) -> float:
    """``sum k + 2 sum L``: additive, so S = ST = each group's share of the variance."""
    return float(chain.joint_stiffness.sum() + 2.0 * chain.link_lengths.sum())


def stiffness_only(chain: Chain) -> float:
    return float(np.sum(chain.joint_stiffness**2))


def tip_height(chain: Chain) -> float:
    """The unloaded tip's height of a bent chain: lengths and angles matter, stiffness not at all."""
    return float(unloaded_tip(chain)[1])


def test_additive_toy_and_a_group_without_effect() -> None:
    k, lengths = np.array([1.0, 2.0, 3.0]), np.array([1.0, 0.5, 1.5])
    chain = Chain(lengths, k, tip="free")
    sk, sl = 0.1, 0.05
    var_k, var_l = np.sum((sk * k) ** 2), 4 * np.sum((sl * lengths) ** 2)
    result = sobol_indices(
        chain, stiffness_tolerance=sk, length_tolerance=sl, quantity=additive, samples=1024
    )
    share = np.array([var_l, var_k]) / (var_k + var_l)
    assert result.quantity == "additive"
    assert_allclose(result.first_order, share, atol=0.03)
    assert_allclose(result.total, share, atol=0.03)
    only = sobol_indices(
        chain, stiffness_tolerance=sk, length_tolerance=sl, quantity=stiffness_only, samples=256
    )
    assert abs(only.first_order[0]) <= 1e-12 and abs(only.total[0]) <= 1e-12  # lengths: exactly no effect
    assert_allclose(only.total[1], 1.0, atol=0.05)


def test_bent_chain_angles_group_and_stiffness_without_effect() -> None:
    chain = Chain.uniform(3, initial_angles=0.3, tip="free")
    result = sobol_indices(
        chain,
        stiffness_tolerance=0.1,
        length_tolerance=0.02,
        angle_tolerance=0.05,
        quantity=tip_height,
        samples=256,
    )
    assert result.groups == ("link_lengths", "joint_stiffness", "initial_angles")
    assert abs(result.first_order[1]) <= 1e-12 and abs(result.total[1]) <= 1e-12
    assert result.total[2] > 0.5  # the angles carry most of the spread of the height
    assert_allclose(result.nominal, tip_height(chain), rtol=1e-14)


def test_load_group_load_factor_scale_invariance_and_executor() -> None:
    chain = Chain([1.0, 0.8, 1.2, 1.0], [1.0, 2.0, 1.5, 1.0])
    kwargs = {"stiffness_tolerance": 0.05, "length_tolerance": 0.03, "load_tolerance": 0.1, "samples": 512}
    result = sobol_indices(chain, load=0.5, **kwargs)  # type: ignore[arg-type]
    assert result.quantity == "load_factor"
    assert result.groups == ("link_lengths", "joint_stiffness", "load")
    assert result.total[2] > result.total[1] > result.total[0]  # a 10 % load spread dominates
    c_len, c_k = 0.01, 300.0
    scaled = Chain(chain.link_lengths * c_len, chain.joint_stiffness * c_k)
    again = sobol_indices(scaled, load=0.5 * c_k / c_len, **kwargs)  # type: ignore[arg-type]
    assert_allclose(again.first_order, result.first_order, rtol=1e-8, atol=1e-10)
    assert_allclose(again.total, result.total, rtol=1e-8, atol=1e-10)
    assert_allclose(again.nominal, result.nominal, rtol=1e-10)
    with ThreadPoolExecutor(2) as pool:
        parallel = sobol_indices(chain, load=0.5, executor=pool, **kwargs)  # type: ignore[arg-type]
    assert np.array_equal(parallel.first_order, result.first_order)
    assert np.array_equal(parallel.total_conf, result.total_conf)


@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"stiffness_tolerance": -0.1}, "stiffness_tolerance"),
        ({"stiffness_tolerance": float("inf")}, "stiffness_tolerance"),
        ({"stiffness_tolerance": 0.2}, "stiffness_tolerance"),  # normal: 5 sd reach zero
        ({"length_tolerance": 1.0, "distribution": "uniform"}, "length_tolerance"),
        ({"angle_tolerance": 0.1, "stiffness_tolerance": 0.1}, "angle_tolerance"),
        ({"load_tolerance": 0.1, "stiffness_tolerance": 0.1}, "load_tolerance"),
        ({"stiffness_tolerance": 0.1, "load": -1.0}, "load"),
        ({}, "stiffness_tolerance"),
        ({"stiffness_tolerance": 0.1, "samples": 0}, "samples"),
        ({"stiffness_tolerance": 0.1, "distribution": "beta"}, "distribution"),
        ({"stiffness_tolerance": 0.1, "quantity": "peak"}, "quantity"),
    ],
)
def test_bad_input_is_named(kwargs: dict[str, object], argument: str) -> None:
    with pytest.raises(InputError) as err:
        sobol_indices(Chain.uniform(3), **kwargs)  # type: ignore[arg-type]
    assert err.value.argument == argument
