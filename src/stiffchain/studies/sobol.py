"""Global sensitivity of the critical force: Sobol indices per parameter group (SALib).

The parameters of a chain fall into groups: the link lengths, the joint stiffnesses, the
initial joint angles (of a bent chain) and the load.  Each group varies within its tolerance
as in :mod:`stiffchain.studies.montecarlo` (``normal``: relative standard deviation, draws cut at
``NORMAL_TRUNCATION`` standard deviations; ``uniform``: ``±`` relative tolerance; angles in
radians, absolute), independently per parameter.  The Sobol indices of a group ``G``

.. math::

    S_G = \\frac{\\operatorname{Var}(E[Y \\mid X_G])}{\\operatorname{Var} Y}, \\qquad
    S_{T,G} = 1 - \\frac{\\operatorname{Var}(E[Y \\mid X_{\\sim G}])}{\\operatorname{Var} Y}

(first order and total) say how much of the spread of ``Y`` the group explains alone and with
all its interactions.  They come from Saltelli's estimators on a scrambled Sobol sequence
(SALib's ``sobol`` sampler and analyser, with bootstrap confidence intervals); the sample has
``N (G + 2)`` rows for ``G`` groups.  Independent inputs are assumed (Sobol indices of
correlated inputs mean something else).

``Y`` is the critical force (batched, :func:`~stiffchain.critical.batch.batch_critical_forces`);
with ``load`` the critical load factor ``P_cr / F`` (the safety factor) with ``F`` varying too;
or any ``quantity(chain) -> float`` (a bent chain's force at a shortening, a peak force ...).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import scipy.special
from numpy.typing import NDArray

from stiffchain.critical.batch import batch_critical_forces
from stiffchain.errors import InputError
from stiffchain.model.chain import Chain, as_scalar, require_rigid
from stiffchain.results import Outcome, Status
from stiffchain.studies.executors import Executor, chunk_layout, run_chunks
from stiffchain.studies.montecarlo import NORMAL_LIMIT, NORMAL_TRUNCATION

__all__ = ["GROUPS", "SobolIndices", "sobol_indices"]

FloatArray = NDArray[np.float64]
GROUPS = ("link_lengths", "joint_stiffness", "initial_angles", "load")
ROWS_PER_CHUNK = 20_000  # batched critical forces: about 0.1 s of work per chunk
CALLS_PER_CHUNK = 50  # rows per chunk for a quantity evaluated chain by chain


@dataclass(frozen=True, eq=False)
class SobolIndices(Outcome):
    """First-order and total Sobol indices of one quantity for each parameter group.

    Attributes
    ----------
    groups : tuple of str
        The groups varied (those with a positive tolerance), in :data:`GROUPS` order.
    first_order, first_order_conf : (G,)
        ``S_G`` and the half-width of its confidence interval (bootstrap, ``confidence``).
    total, total_conf : (G,)
        ``S_{T,G}`` and its half-width.
    quantity : str
        ``"critical_force"``, ``"load_factor"`` or the callable's name.
    nominal : float
        The quantity of the nominal chain.
    mean, std : float
        Of the quantity over the whole sample.
    base_samples : int
        ``N`` (a power of two).
    evaluations : int
        Rows evaluated, ``N (G + 2)``.
    confidence : float
    status, message
        ``UNCERTAIN`` when some rows could not be evaluated (a mechanism, an unresolved mode:
        those rows are replaced by the sample mean and counted in ``message``), or when the
        quantity does not vary.
    """

    groups: tuple[str, ...]
    first_order: FloatArray
    first_order_conf: FloatArray
    total: FloatArray
    total_conf: FloatArray
    quantity: str
    nominal: float
    mean: float
    std: float
    base_samples: int
    evaluations: int
    confidence: float
    status: Status
    message: str

    def __repr__(self) -> str:
        """One line: each group's first-order and total index."""
        shown = ", ".join(
            f"{g}: S1={s:.3g} ST={t:.3g}"
            for g, s, t in zip(self.groups, self.first_order, self.total, strict=True)
        )
        return f"SobolIndices({self.quantity}, {shown}, N={self.base_samples}, status={int(self.status)})"

    def to_dict(self) -> dict[str, object]:
        """Plain data for JSON output: per group ``{first_order, first_order_conf, total, total_conf}``."""
        return {
            "quantity": self.quantity,
            "groups": {
                g: {
                    "first_order": float(self.first_order[i]),
                    "first_order_conf": float(self.first_order_conf[i]),
                    "total": float(self.total[i]),
                    "total_conf": float(self.total_conf[i]),
                }
                for i, g in enumerate(self.groups)
            },
            "nominal": self.nominal,
            "mean": self.mean,
            "std": self.std,
            "base_samples": self.base_samples,
            "evaluations": self.evaluations,
            "confidence": self.confidence,
            "status": int(self.status),
            "message": self.message,
        }


