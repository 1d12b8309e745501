"""Monte Carlo tolerance analysis of a chain: the distribution of its critical force (or any scalar).

Every joint stiffness ``k_i``, link length ``L_j`` and (optionally) initial joint angle ``q0_i``
is drawn around the nominal chain:

* ``distribution="normal"``: ``k_i = k0_i (1 + s_k e_i)`` with ``e_i`` standard normal, so the
  tolerance is a *relative standard deviation*; angles ``q0_i + s_a e_i`` (radians, absolute);
* ``distribution="uniform"``: ``e_i`` uniform on ``[-1, 1]``, so the tolerance is a ``±``
  *relative tolerance*.

``correlation`` ``rho`` couples the parameters of one group (all stiffnesses, all lengths, all
angles) through a Gaussian copula: ``z_i = sqrt(rho) z_0 + sqrt(1 - rho) w_i``; for ``normal``
``e = z`` (correlation exactly ``rho``), for ``uniform`` ``e = 2 Phi(z) - 1`` (the correlation of
the normal scores is ``rho``).

Non-positive lengths or stiffnesses are never drawn.  A uniform tolerance must be below 1 (so
``1 - t > 0``); a normal one below 0.2, and normal draws are truncated at 5 standard deviations
(a probability of ``5.7e-7`` per draw is moved to the cut), so every factor is at least
``1 - 5 s > 0``.  Larger tolerances are refused as bad input rather than silently clipped.

Reproducibility (scientific-python SPEC 7): ``rng`` is a seed or a ``numpy.random.Generator``.
The samples are drawn in fixed blocks of :data:`STREAM_BLOCK` samples, block ``b`` from the
stream ``SeedSequence(root, spawn_key=(b,))``; a chunk of work is a run of whole blocks, so the
samples, and every statistic, are the same for any ``chunk`` and any number of workers.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import scipy.special
from numpy.typing import ArrayLike, NDArray

from stiffchain.critical.batch import batch_buckling, batch_equilibria
from stiffchain.critical.modes import buckling
from stiffchain.critical.sensitivity import ToleranceBand, force_sensitivities, tolerance_band
from stiffchain.errors import InputError
from stiffchain.model.chain import Chain
from stiffchain.results import Outcome, Status
from stiffchain.studies.executors import Executor, chunk_layout, run_chunks

__all__ = [
    "CONFIDENCE",
    "QUANTILES",
    "STREAM_BLOCK",
    "CurveBands",
    "MonteCarloResult",
    "Quantile",
    "curve_bands",
    "draw_chains",
    "monte_carlo",
]

FloatArray = NDArray[np.float64]
Distribution = Literal["normal", "uniform"]
QUANTILES = (0.001, 0.01, 0.05, 0.5, 0.95, 0.99)
CONFIDENCE = 0.95  # of every confidence interval reported
STREAM_BLOCK = 1024  # samples per random stream: the unit that makes results chunk-independent
CHUNK_SAMPLES = 128 * STREAM_BLOCK  # default chunk of the batched force: ~0.3-1 s of work for ten links
LOOP_CHUNK = STREAM_BLOCK  # default chunk of a quantity evaluated chain by chain (ms each: >= 0.1 s)
NORMAL_TRUNCATION = 5.0  # standard deviations at which normal draws are cut
NORMAL_LIMIT = 1.0 / NORMAL_TRUNCATION  # largest relative normal tolerance (1 - 5 s > 0)
AGREEMENT = 0.05  # relative difference of std (and of mean vs nominal, in std) called agreement
GROUPS = ("stiffness", "length", "angle")
CURVE_INCREMENT = 0.01  # largest shortening step of a sample's history, in total lengths
FIRST_STEP = 1e-6  # its first step from the unloaded state, growing up to CURVE_INCREMENT
LADDER_GROWTH = 1.25  # growth of those steps (about ten a decade)


@dataclass(frozen=True)
class Quantile:
    """A sample quantile and its distribution-free confidence interval (order statistics).

    ``low``/``high`` are order statistics whose ranks bracket the ``probability`` quantile
    with probability at least :data:`CONFIDENCE` (binomial); ``nan`` when the sample is too
    small to bound that side.
    """

    probability: float
    value: float
    low: float
    high: float

    def to_dict(self) -> dict[str, float | None]:
        """``{"value", "low", "high"}`` (``None`` for an unbounded side)."""
        return {"value": _finite(self.value), "low": _finite(self.low), "high": _finite(self.high)}


@dataclass(frozen=True, eq=False)
class MonteCarloResult(Outcome):
    """The distribution of a quantity over a chain's tolerances.

    Attributes
    ----------
    samples : (N,)
        The quantity of every sample, in draw order (``nan`` where it was not resolved).
    nominal : float
        The quantity of the nominal chain.
    mean, std, mean_error : float
        Sample mean, standard deviation (``ddof=1``) and the standard error of the mean.
    quantiles : dict
        :data:`QUANTILES` -> :class:`Quantile`.
    load, load_tolerance, failure_probability, failure_error, failure_interval
        With a working ``load`` (relative tolerance ``load_tolerance``): ``P(quantity < load)``,
        its standard error ``sqrt(p (1 - p) / N)`` and the Clopper-Pearson interval (exact binomial).
    reliability, allowable_load, allowable_interval, safety_factor
        With a target ``reliability`` ``R``: the load exceeded by a fraction ``R`` of the samples
        (the ``1 - R`` quantile), its confidence interval and ``nominal / allowable_load``.
    first_order : ToleranceBand or None
        The first-order band of :func:`~stiffchain.critical.tolerance_band` (critical force only).
    first_order_std : float
        Its standard deviation for this distribution and correlation (``nan`` without one).
    first_order_note : str
        Where the first-order band agrees with the samples and where it does not.
    unresolved : int
        Samples whose quantity is ``nan`` or whose row status was not 0.
    elapsed : float
        Wall time of the study (s).
    status, message
        ``UNCERTAIN`` when samples were unresolved or the reliability needs more samples.
    """

    samples: FloatArray
    nominal: float
    mean: float
    std: float
    mean_error: float
    quantiles: dict[float, Quantile]
    load: float | None
    load_tolerance: float
    failure_probability: float | None
    failure_error: float | None
    failure_interval: tuple[float, float] | None
    reliability: float | None
    allowable_load: float | None
    allowable_interval: tuple[float, float] | None
    safety_factor: float | None
    first_order: ToleranceBand | None
    first_order_std: float
    first_order_note: str
    unresolved: int
    elapsed: float
    status: Status = Status.SUCCESS
    message: str = "every sample resolved"

    def __repr__(self) -> str:
        """One line: size, nominal, mean, std, the 1 % quantile, the status."""
        q01 = self.quantiles[0.01].value
        return (
            f"MonteCarloResult(samples={self.samples.size}, nominal={self.nominal:.6g}, "
            f"mean={self.mean:.6g}, std={self.std:.4g}, q0.01={q01:.6g}, status={int(self.status)})"
        )

    def to_dict(self) -> dict[str, object]:
        """The JSON keys of ``stiffchain montecarlo --json`` (quantiles keyed ``"0.001"``, ...)."""
        out: dict[str, object] = {
            "samples": int(self.samples.size),
            "nominal": _finite(self.nominal),
            "mean": _finite(self.mean),
            "std": _finite(self.std),
            "mean_error": _finite(self.mean_error),
            "quantiles": {f"{p:g}": q.to_dict() for p, q in self.quantiles.items()},
        }
        if self.load is not None:
            out["load"] = self.load
            out["load_tolerance"] = self.load_tolerance
            out["failure_probability"] = self.failure_probability
            out["failure_error"] = self.failure_error
            out["failure_interval"] = list(self.failure_interval) if self.failure_interval else None
        if self.reliability is not None:
            out["reliability"] = self.reliability
            out["allowable_load"] = _finite(self.allowable_load)
            out["allowable_interval"] = (
                [_finite(v) for v in self.allowable_interval] if self.allowable_interval else None
            )
            out["safety_factor"] = _finite(self.safety_factor)
        band = self.first_order
        out["first_order"] = (
            None
            if band is None
            else {**band.to_dict(), "std": _finite(self.first_order_std), "note": self.first_order_note}
        )
        out["unresolved"] = self.unresolved
        out["status"] = int(self.status)
        out["message"] = self.message
        out["elapsed"] = self.elapsed
        return out


def _finite(value: float | None) -> float | None:
    return float(value) if value is not None and math.isfinite(value) else None


# --- drawing the samples ---------------------------------------------------------------------


@dataclass(frozen=True)
class _Sampler:
    """Everything a worker needs to draw blocks of samples (plain data, picklable)."""

    link_lengths: FloatArray
    joint_stiffness: FloatArray
    initial_angles: FloatArray
    tolerances: tuple[float, float, float]  # stiffness, length, angle
    distribution: str
    correlation: tuple[float, float, float]
    entropy: int | Sequence[int]
    samples: int
    load_tolerance: float = 0.0

    def block(self, index: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Lengths, stiffnesses and initial angles ``(rows, n)`` of stream block ``index``."""
        lengths, stiffness, angles, _ = self.block_with_loads(index)
        return lengths, stiffness, angles

    def block_with_loads(self, index: int) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """:meth:`block` and the factors ``(rows,)`` on the working load (drawn after the chains)."""
        start = index * STREAM_BLOCK
        rows = min(STREAM_BLOCK, self.samples - start)
        generator = np.random.default_rng(np.random.SeedSequence(self.entropy, spawn_key=(index,)))
        n = self.link_lengths.size
        # always draw all three groups, in one order, so a zero tolerance changes no other draw
        e_k, e_l, e_a = (self._scores(generator, rows, n, rho) for rho in self.correlation)
        s_k, s_l, s_a = self.tolerances
        stiffness = self.joint_stiffness * (1.0 + s_k * e_k)
        lengths = self.link_lengths * (1.0 + s_l * e_l)
        angles = self.initial_angles + s_a * e_a
        loads = 1.0 + self.load_tolerance * self._scores(generator, rows, 1, 0.0)[:, 0]
        return lengths, stiffness, angles, loads

    def _scores(self, generator: np.random.Generator, rows: int, n: int, rho: float) -> FloatArray:
        z = generator.standard_normal((rows, n + 1))
        mixed = math.sqrt(rho) * z[:, :1] + math.sqrt(1.0 - rho) * z[:, 1:]
        if self.distribution == "normal":
            return np.clip(mixed, -NORMAL_TRUNCATION, NORMAL_TRUNCATION)
        return np.asarray(scipy.special.erf(mixed / math.sqrt(2.0)))  # 2 Phi(z) - 1: uniform on [-1, 1]


