"""Studies over many chains: tolerances, sensitivity, design, parameter grids, and executors.

=======================  ==============================================================================
name                     what it does
=======================  ==============================================================================
``monte_carlo``          the distribution of the critical force (or any scalar) over tolerances
``curve_bands``          quantile bands of a roller chain's force at fixed shortenings
``draw_chains``          the sampled parameters ``monte_carlo`` evaluates, for one seed
``sobol_indices``        first-order and total Sobol indices of the critical force per parameter group
``optimize_stiffness``   the stiffness allocation with the largest critical force for a budget
``robust_stiffness``     the allocation with the largest low quantile of the force under tolerances
``sweep``                a grid of chain parameters evaluated into a table (``load_sweep``: its file)
``run_chunks``           a list of chunks run serially or on any ``submit``-style executor
``chunk_layout``         the fixed cut of a study into chunks
``dask_executor``        a Dask client on a local cluster or an existing scheduler
=======================  ==============================================================================

The names are imported on first use (PEP 562): ``stiffchain montecarlo`` does not load the
optimiser, SALib or the sweep tables it does not use.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from stiffchain.lazy import lazy_names

#: public name -> the module that defines it
_LAZY: dict[str, str] = {
    "CurveBands": "stiffchain.studies.montecarlo",
    "Executor": "stiffchain.studies.executors",
    "MonteCarloResult": "stiffchain.studies.montecarlo",
    "Quantile": "stiffchain.studies.montecarlo",
    "RobustDesign": "stiffchain.studies.design",
    "SobolIndices": "stiffchain.studies.sobol",
    "StiffnessDesign": "stiffchain.studies.design",
    "SweepSpec": "stiffchain.studies.sweep",
    "SweepTable": "stiffchain.studies.sweep",
    "chunk_layout": "stiffchain.studies.executors",
    "curve_bands": "stiffchain.studies.montecarlo",
    "dask_executor": "stiffchain.studies.executors",
    "draw_chains": "stiffchain.studies.montecarlo",
    "load_sweep": "stiffchain.studies.sweep",
    "monte_carlo": "stiffchain.studies.montecarlo",
    "optimize_stiffness": "stiffchain.studies.design",
    "robust_stiffness": "stiffchain.studies.design",
    "run_chunks": "stiffchain.studies.executors",
    "sobol_indices": "stiffchain.studies.sobol",
    "sweep": "stiffchain.studies.sweep",
}

__all__ = [
    "CurveBands",
    "Executor",
    "MonteCarloResult",
    "Quantile",
    "RobustDesign",
    "SobolIndices",
    "StiffnessDesign",
    "SweepSpec",
    "SweepTable",
    "chunk_layout",
    "curve_bands",
    "dask_executor",
    "draw_chains",
    "load_sweep",
    "monte_carlo",
    "optimize_stiffness",
    "robust_stiffness",
    "run_chunks",
    "sobol_indices",
    "sweep",
]  # the keys of _LAZY, spelled out for linters and type checkers

if TYPE_CHECKING:  # the names as type checkers and editors see them
    from stiffchain.studies.design import RobustDesign, StiffnessDesign, optimize_stiffness, robust_stiffness
    from stiffchain.studies.executors import Executor, chunk_layout, dask_executor, run_chunks
    from stiffchain.studies.montecarlo import (
        CurveBands,
        MonteCarloResult,
        Quantile,
        curve_bands,
        draw_chains,
        monte_carlo,
    )
    from stiffchain.studies.sobol import SobolIndices, sobol_indices
    from stiffchain.studies.sweep import SweepSpec, SweepTable, load_sweep, sweep


__getattr__, __dir__ = lazy_names(__name__, _LAZY)
