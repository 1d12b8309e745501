"""Studies over many chains: executors for scaling out (serial, concurrent.futures, Dask)."""

from __future__ import annotations

from stiffchain.studies.executors import Executor, chunk_layout, dask_executor, run_chunks

__all__ = ["Executor", "chunk_layout", "dask_executor", "run_chunks"]