def _check_tolerance(name: str, value: object, distribution: str, relative: bool) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputError(name, value, "must be a number")
    number = float(value)
    if not math.isfinite(number) or number < 0:
        raise InputError(name, value, "must be a finite number >= 0")
    if relative:
        if distribution == "uniform" and number >= 1.0:
            raise InputError(
                name, value, "a uniform relative tolerance of 1 or more would draw non-positive values"
            )
        if distribution == "normal" and number >= NORMAL_LIMIT:
            raise InputError(
                name,
                value,
                f"a relative standard deviation of {NORMAL_LIMIT:g} or more puts non-positive values within "
                f"{NORMAL_TRUNCATION:g} standard deviations (draws are truncated there); use a smaller one "
                "or distribution='uniform'",
            )
    return number


def _correlations(correlation: float | dict[str, float]) -> tuple[float, float, float]:
    if isinstance(correlation, dict):
        unknown = set(correlation) - set(GROUPS)
        if unknown:
            raise InputError("correlation", correlation, f"keys must be among {', '.join(GROUPS)}")
        values = [correlation.get(group, 0.0) for group in GROUPS]
    else:
        values = [correlation] * 3
    out = []
    for value in values:
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise InputError("correlation", correlation, "must be a number in [0, 1] or a dict of them")
        if not 0.0 <= float(value) <= 1.0:
            raise InputError(
                "correlation", correlation, "must be in [0, 1] (equal correlation within a group)"
            )
        out.append(float(value))
    return out[0], out[1], out[2]