def _check_tolerance(name: str, value: object, distribution: str, relative: bool) -> float:
    number = as_scalar(name, value)
    if number < 0:
        raise InputError(name, value, "must be zero or positive")
    if relative and distribution == "uniform" and number >= 1.0:
        raise InputError(
            name, value, "a uniform relative tolerance of 1 or more would draw non-positive values"
        )
    if relative and distribution == "normal" and number >= NORMAL_LIMIT:
        raise InputError(
            name,
            value,
            f"a relative standard deviation of {NORMAL_LIMIT:g} or more reaches non-positive values within "
            f"{NORMAL_TRUNCATION:g} standard deviations; use a smaller one or distribution='uniform'",
        )
    return number


def _scores(u: FloatArray, distribution: str) -> FloatArray:
    """Unit-interval sample -> standard scores ``e``: normal (cut) or uniform on ``[-1, 1]``."""
    if distribution == "uniform":
        return 2.0 * u - 1.0
    z = scipy.special.ndtri(np.clip(u, 1e-300, 1.0 - 1e-16))
    return np.asarray(np.clip(z, -NORMAL_TRUNCATION, NORMAL_TRUNCATION), dtype=float)


@dataclass(frozen=True)
class _Evaluate:
    """The quantity for a slice of the transformed sample (picklable for worker processes)."""

    chain: Chain
    lengths: FloatArray  # (rows, n)
    stiffness: FloatArray
    angles: FloatArray | None
    loads: FloatArray | None
    quantity: Callable[[Chain], float] | None

    def __call__(self, rows: slice) -> FloatArray:
        if self.quantity is None:
            forces, status = batch_critical_forces(
                self.lengths[rows], self.stiffness[rows], tip=self.chain.tip
            )
            out = np.where(status == 0, forces, np.nan)
            if self.loads is not None:
                out = out / self.loads[rows]
            return np.asarray(out, dtype=float)
        values = []
        for i in range(rows.start, rows.stop):
            try:
                sample = replace(
                    self.chain,
                    link_lengths=self.lengths[i],
                    joint_stiffness=self.stiffness[i],
                    initial_angles=self.chain.initial_angles if self.angles is None else self.angles[i],
                )
                values.append(float(self.quantity(sample)))
            except InputError:  # a sample the model refuses (a mechanism): counted, not fatal
                values.append(math.nan)
        return np.array(values)


