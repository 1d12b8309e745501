"""Studies over many chains: Monte Carlo tolerance analysis, and executors for scaling out.

=====================  ==============================================================
name                   what it does
=====================  ==============================================================
``monte_carlo``        the distribution of the critical force (or any scalar) over tolerances
``curve_bands``        quantile bands of a roller chain's force at fixed shortenings
``draw_chains``        the sampled parameters ``monte_carlo`` evaluates, for one seed
``run_chunks``         a list of chunks run serially or on any ``submit``-style executor
``chunk_layout``       the fixed cut of a study into chunks
``dask_executor``      a Dask client on a local cluster or an existing scheduler
=====================  ==============================================================
"""

from __future__ import annotations

from stiffchain.studies.executors import Executor, chunk_layout, dask_executor, run_chunks
from stiffchain.studies.montecarlo import (
    CurveBands,
    MonteCarloResult,
    Quantile,
    curve_bands,
    draw_chains,
    monte_carlo,
)

__all__ = [
    "CurveBands",
    "Executor",
    "MonteCarloResult",
    "Quantile",
    "chunk_layout",
    "curve_bands",
    "dask_executor",
    "draw_chains",
    "monte_carlo",
    "run_chunks",
]