def _root_entropy(rng: int | np.random.Generator | np.random.SeedSequence | None) -> int | list[int]:
    """The root of the block streams, from a seed, a Generator (SPEC 7) or fresh entropy."""
    if isinstance(rng, np.random.Generator):
        return [int(x) for x in rng.integers(0, 2**63, size=4, dtype=np.int64)]
    if isinstance(rng, np.random.SeedSequence):
        entropy = rng.entropy
        return int(entropy) if isinstance(entropy, int) else [int(x) for x in entropy]  # type: ignore[union-attr]
    if rng is None:
        return int(np.random.SeedSequence().entropy)  # type: ignore[arg-type]
    if isinstance(rng, bool) or not isinstance(rng, (int, np.integer)) or rng < 0:
        raise InputError("rng", rng, "must be a seed (a whole number >= 0) or a numpy.random.Generator")
    return int(rng)


def _sampler(
    chain: Chain,
    stiffness_tolerance: float,
    length_tolerance: float,
    angle_tolerance: float,
    distribution: str,
    correlation: float | dict[str, float],
    samples: int,
    rng: Any,
) -> _Sampler:
    if not isinstance(chain, Chain):
        raise InputError("chain", chain, "must be a stiffchain.Chain")
    if distribution not in ("normal", "uniform"):
        raise InputError("distribution", distribution, "must be 'normal' or 'uniform'")
    tolerances = (
        _check_tolerance("stiffness_tolerance", stiffness_tolerance, distribution, True),
        _check_tolerance("length_tolerance", length_tolerance, distribution, True),
        _check_tolerance("angle_tolerance", angle_tolerance, distribution, False),
    )
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 2:
        raise InputError("samples", samples, "must be a whole number >= 2")
    return _Sampler(
        chain.link_lengths,
        chain.joint_stiffness,
        chain.initial_angles,
        tolerances,
        distribution,
        _correlations(correlation),
        _root_entropy(rng),
        int(samples),
    )


