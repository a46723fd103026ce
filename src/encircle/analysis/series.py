"""The time series behind the metrics: a recorder of every vehicle's row at every record tick."""

from __future__ import annotations

import numpy as np

from encircle.records import RECORD_FIELDS, RecordEvent


class SeriesRecorder:
    """Keeps ``series[vehicle][field]`` (RECORD_FIELDS) and the pairs' separation errors."""

    def __init__(self) -> None:
        self._rows: dict[str, list[tuple[float, ...]]] = {}
        self._separations: list[tuple[float, ...]] = []

    def on_record(self, event: RecordEvent) -> None:
        for v in event.vehicles:
            self._rows.setdefault(v.name, []).append(v.row)
        if event.separations:
            self._separations.append(event.separations)

    def close(self) -> None:
        """Nothing to release."""

    def series(self) -> dict[str, dict[str, np.ndarray]]:
        return {
            name: dict(zip(RECORD_FIELDS, np.array(rows, dtype=float).T, strict=True))
            for name, rows in self._rows.items()
        }

    def separations(self, n_edges: int) -> np.ndarray:
        return np.array(self._separations, dtype=float).reshape(-1, n_edges)
