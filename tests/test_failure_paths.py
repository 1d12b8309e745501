"""The paths taken when the usual one fails, checked through the public functions.

Each path is rare on the paper's chains, so it is forced (the ARPACK fallback, a landing that
finds nothing) or set up on purpose (a passive joint at no load), and each test also checks
that the path was really taken: a test that passes on the usual path proves nothing here.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_allclose

import stiffchain as sc
import stiffchain.continuation.followed_curve as followed_curve_module
import stiffchain.critical.modes as modes_module
import stiffchain.linalg.bordered as bordered_module
from stiffchain.linalg.lanczos import LanczosResult, largest_eigenpairs
from stiffchain.model.kinematics import unloaded_tip
from stiffchain.results import Status


def pinned_pinned_forces(n: int, modes: int) -> list[float]:
    """Closed-form critical forces of a pinned-pinned chain of n links of 1/n with k = EI / a, EI = 1."""
    a = 1.0 / n
    return [4.0 / a**2 * float(np.sin(m * np.pi / (2 * n))) ** 2 for m in range(1, modes + 1)]


# --- the ARPACK fallback of the structured buckling solver --------------------------------------


def test_lanczos_falls_back_to_arpack_at_its_basis_limit() -> None:
    """A basis too small to converge: the eigenpairs come from ARPACK, checked the same way."""
    values = 1.0 / np.arange(1.0, 301.0) ** 2  # the 1/m^2 fall-off of a flexibility operator
    found = largest_eigenpairs(lambda x: values * x, values.size, 3, max_basis=4)
    assert found.method == "arpack"
    assert_allclose(found.values, values[:3], rtol=1e-12)
    assert np.all(found.residuals < 1e-10)


def test_buckling_is_served_by_the_arpack_fallback(monkeypatch: pytest.MonkeyPatch) -> None:
    """Lanczos stopped short of convergence (a basis of k + 1 vectors): ``buckling`` still gives
    the closed-form forces, says which solver ran and claims success only with small residuals."""
    n, modes = 400, 3
    chain = sc.Chain.uniform(n, length=1.0 / n, stiffness=float(n), base_stiffness=0.0)  # EI = 1

    def short_basis(matvec: Callable[[Any], Any], dim: int, k: int, **options: Any) -> LanczosResult:
        return largest_eigenpairs(matvec, dim, k, **{**options, "max_basis": k + 1})

    monkeypatch.setattr(modes_module, "largest_eigenpairs", short_basis)
    result = sc.buckling(chain, modes=modes)
    assert result.solver.startswith("arpack"), result.solver
    assert result.status == Status.SUCCESS and result.success
    assert_allclose(result.forces, pinned_pinned_forces(n, modes), rtol=1e-9)
    assert [m.half_waves for m in result.modes] == [1, 2, 3]


# --- singular tridiagonal blocks: a passive joint at no load ------------------------------------


def test_a_passive_joint_at_no_load_is_solved_through_the_shifted_factorisation(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """k_2 = 0 and no load: the tridiagonal block D^T K D is singular (the links beyond the
    passive joint turn freely); the held tip makes the bordered system regular, and the solve
    shifts the block and refines back to the unshifted solution: the unloaded state, no force."""
    shifts: list[float] = []
    real = bordered_module.factor_tridiagonal

    def spy(d: Any, e: Any, shift: float = 0.0) -> Any:
        shifts.append(shift)
        return real(d, e, shift)

    monkeypatch.setattr(bordered_module, "factor_tridiagonal", spy)
    chain = sc.Chain([1.0, 0.8, 1.2, 0.9], [1.0, 0.0, 2.0, 1.5], initial_angles=[0.3, -0.2, 0.4, -0.1])
    x0, y0 = unloaded_tip(chain)
    eq = sc.solve_equilibrium(chain, tip=[x0, y0])
    assert any(s != 0.0 for s in shifts), "the singular block was never met"
    assert eq.status == Status.SUCCESS and eq.residual <= 1e-12
    assert_allclose(eq.joint_angles, chain.initial_angles, atol=1e-12)
    assert_allclose(eq.force, [0.0, 0.0], atol=1e-12)


# --- a snap with no stable state to land on -----------------------------------------------------


def test_a_snap_with_nowhere_to_land_stops_the_followed_curve(monkeypatch: pytest.MonkeyPatch) -> None:
    """The three-link chain snaps on its way to dx = 3.9 (a jump event).  When the landing finds
    no stable state the curve must not invent one: no jump, the path stops at the loss of
    stability, and the targets beyond it are reported as not reached."""
    chain = sc.load_model("paper-three-link").chain
    targets = np.linspace(0.0, 3.9, 13)  # not dx = 3, the tip on the pinned base
    normal = sc.curve(chain, targets)
    jumps = [e for e in normal.events if e.kind == "jump"]
    assert jumps and normal.status == Status.SUCCESS
    snap_dx = jumps[0].dx

    monkeypatch.setattr(followed_curve_module, "land_from", lambda *args, **kwargs: None)
    stopped = sc.curve(chain, targets)
    assert not any(e.kind == "jump" for e in stopped.events)
    assert stopped.status == Status.UNCERTAIN and not stopped.success
    # the message names a target not reached and keeps the reason (the failed landing)
    assert "did not reach" in stopped.message
    assert "no stable state was found to snap to" in stopped.message
    assert all(p.dx <= snap_dx * (1 + 1e-9) and p.stable for p in stopped.points)
    before = [p for p in normal.points if p.dx <= snap_dx]
    assert_allclose([p.fx for p in stopped.points], [p.fx for p in before], rtol=1e-12)