def draw_chains(
    chain: Chain,
    *,
    stiffness_tolerance: float = 0.0,
    length_tolerance: float = 0.0,
    angle_tolerance: float = 0.0,
    distribution: Distribution = "normal",
    correlation: float | dict[str, float] = 0.0,
    samples: int,
    rng: int | np.random.Generator | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The sampled ``(lengths, stiffness, initial_angles)``, each ``(samples, n)``, of :func:`monte_carlo`.

    The same seed and tolerances give exactly the parameters :func:`monte_carlo` evaluates.
    """
    sampler = _sampler(
        chain, stiffness_tolerance, length_tolerance, angle_tolerance, distribution, correlation, samples, rng
    )
    blocks = [sampler.block(b) for b in range(_block_count(sampler.samples))]
    return (
        np.concatenate([b[0] for b in blocks]),
        np.concatenate([b[1] for b in blocks]),
        np.concatenate([b[2] for b in blocks]),
    )


def _block_count(samples: int) -> int:
    return -(-samples // STREAM_BLOCK)


# --- evaluating the chunks -------------------------------------------------------------------

Quantity = Callable[[Chain], float]


@dataclass(frozen=True)
class _Evaluate:
    """The work of one chunk: draw its blocks, evaluate the quantity (picklable)."""

    sampler: _Sampler
    tip: Literal["roller", "free"]
    quantity: str | Quantity

    def __call__(self, blocks: slice) -> tuple[FloatArray, NDArray[np.int8], FloatArray]:
        values, statuses, loads = [], [], []
        for index in range(blocks.start, blocks.stop):
            lengths, stiffness, angles, load_factors = self.sampler.block_with_loads(index)
            loads.append(load_factors)
            if self.quantity == "critical_force":
                result = batch_buckling(lengths, stiffness, tip=self.tip)
                values.append(result.forces[:, 0])
                statuses.append(result.row_status)
                continue
            assert callable(self.quantity)
            out = np.empty(lengths.shape[0])
            status = np.zeros(lengths.shape[0], dtype=np.int8)
            for row in range(lengths.shape[0]):
                try:
                    value = float(
                        self.quantity(Chain(lengths[row], stiffness[row], angles[row], tip=self.tip))
                    )
                except (ArithmeticError, ValueError):
                    value = math.nan
                out[row] = value
                status[row] = 0 if math.isfinite(value) else Status.UNCERTAIN
            values.append(out)
            statuses.append(status)
        return np.concatenate(values), np.concatenate(statuses), np.concatenate(loads)


def _chunks(samples: int, chunk: int | None) -> list[slice]:
    """Runs of whole stream blocks of about ``chunk`` samples each."""
    per_chunk = CHUNK_SAMPLES if chunk is None else chunk
    if isinstance(per_chunk, bool) or not isinstance(per_chunk, (int, np.integer)) or per_chunk < 1:
        raise InputError("chunk", chunk, "must be a whole number of samples >= 1")
    return chunk_layout(_block_count(samples), max(1, -(-int(per_chunk) // STREAM_BLOCK)))


def monte_carlo(
    chain: Chain,
    *,
    stiffness_tolerance: float = 0.0,
    length_tolerance: float = 0.0,
    angle_tolerance: float = 0.0,
    distribution: Distribution = "normal",
    correlation: float | dict[str, float] = 0.0,
    samples: int = 10_000,
    rng: int | np.random.Generator | None = None,
    quantity: Literal["critical_force"] | Quantity = "critical_force",
    load: float | None = None,
    load_tolerance: float = 0.0,
    reliability: float | None = None,
    executor: Executor | None = None,
    chunk: int | None = None,
    progress: bool = False,
) -> MonteCarloResult:
    """The distribution of the critical force (or of ``quantity(chain)``) over the tolerances.

    Parameters
    ----------
    chain
        The nominal chain (straight for ``quantity="critical_force"``).
    stiffness_tolerance, length_tolerance
        Relative tolerances of every ``k_i`` and ``L_j``: standard deviations (normal) or
        half-widths (uniform); see the module docstring for the limits.
    angle_tolerance
        Absolute tolerance (radians) of every initial joint angle; needs a callable ``quantity``
        (a chain with angle errors is not straight: it has no bifurcation).
    distribution, correlation
        ``"normal"`` or ``"uniform"``; equal correlation within each group (one number or
        ``{"stiffness": .., "length": .., "angle": ..}``).
    samples, rng
        Number of samples (>= 2) and a seed or ``numpy.random.Generator``.
    quantity
        ``"critical_force"`` (batched: :func:`~stiffchain.critical.batch.batch_buckling`) or a
        function ``Chain -> float`` evaluated sample by sample (``nan`` or a raised
        ``ValueError``/``ArithmeticError`` marks a sample unresolved); with an executor it must be
        picklable.
    load, load_tolerance
        A working load: report ``P(quantity < load)``; with a relative ``load_tolerance`` (same
        distribution, independent of the chain) each sample meets its own load
        ``load (1 + load_tolerance e)``.
    reliability
        A target reliability in (0, 1): report the allowable load and the safety factor.
    executor, chunk, progress
        Where the chunks run (:func:`~stiffchain.studies.executors.run_chunks`), samples per chunk
        (rounded up to whole blocks of :data:`STREAM_BLOCK`; it changes no result), a progress bar.

    Examples
    --------
    A one-link chain buckles at ``k / L``; with a 5 % normal stiffness tolerance its mean
    critical force is the nominal one:

    >>> chain = Chain([1.0], [2.0], tip="free")
    >>> result = monte_carlo(chain, stiffness_tolerance=0.05, samples=20_000, rng=1)
    >>> round(result.nominal, 12), abs(result.mean / 2.0 - 1.0) < 2e-3
    (2.0, True)
    """
    started = time.perf_counter()
    sampler = _sampler(
        chain, stiffness_tolerance, length_tolerance, angle_tolerance, distribution, correlation, samples, rng
    )
    if quantity != "critical_force" and not callable(quantity):
        raise InputError("quantity", quantity, "must be 'critical_force' or a function of a Chain")
    if quantity == "critical_force":
        if angle_tolerance:
            raise InputError(
                "angle_tolerance",
                angle_tolerance,
                "a chain with angle errors is not straight and has no critical force: give a callable "
                "quantity (e.g. the force at a shortening) or use curve_bands",
            )
        if not chain.is_straight:
            raise InputError(
                "initial_angles", chain.initial_angles.tolist(), "the critical force needs a straight chain"
            )
        if chain.tip not in ("roller", "free") or not chain.axially_rigid:
            raise InputError(
                "tip", chain.tip, "the batched critical force serves rigid roller or free chains"
            )
    load_value = _positive_or_none("load", load)
    load_spread = _check_tolerance("load_tolerance", load_tolerance, distribution, True)
    if load_spread and load_value is None:
        raise InputError("load_tolerance", load_tolerance, "needs a working load (load=)")
    sampler = dataclasses.replace(sampler, load_tolerance=load_spread)
    reliability_value = _reliability(reliability)
    nominal = (
        float(buckling(chain, modes=1).critical_force)
        if quantity == "critical_force"
        else float(quantity(chain))
    )
    if chunk is None and quantity != "critical_force":
        chunk = LOOP_CHUNK
    parts = run_chunks(
        _Evaluate(sampler, chain.tip, quantity), _chunks(sampler.samples, chunk), executor, progress
    )
    values = np.concatenate([p[0] for p in parts])
    row_status = np.concatenate([p[1] for p in parts])
    values = np.where(row_status == 0, values, np.nan)
    working = None if load_value is None else load_value * np.concatenate([p[2] for p in parts])
    band, band_std, note = None, math.nan, "no first-order band for this quantity"
    if quantity == "critical_force":
        band, band_std = _first_order(chain, sampler)
    result = _statistics(values, nominal, load_value, reliability_value, working)
    result["load_tolerance"] = load_spread
    if band is not None:
        note = _compare(band, band_std, result, sampler)
    unresolved = int(np.count_nonzero(~np.isfinite(values)))
    status, message = Status.SUCCESS, "every sample resolved"
    problems = []
    if unresolved:
        problems.append(f"{unresolved} of {values.size} samples unresolved (nan; left out of the statistics)")
    if reliability_value is not None and (1.0 - reliability_value) * (values.size - unresolved) < 10:
        problems.append(
            f"reliability {reliability_value:g} needs at least {math.ceil(10 / (1 - reliability_value))} "
            "samples for an allowable load inside the sample"
        )
    if problems:
        status, message = Status.UNCERTAIN, "; ".join(problems)
    return MonteCarloResult(
        samples=values,
        nominal=nominal,
        first_order=band,
        first_order_std=band_std,
        first_order_note=note,
        unresolved=unresolved,
        elapsed=time.perf_counter() - started,
        status=status,
        message=message,
        **result,
    )


def _positive_or_none(name: str, value: float | None) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputError(name, value, "must be a number")
    if not (math.isfinite(float(value)) and float(value) > 0):
        raise InputError(name, value, "must be a finite number > 0")
    return float(value)


def _reliability(value: float | None) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputError("reliability", value, "must be a number")
    if not 0.0 < float(value) < 1.0:
        raise InputError("reliability", value, "must be a probability strictly between 0 and 1, e.g. 0.999")
    return float(value)


def _binomial_quantile(level: float, n: int, probability: float) -> int:
    """The smallest ``k`` with ``P(Binomial(n, probability) <= k) >= level`` (scipy.stats' ``binom.ppf``)."""
    mean = n * probability
    spread = math.sqrt(max(mean * (1.0 - probability), 1.0))
    low = max(0, math.floor(mean - 12 * spread) - 2)
    high = min(n, math.ceil(mean + 12 * spread) + 2)
    ks = np.arange(low, high + 1)
    cdf = scipy.special.bdtr(ks, n, probability)
    return int(ks[min(int(np.searchsorted(cdf, level * (1 - 1e-12))), ks.size - 1)])


def _order_interval(sorted_values: FloatArray, probability: float) -> tuple[float, float]:
    """Order statistics bracketing the ``probability`` quantile with :data:`CONFIDENCE` (binomial)."""
    n = sorted_values.size
    alpha = 1.0 - CONFIDENCE
    # ranks (1-based) l < u with P(X_(l) <= x_p < X_(u)) >= CONFIDENCE: B(l-1) <= alpha/2, B(u-1) >= 1-alpha/2
    low_rank = _binomial_quantile(alpha / 2, n, probability)
    high_rank = _binomial_quantile(1 - alpha / 2, n, probability) + 1
    low = float(sorted_values[low_rank - 1]) if low_rank >= 1 else math.nan
    high = float(sorted_values[high_rank - 1]) if high_rank <= n else math.nan
    return low, high


def _statistics(
    values: FloatArray,
    nominal: float,
    load: float | None,
    reliability: float | None,
    working: FloatArray | None = None,
) -> dict[str, Any]:
    resolved = np.isfinite(values)
    finite = np.sort(values[resolved])
    n = finite.size
    if n < 2:
        raise InputError("samples", values.size, "fewer than two samples were resolved: no statistics")
    mean = float(finite.mean())
    std = float(finite.std(ddof=1))
    quantiles = {}
    for p in QUANTILES:
        low, high = _order_interval(finite, p)
        quantiles[p] = Quantile(p, float(np.quantile(finite, p)), low, high)
    out: dict[str, Any] = {
        "mean": mean,
        "std": std,
        "mean_error": std / math.sqrt(n),
        "quantiles": quantiles,
        "load": load,
        "failure_probability": None,
        "failure_error": None,
        "failure_interval": None,
        "reliability": reliability,
        "allowable_load": None,
        "allowable_interval": None,
        "safety_factor": None,
    }
    if load is not None:
        # count of values below the working load (each sample's own, with a load tolerance)
        if working is None:
            failures = int(np.searchsorted(finite, load, side="left"))
        else:
            failures = int(np.count_nonzero(values[resolved] < working[resolved]))
        p_fail = failures / n
        alpha = 1.0 - CONFIDENCE
        lower = (
            0.0 if failures == 0 else float(scipy.special.betaincinv(failures, n - failures + 1, alpha / 2))
        )
        upper = (
            1.0
            if failures == n
            else float(scipy.special.betaincinv(failures + 1, n - failures, 1 - alpha / 2))
        )
        out |= {
            "failure_probability": p_fail,
            "failure_error": math.sqrt(p_fail * (1.0 - p_fail) / n),
            "failure_interval": (lower, upper),
        }
    if reliability is not None:
        allowable = float(np.quantile(finite, 1.0 - reliability))
        out |= {
            "allowable_load": allowable,
            "allowable_interval": _order_interval(finite, 1.0 - reliability),
            "safety_factor": nominal / allowable if allowable > 0 else math.inf,
        }
    return out


def _first_order(chain: Chain, sampler: _Sampler) -> tuple[ToleranceBand, float]:
    """The tolerance band and the first-order std for this distribution and correlation."""
    s_k, s_l, _ = sampler.tolerances
    band = tolerance_band(chain, stiffness_tolerance=s_k, length_tolerance=s_l)
    (sens,) = force_sensitivities(chain, modes=1)
    variance = 0.0
    # var(e) = 1 (normal, up to the truncation) or 1/3 (uniform); the correlation of e within a
    # group is rho for normal scores and (6/pi) asin(rho/2) for the uniform copula
    for slopes, scale, rho in (
        (sens.d_stiffness * chain.joint_stiffness, s_k, sampler.correlation[0]),
        (sens.d_length * chain.link_lengths, s_l, sampler.correlation[1]),
    ):
        if sampler.distribution == "uniform":
            unit, rho = 1.0 / 3.0, (6.0 / math.pi) * math.asin(rho / 2.0)
        else:
            unit = 1.0
        total = float(slopes.sum())
        squares = float(np.dot(slopes, slopes))
        variance += unit * scale**2 * ((1.0 - rho) * squares + rho * total**2)
    return band, math.sqrt(variance)


def _compare(band: ToleranceBand, band_std: float, stats: dict[str, Any], sampler: _Sampler) -> str:
    """Say whether the first-order band describes the samples (std, mean and, for normal, the tail)."""
    if not band_std > 0:
        return "no tolerance on lengths or stiffnesses: the first-order band is the nominal value"
    mean, std = stats["mean"], stats["std"]
    ratio = std / band_std - 1.0
    shift = (mean - band.nominal) / band_std
    agree = abs(ratio) <= AGREEMENT and abs(shift) <= AGREEMENT * 2
    text = (
        f"first-order std {band_std:.6g} vs Monte Carlo {std:.6g} ({100 * ratio:+.1f} %); mean shifted "
        f"{shift:+.3f} first-order std from the nominal (a second-order effect)"
    )
    if sampler.distribution == "normal":
        # the first-order force is normal: its 0.1 % quantile against the sample's (the tail a
        # safety factor is read from, where curvature shows first)
        p = QUANTILES[0]
        linear = band.nominal + band_std * math.sqrt(2.0) * float(scipy.special.erfinv(2 * p - 1))
        sampled = stats["quantiles"][p].value
        tail = linear / sampled - 1.0
        agree &= abs(tail) <= AGREEMENT
        text += f"; {p:g} quantile first order {linear:.6g} vs {sampled:.6g} ({100 * tail:+.1f} %)"
    if agree:
        return text + f"; agrees within {100 * AGREEMENT:g} % (small tolerances, linear response)"
    why = (
        "repeated or close eigen-forces (the lowest mode switches)"
        if band.status != Status.SUCCESS
        else "the tolerances are large enough that the response is not linear in them"
    )
    return text + f"; does not agree: {why}"


# --- force-deflection bands of bent chains -----------------------------------------------------


@dataclass(frozen=True, eq=False)
class CurveBands(Outcome):
    """Quantile bands of a roller chain's force-deflection curve over its tolerances.

    Attributes
    ----------
    shortenings : (m,)
        The fixed shortenings ``dx`` (of each sample's own unloaded tip).
    nominal : (m,)
        The axial force ``-fx`` of the nominal chain's followed curve there.
    forces : (N, m)
        The axial force of every sample (``nan`` where its equilibrium was not resolved).
    quantiles : dict
        :data:`QUANTILES` -> ``(m,)`` sample quantiles of the force at each shortening.
    row_status : (N, m)
        0 where the sample's equilibrium converged with the stability index of the nominal one.
    """

    shortenings: FloatArray
    nominal: FloatArray
    forces: FloatArray
    quantiles: dict[float, FloatArray]
    row_status: NDArray[np.int8]
    status: Status = Status.SUCCESS
    message: str = "every sample resolved"

    def __repr__(self) -> str:
        """One line: sizes and the status."""
        return (
            f"CurveBands(samples={self.forces.shape[0]}, shortenings={self.shortenings.size}, "
            f"status={int(self.status)}, message={self.message!r})"
        )

    def to_rows(self) -> list[dict[str, object]]:
        """One row per shortening: dx, nominal force and the quantiles (CSV-ready)."""
        rows = []
        for j, dx in enumerate(self.shortenings):
            row: dict[str, object] = {"dx": float(dx), "nominal": float(self.nominal[j])}
            for p, band in self.quantiles.items():
                row[f"q{p:g}"] = float(band[j])
            rows.append(row)
        return rows


@dataclass(frozen=True)
class _CurveChunk:
    """Force at fixed shortenings of the samples of a chunk (picklable).

    Each sample is moved from its unloaded state through the sorted shortenings (its own
    history) by :func:`_history_ladder`; where that equilibrium is unstable or lost,
    the sample is solved from the nominal chain's equilibrium at that shortening instead (the
    stable branch the nominal curve went on to), and its history goes on from there.
    """

    sampler: _Sampler
    shortenings: FloatArray
    start_angles: FloatArray  # (m, n) the nominal chain's equilibria
    max_increment: float
    first_step: float

    def __call__(self, blocks: slice) -> tuple[FloatArray, NDArray[np.int8]]:
        forces, statuses = [], []
        for index in range(blocks.start, blocks.stop):
            lengths, stiffness, angles = self.sampler.block(index)
            rest = np.cumsum(angles, axis=1)
            x0 = np.sum(lengths * np.cos(rest), axis=1)
            y0 = np.sum(lengths * np.sin(rest), axis=1)
            rows, m = lengths.shape[0], self.shortenings.size
            force = np.full((rows, m), np.nan)
            status = np.full((rows, m), Status.UNCERTAIN, dtype=np.int8)
            current, previous, done, before = angles.copy(), angles.copy(), 0.0, 0.0
            for j in np.argsort(self.shortenings, kind="stable"):
                dx = float(self.shortenings[j])
                target = np.stack([x0 - dx, y0], axis=1)
                own = None
                for stop in _history_ladder(done, dx, self.max_increment, self.first_step):
                    held = np.stack([x0 - stop, y0], axis=1)
                    # secant predictor along the history: the turn out of the straight state is sharp
                    ratio = (stop - done) / (done - before) if done != before else 0.0
                    guess = current + ratio * (current - previous)
                    own = batch_equilibria(lengths, stiffness, angles, held, guess)
                    moved = own.row_status == 0
                    previous = np.where(moved[:, None], current, previous)
                    current = np.where(moved[:, None], own.joint_angles, current)
                    before, done = done, stop
                assert own is not None
                nominal = batch_equilibria(
                    lengths, stiffness, angles, target, np.broadcast_to(self.start_angles[j], lengths.shape)
                )
                own_ok = (own.row_status == 0) & (own.index == 0)
                nominal_ok = (nominal.row_status == 0) & (nominal.index == 0)
                ok = own_ok | nominal_ok
                chosen = np.where(own_ok[:, None], own.tip_force, nominal.tip_force)
                current = np.where(
                    own_ok[:, None],
                    own.joint_angles,
                    np.where(nominal_ok[:, None], nominal.joint_angles, current),
                )
                done = dx
                force[:, j] = np.where(ok, -chosen[:, 0], np.nan)
                status[:, j] = np.where(ok, 0, Status.UNCERTAIN)
            forces.append(force)
            statuses.append(status)
        return np.concatenate(forces), np.concatenate(statuses)


def _history_ladder(start: float, stop: float, largest: float, first: float) -> list[float]:
    """Shortenings from ``start`` to ``stop``: steps growing by :data:`LADDER_GROWTH` from ``first``.

    Steps are at most ``largest``.  A nearly straight chain turns from its stiff straight state
    into its buckled one within a shortening of the order of its imperfection squared: the
    geometric steps resolve that turn without knowing its size.
    """
    out: list[float] = []
    here = start
    sign = 1.0 if stop >= start else -1.0
    step = max(first, abs(start)) if abs(start) < largest else largest
    while abs(stop - here) > 0:
        here = here + sign * min(step, abs(stop - here))
        out.append(here)
        step = min(LADDER_GROWTH * step, largest)
    return out


def curve_bands(
    chain: Chain,
    shortenings: ArrayLike,
    *,
    stiffness_tolerance: float = 0.0,
    length_tolerance: float = 0.0,
    angle_tolerance: float = 0.0,
    distribution: Distribution = "normal",
    correlation: float | dict[str, float] = 0.0,
    samples: int = 1000,
    rng: int | np.random.Generator | None = None,
    executor: Executor | None = None,
    chunk: int | None = None,
    progress: bool = False,
) -> CurveBands:
    """Quantile bands of the axial force at fixed shortenings of a (bent) roller chain.

    ``nominal`` is the nominal chain's followed curve (:func:`stiffchain.continuation.curve`).
    Every sample follows its own history: its tip is moved from its unloaded state through the
    shortenings (of its own unloaded tip) in increments of :data:`CURVE_INCREMENT` total
    lengths, each solved by the batched Newton of
    :func:`~stiffchain.critical.batch.batch_equilibria` (all samples of a chunk at once), so a
    sample whose imperfections make it bend to the other side than the nominal chain is
    followed there.  Where a sample's own path is unstable (a straight chain past buckling, a
    path that lost stability) it is solved from the nominal equilibrium at that shortening,
    the stable branch the nominal curve went on to, and followed on from there.  A sample
    with neither a stable own nor a stable nominal-branch equilibrium is ``nan`` there and
    counted in ``row_status``.  This mimics, but is not, the branch switching of ``curve``:
    a sample near a change of branch may be followed onto another stable branch.
    """
    from stiffchain.continuation import curve

    if not isinstance(chain, Chain):
        raise InputError("chain", chain, "must be a stiffchain.Chain")
    if chain.tip != "roller" or not chain.axially_rigid:
        raise InputError("tip", chain.tip, "curve bands serve a rigid chain with its tip on a roller")
    dx = np.asarray(shortenings, dtype=float).ravel()
    if dx.size == 0 or not np.isfinite(dx).all():
        raise InputError("shortenings", shortenings, "must be a non-empty list of finite shortenings")
    sampler = _sampler(
        chain, stiffness_tolerance, length_tolerance, angle_tolerance, distribution, correlation, samples, rng
    )
    branch = curve(chain, dx_values=dx)
    nominal = np.array([-p.force[0] for p in branch.points])
    starts = np.array([p.joint_angles for p in branch.points])
    per_chunk = STREAM_BLOCK if chunk is None else chunk
    work = _CurveChunk(
        sampler, dx, starts, CURVE_INCREMENT * chain.total_length, FIRST_STEP * chain.total_length
    )
    parts = run_chunks(work, _chunks(sampler.samples, per_chunk), executor, progress)
    forces = np.concatenate([p[0] for p in parts])
    row_status = np.concatenate([p[1] for p in parts])
    with np.errstate(all="ignore"):
        quantiles = (
            {p: np.nanquantile(forces, p, axis=0) for p in QUANTILES} if np.isfinite(forces).any() else {}
        )
    bad = int(np.count_nonzero(row_status))
    status, message = Status.SUCCESS, "every sample resolved"
    if bad or branch.status != Status.SUCCESS:
        status = Status.UNCERTAIN
        message = f"{bad} of {row_status.size} sample points unresolved or on another branch"
        if branch.status != Status.SUCCESS:
            message += f"; the nominal curve: {branch.message}"
    return CurveBands(dx, nominal, forces, quantiles, row_status, status, message)
