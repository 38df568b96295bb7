"""Many independent in-process runs: on a local process pool, or on a Dask cluster.

``run_specs(specs)`` flies every ``RunSpec`` with the engine and returns their summaries
in order. By default a ``ProcessPoolExecutor`` with one worker per core does it, each
worker handed batches of specs that it flies back to back (``simulate_many``: the
compiled loop where it can, ``engine.compiled``), forked after the parent has loaded the
kernels so that no worker loads them again; with
``scheduler='tcp://HOST:PORT'`` the same runs go to a Dask distributed scheduler, so a
study that outgrows one machine is pointed at a cluster unchanged. Each run is
deterministic, so both give the same numbers.
"""
from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from typing import Any, Callable, Iterable, Sequence

from fmfc_ros.graph.run_spec import RunSpec, node_parameters
from fmfc_ros.params.spec import Spec

from fmfc_ros.engine.flight import Engine, simulate, simulate_many


#: ``run_specs(jobs=...)``: local worker processes (``fmfc table/study/sweep/tune/report --jobs``).
JOBS_SPEC = Spec('jobs', 'int', 'local worker processes', low=1, high=256)


def engine_summary(spec: RunSpec) -> dict[str, Any]:
    """One engine run's summary (``fmfc simulate --json``'s keys); a picklable task."""
    return simulate(spec).summary().as_dict()


def engine_summaries(specs: Sequence[RunSpec]) -> list[dict[str, Any]]:
    """A batch of engine runs' summaries, in order; a picklable task."""
    return [result.summary().as_dict() for result in simulate_many(specs)]


def _batches(count: int, jobs: int) -> list[range]:
    """Index ranges for the workers: about four batches per worker, so that the last
    ones to finish are short and progress still moves."""
    size = max(1, -(-count // (4 * jobs)))
    return [range(i, min(i + size, count)) for i in range(0, count, size)]


def run_specs(specs: Sequence[RunSpec], scheduler: str | None = None, jobs: int | None = None,
              on_done: Callable[[int, dict[str, Any]], None] | None = None) -> list[dict[str, Any]]:
    """Summaries of ``specs`` in order; ``on_done(index, summary)`` as each finishes.
    Every spec's overrides are checked before the first run (a grid's typo raises
    ParameterError at once, not after the runs before it)."""
    specs = list(specs)
    for spec in specs:
        node_parameters(spec)
    if scheduler:
        return _run_on_dask(specs, scheduler, on_done)
    jobs = JOBS_SPEC.check(jobs, 'jobs') if jobs else min(os.cpu_count() or 1, JOBS_SPEC.high)
    results: list[dict[str, Any] | None] = [None] * len(specs)
    if jobs <= 1:
        for i, spec in enumerate(specs):
            results[i] = engine_summary(spec)
            if on_done:
                on_done(i, results[i])
        return results  # type: ignore[return-value]
    from concurrent.futures import as_completed
    Engine(RunSpec(duration_s=0.05)).run()   # the kernels loaded once, before the fork
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = {pool.submit(engine_summaries, [specs[i] for i in batch]): batch
                   for batch in _batches(len(specs), jobs)}
        for future in as_completed(futures):
            for i, summary in zip(futures[future], future.result()):
                results[i] = summary
                if on_done:
                    on_done(i, summary)
    return results  # type: ignore[return-value]


def _run_on_dask(specs: list[RunSpec], scheduler: str, on_done) -> list[dict[str, Any]]:
    try:
        from distributed import Client, as_completed
    except ImportError as exc:  # pragma: no cover - distributed is a requirement
        raise RuntimeError('running on a Dask cluster needs the distributed package') from exc
    with Client(scheduler, timeout=30) as client:
        futures = client.map(engine_summary, specs, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        results: list[dict[str, Any] | None] = [None] * len(specs)
        for future in as_completed(futures):
            i = index[future.key]
            results[i] = future.result()
            if on_done:
                on_done(i, results[i])
    return results  # type: ignore[return-value]


def mean_and_std(values: Iterable[float]) -> tuple[float, float]:
    values = list(values)
    n = len(values)
    mean = sum(values) / n
    std = (sum((v - mean) ** 2 for v in values) / (n - 1)) ** 0.5 if n > 1 else 0.0
    return mean, std