def sobol_indices(
    chain: Chain,
    *,
    stiffness_tolerance: float = 0.0,
    length_tolerance: float = 0.0,
    angle_tolerance: float = 0.0,
    load: float | None = None,
    load_tolerance: float = 0.0,
    distribution: str = "normal",
    quantity: str | Callable[[Chain], float] = "critical_force",
    samples: int = 1024,
    rng: int | np.random.Generator | None = 0,
    confidence: float = 0.95,
    executor: Executor | None = None,
    progress: bool = False,
) -> SobolIndices:
    """Sobol indices (first order and total, with confidence intervals) per parameter group.

    Parameters
    ----------
    chain
        The nominal chain.
    stiffness_tolerance, length_tolerance
        Relative tolerances of every joint stiffness and link length (see the module docstring).
    angle_tolerance
        Absolute tolerance of every initial joint angle, radians; needs a ``quantity`` callable
        (the critical force is that of a straight chain).
    load, load_tolerance
        A working load ``F`` and its relative tolerance: the quantity becomes ``P_cr / F``.
    distribution
        ``"normal"`` or ``"uniform"``.
    quantity
        ``"critical_force"`` (batched; a straight rigid chain), or ``quantity(chain) -> float``
        evaluated chain by chain (a module-level function when an executor is used).
    samples
        ``N``, rounded up to a power of two; ``N (G + 2)`` rows are evaluated.
    rng
        Seed or ``numpy.random.Generator`` (SPEC 7) of the scrambling and of the bootstrap.
    confidence
        Level of the confidence intervals.
    executor, progress
        See :func:`~stiffchain.studies.executors.run_chunks`.

    Returns
    -------
    SobolIndices

    Examples
    --------
    One link under a free tip: ``P = k / L``; with equal uniform tolerances of 10 % the length
    and the stiffness explain about half of the spread each (0.501 and 0.497 exactly):

    >>> one = Chain([1.0], [1.0], tip="free")
    >>> result = sobol_indices(one, stiffness_tolerance=0.1, length_tolerance=0.1, distribution="uniform")
    >>> result.groups, np.round(result.first_order, 1).tolist()
    (('link_lengths', 'joint_stiffness'), [0.5, 0.5])
    """
    try:
        from SALib.analyze import sobol as sobol_analyze
        from SALib.sample import sobol as sobol_sample
    except ImportError as exc:
        raise InputError(
            "quantity", quantity, "Sobol indices need SALib: pip install 'stiffchain[sobol]'"
        ) from exc
    if not isinstance(chain, Chain):
        raise InputError("chain", chain, "must be a stiffchain.Chain")
    if distribution not in ("normal", "uniform"):
        raise InputError("distribution", distribution, "must be normal or uniform")
    tolerances = {
        "link_lengths": _check_tolerance("length_tolerance", length_tolerance, distribution, True),
        "joint_stiffness": _check_tolerance("stiffness_tolerance", stiffness_tolerance, distribution, True),
        "initial_angles": _check_tolerance("angle_tolerance", angle_tolerance, distribution, False),
        "load": _check_tolerance("load_tolerance", load_tolerance, distribution, True),
    }
    function: Callable[[Chain], float] | None
    if isinstance(quantity, str):
        if quantity != "critical_force":
            raise InputError("quantity", quantity, "must be 'critical_force' or a function of a chain")
        require_rigid(chain, "sobol_indices")
        if not chain.is_straight or tolerances["initial_angles"] > 0:
            raise InputError(
                "angle_tolerance" if chain.is_straight else "initial_angles",
                angle_tolerance if chain.is_straight else chain.initial_angles.tolist(),
                "the critical force is that of a straight chain: give a quantity function for bent chains",
            )
        function = None
        name = "critical_force" if load is None else "load_factor"
    elif callable(quantity):
        if load is not None:
            raise InputError("load", load, "goes with quantity='critical_force' (the load factor P_cr / F)")
        function, name = quantity, getattr(quantity, "__name__", "quantity")
    else:
        raise InputError("quantity", quantity, "must be 'critical_force' or a function of a chain")
    if load is None:
        if tolerances["load"] > 0:
            raise InputError("load_tolerance", load_tolerance, "needs a load")
        load_value = None
    else:
        load_value = as_scalar("load", load)
        if not load_value > 0:
            raise InputError("load", load, "must be a positive force")
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 8:
        raise InputError("samples", samples, "must be a whole number >= 8")
    level = as_scalar("confidence", confidence)
    if not 0.0 < level < 1.0:
        raise InputError("confidence", confidence, "must lie strictly between 0 and 1")
    base = 1 << (samples - 1).bit_length()
    n = chain.n
    groups = tuple(g for g in GROUPS if tolerances[g] > 0)
    if not groups:
        raise InputError(
            "stiffness_tolerance", stiffness_tolerance, "no parameter group varies: give a tolerance"
        )
    sizes = {"link_lengths": n, "joint_stiffness": n, "initial_angles": n, "load": 1}
    names = [f"{g}[{i}]" for g in groups for i in range(sizes[g])]
    problem: dict[str, Any] = {
        "num_vars": len(names),
        "names": names,
        "bounds": [[0.0, 1.0]] * len(names),
        "groups": [g for g in groups for _ in range(sizes[g])],
    }
    generator = np.random.default_rng(rng)
    sample_seed, bootstrap_seed = (int(s) for s in generator.integers(0, 2**31 - 1, size=2))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # SALib's notes on sample sizes and its dependencies' deprecations
        unit = np.asarray(
            sobol_sample.sample(problem, base, calc_second_order=False, seed=sample_seed), dtype=float
        )
    rows = unit.shape[0]
    columns: dict[str, FloatArray] = {}
    start = 0
    for g in groups:
        columns[g] = _scores(unit[:, start : start + sizes[g]], distribution)
        start += sizes[g]
    still = np.zeros((rows, n))
    lengths = chain.link_lengths * (1.0 + tolerances["link_lengths"] * columns.get("link_lengths", still))
    stiffness = chain.joint_stiffness * (
        1.0 + tolerances["joint_stiffness"] * columns.get("joint_stiffness", still)
    )
    angles = (
        chain.initial_angles + tolerances["initial_angles"] * columns["initial_angles"]
        if "initial_angles" in columns
        else None
    )
    loads = (
        None
        if load_value is None
        else load_value * (1.0 + tolerances["load"] * columns.get("load", np.zeros((rows, 1))))[:, 0]
    )
    evaluate = _Evaluate(chain, lengths, stiffness, angles, loads, function)
    per_chunk = ROWS_PER_CHUNK if function is None else CALLS_PER_CHUNK
    values = np.concatenate(run_chunks(evaluate, chunk_layout(rows, per_chunk), executor, progress))
    nominal_eval = _Evaluate(
        chain,
        chain.link_lengths[None, :].copy(),
        chain.joint_stiffness[None, :].copy(),
        None,
        None if load_value is None else np.array([load_value]),
        function,
    )
    nominal = float(nominal_eval(slice(0, 1))[0])
    bad = ~np.isfinite(values)
    notes = []
    if bad.all():
        raise InputError("chain", chain, "the quantity could not be evaluated on any sample")
    if bad.any():
        notes.append(f"{int(bad.sum())} of {rows} rows not evaluated (replaced by the sample mean)")
        values = np.where(bad, float(np.mean(values[~bad])), values)
    spread = float(np.std(values))
    if not spread > 1e-14 * max(abs(float(np.mean(values))), 1e-300):
        notes.append("the quantity does not vary over the sample: the indices are not defined")
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        analysis = sobol_analyze.analyze(
            problem, values, calc_second_order=False, conf_level=level, seed=bootstrap_seed
        )
    return SobolIndices(
        groups=groups,
        first_order=np.asarray(analysis["S1"], dtype=float),
        first_order_conf=np.asarray(analysis["S1_conf"], dtype=float),
        total=np.asarray(analysis["ST"], dtype=float),
        total_conf=np.asarray(analysis["ST_conf"], dtype=float),
        quantity=name,
        nominal=nominal,
        mean=float(np.mean(values)),
        std=spread,
        base_samples=base,
        evaluations=rows,
        confidence=level,
        status=Status.UNCERTAIN if notes else Status.SUCCESS,
        message="; ".join(notes) if notes else f"Saltelli estimators, {level:g} bootstrap intervals",
    )
