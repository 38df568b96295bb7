"""Writing and reading a run's time series (one column per quantity, SI units in names)."""
from __future__ import annotations

import csv
from pathlib import Path
from typing import Mapping

import numpy as np


def write_series(path: str | Path, series: Mapping[str, np.ndarray]) -> Path:
    """Write ``series`` as CSV or Parquet, chosen by the file suffix."""
    path = Path(path)
    if path.suffix == '.csv':
        names = list(series)
        columns = np.column_stack([np.asarray(series[n], dtype=np.float64) for n in names])
        with path.open('w', newline='') as f:
            writer = csv.writer(f)
            writer.writerow(names)
            for row in columns:
                writer.writerow([repr(float(v)) for v in row])
    elif path.suffix == '.parquet':
        import pyarrow as pa
        import pyarrow.parquet as pq
        table = pa.table({n: np.asarray(v, dtype=np.float64) for n, v in series.items()})
        pq.write_table(table, path)
    else:
        raise ValueError(f'time series file {path} must end in .csv or .parquet')
    return path


def read_series(path: str | Path) -> dict[str, np.ndarray]:
    path = Path(path)
    if path.suffix == '.csv':
        with path.open(newline='') as f:
            reader = csv.reader(f)
            names = next(reader)
            rows = [[float(v) for v in row] for row in reader]
        data = np.array(rows, dtype=np.float64).reshape(len(rows), len(names))
        return {n: data[:, i] for i, n in enumerate(names)}
    if path.suffix == '.parquet':
        import pyarrow.parquet as pq
        table = pq.read_table(path)
        return {n: table.column(n).to_numpy() for n in table.column_names}
    raise ValueError(f'time series file {path} must end in .csv or .parquet')
