"""Every example runs and computes its reference number, checked by an independent method."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
from numpy.testing import assert_allclose

import stiffchain as sc
from stiffchain.continuation import curve
from stiffchain.model.kinematics import tip_jacobian
from stiffchain.search import global_path
from stiffchain.search.reference import hessian, null_space

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _load(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def test_every_example_is_tested() -> None:
    tested = {"buckling_custom_chain", "curve_with_events", "energy_map_four_link"}
    assert {p.stem for p in EXAMPLES.glob("*.py")} == tested


def test_buckling_custom_chain() -> None:
    value = _load("buckling_custom_chain").main()
    assert_allclose(value, 3.6817845294174147, rtol=1e-10)
    # independently: the smallest P with det(K - P G) = 0 on the roller's constraint, by bisection
    # on the inertia of the dense linearised problem (eq. 29-30)
    chain = _load("buckling_custom_chain").build_chain()
    q = np.zeros(chain.n)
    assert _dense_roller_index(chain, q, -(value * (1 - 1e-6))) == 0
    assert _dense_roller_index(chain, q, -(value * (1 + 1e-6))) == 1


def _dense_roller_index(chain: sc.Chain, q: np.ndarray, fx: float) -> int:
    """Negative eigenvalues of the reference (dense, relative-angle) Hessian on the roller's constraint."""
    basis = null_space(tip_jacobian(chain.link_lengths, q)[1:])
    values = np.linalg.eigvalsh(basis.T @ hessian(chain, q, np.array([fx, 0.0])) @ basis)
    return int(np.sum(values < 0.0))


def test_curve_with_events() -> None:
    value = _load("curve_with_events").main()
    assert_allclose(value, 1.0060158809933817, rtol=1e-9)
    # the same point from the global-minimum search (a different solver)
    other = global_path(sc.load_model("paper-four-link-z").chain, [0.0, 0.1, 0.3])
    assert_allclose(-other.points[-1].fx, value, rtol=1e-9)


def test_energy_map_four_link() -> None:
    value = _load("energy_map_four_link").main()
    assert_allclose(value, 0.968055953953202, rtol=1e-9)
    # the map's minimum is the stable buckled U branch of the path follower at dx = 0.5
    path = curve(sc.Chain.uniform(4), [0.5])
    assert_allclose(-path.points[-1].fx, value, rtol=1e-9)
