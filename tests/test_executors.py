"""Executors of the studies: serial, concurrent.futures, and a real Dask LocalCluster of processes."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
import pytest

from stiffchain.critical import critical_force
from stiffchain.errors import InputError
from stiffchain.model import Chain
from stiffchain.studies import chunk_layout, dask_executor, monte_carlo, run_chunks

distributed = pytest.importorskip("distributed")
cloudpickle = pytest.importorskip("cloudpickle")
cloudpickle.register_pickle_by_value(sys.modules[__name__])  # workers cannot import this test module

pytestmark = pytest.mark.xdist_group("dask-cluster")

CHAIN = Chain.uniform(6, base_stiffness=0.0)  # a passive base joint: the reduced batched form
STUDY: dict[str, Any] = {
    "stiffness_tolerance": 0.05,
    "length_tolerance": 0.02,
    "distribution": "uniform",
    "samples": 12_000,
    "rng": 2024,
    "reliability": 0.999,
    "load": 0.97 * critical_force(CHAIN),
}


def square_sum(chunk: slice) -> int:
    return sum(i * i for i in range(chunk.start, chunk.stop))


def blas_threads(_: object) -> list[int]:
    from threadpoolctl import threadpool_info

    return [int(pool["num_threads"]) for pool in threadpool_info() if pool.get("user_api") == "blas"]


def test_chunk_layout_is_fixed_and_checked() -> None:
    assert chunk_layout(10, 4) == [slice(0, 4), slice(4, 8), slice(8, 10)]
    assert chunk_layout(0, 3) == []
    for total, per_chunk in ((-1, 3), (5, 0), (5, 1.5), (True, 2)):
        with pytest.raises(InputError):
            chunk_layout(total, per_chunk)  # type: ignore[arg-type]


def test_run_chunks_keeps_chunk_order_on_any_executor() -> None:
    chunks = chunk_layout(1000, 7)
    serial = run_chunks(square_sum, chunks)
    with ThreadPoolExecutor(3) as pool:
        assert run_chunks(square_sum, chunks, pool) == serial
    assert sum(serial) == sum(i * i for i in range(1000))
    with pytest.raises(InputError, match="submit"):
        run_chunks(square_sum, chunks, executor=object())  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def client() -> Iterator[Any]:
    with dask_executor(workers=2) as started:
        started.wait_for_workers(2, timeout=60)
        yield started


def test_two_and_one_dask_workers_equal_serial(client: Any) -> None:
    serial = monte_carlo(CHAIN, **STUDY)
    two = monte_carlo(CHAIN, executor=client, chunk=4096, **STUDY)
    assert len(client.scheduler_info()["workers"]) == 2
    assert np.array_equal(two.samples, serial.samples)
    # the same cluster down to one worker process
    workers = sorted(client.scheduler_info()["workers"])
    client.retire_workers(workers=workers[1:], close_workers=True)
    one = monte_carlo(CHAIN, executor=client, chunk=8192, **STUDY)
    assert len(client.scheduler_info()["workers"]) == 1
    assert np.array_equal(one.samples, serial.samples)
    for result in (one, two):
        assert result.to_dict()["quantiles"] == serial.to_dict()["quantiles"]
        assert result.failure_probability == serial.failure_probability
        assert result.allowable_load == serial.allowable_load


def test_workers_run_one_blas_thread(client: Any) -> None:
    for threads in run_chunks(blas_threads, [0, 1], client):
        assert threads and set(threads) == {1}


def test_joining_an_existing_scheduler(client: Any) -> None:
    with dask_executor(scheduler=client.scheduler.address) as joined:
        assert run_chunks(square_sum, chunk_layout(100, 30), joined) == run_chunks(
            square_sum, chunk_layout(100, 30)
        )


def test_unreachable_scheduler_and_bad_arguments_are_named() -> None:
    with pytest.raises(InputError, match="no Dask scheduler answered") as caught:
        with dask_executor(scheduler="tcp://127.0.0.1:9"):
            pass
    assert caught.value.argument == "scheduler"
    for keywords in (
        {},
        {"workers": 2, "scheduler": "tcp://127.0.0.1:9"},
        {"workers": 0},
        {"scheduler": " "},
    ):
        with pytest.raises(InputError), dask_executor(**keywords):
            pass


class Terminal:
    """A stand-in stderr that says it is a terminal and keeps what is written."""

    def __init__(self) -> None:
        self.text = ""

    def isatty(self) -> bool:
        return True

    def write(self, text: str) -> int:
        self.text += text
        return len(text)

    def flush(self) -> None:
        pass


def test_progress_bar_only_on_a_terminal(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    pytest.importorskip("tqdm")
    chunks = chunk_layout(50, 10)
    assert run_chunks(square_sum, chunks, progress=True) == run_chunks(square_sum, chunks)
    assert capsys.readouterr().err == ""  # captured stderr is no terminal: no bar
    terminal = Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    run_chunks(square_sum, chunks, progress=True)
    assert "/5 [" in terminal.text  # the bar, drawn on the terminal (and cleared at the end)
    terminal.text = ""
    run_chunks(square_sum, chunks, progress=False)  # --quiet
    assert terminal.text == ""
