"""Undirected weighted communication graphs (paper sec. 2.2): adjacency, degree and Laplacian.

The consensus of sec. 5 assumes an undirected (balanced) and connected graph, so that the
Laplacian ``L = D - A`` is symmetric with a single zero eigenvalue; a topology that is not
symmetric or not connected is refused with a message that says which.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.sparse.csgraph import connected_components

from encircle.errors import GraphError


class CommunicationGraph:
    """Vertices are vehicle names; ``edges`` are ``(a, b)`` or ``(a, b, weight)``.

    An undirected edge is listed once; listing ``(a, b)`` and ``(b, a)`` is allowed only with the
    same weight (anything else would make the graph directed).
    """

    def __init__(self, names: Sequence[str], edges: Sequence[Sequence]) -> None:
        self.names = list(names)
        if len(set(self.names)) != len(self.names):
            raise GraphError("graph: vehicle names must be unique")
        index = {n: i for i, n in enumerate(self.names)}
        n = len(self.names)
        a = np.zeros((n, n))
        for k, edge in enumerate(edges):
            if len(edge) not in (2, 3):
                raise GraphError(
                    f"graph.edges[{k}]: expected [a, b] or [a, b, weight], got {edge!r}"
                )
            u, v = edge[0], edge[1]
            w = float(edge[2]) if len(edge) == 3 else 1.0
            for name in (u, v):
                if name not in index:
                    raise GraphError(
                        f"graph.edges[{k}]: unknown vehicle {name!r} (vehicles: "
                        f"{', '.join(self.names)})"
                    )
            if u == v:
                raise GraphError(f"graph.edges[{k}]: a vehicle cannot link to itself ({u!r})")
            if not (w > 0 and np.isfinite(w)):
                raise GraphError(f"graph.edges[{k}]: weight must be > 0, got {w}")
            i, j = index[u], index[v]
            for p, q in ((i, j), (j, i)):
                if a[p, q] not in (0.0, w):
                    raise GraphError(
                        f"graph: not symmetric: {self.names[p]}-{self.names[q]} has weights "
                        f"{a[p, q]:g} and {w:g}"
                    )
                a[p, q] = w
        self.adjacency = a
        if n > 1:
            count, labels = connected_components(a > 0, directed=False)
            if count > 1:
                cut = [self.names[i] for i in np.flatnonzero(labels != labels[0])]
                raise GraphError(
                    f"graph: not connected: {', '.join(cut)} cannot reach {self.names[0]}"
                )

    @property
    def degree(self) -> np.ndarray:
        return np.diag(self.adjacency.sum(axis=1))

    @property
    def laplacian(self) -> np.ndarray:
        return self.degree - self.adjacency

    def neighbours(self, name: str) -> dict[str, float]:
        """In-neighbours of ``name`` with their weights (equal to out-neighbours: undirected)."""
        i = self.names.index(name)
        return {self.names[j]: float(w) for j, w in enumerate(self.adjacency[i]) if w > 0}

    @property
    def edges(self) -> list[tuple[str, str, float]]:
        n = len(self.names)
        return [
            (self.names[i], self.names[j], float(self.adjacency[i, j]))
            for i in range(n)
            for j in range(i + 1, n)
            if self.adjacency[i, j] > 0
        ]

    @classmethod
    def line(cls, names: Sequence[str]) -> CommunicationGraph:
        return cls(names, [(names[i], names[i + 1]) for i in range(len(names) - 1)])

    @classmethod
    def ring(cls, names: Sequence[str]) -> CommunicationGraph:
        n = len(names)
        edges = [(names[i], names[(i + 1) % n]) for i in range(n if n > 2 else n - 1)]
        return cls(names, edges)

    @classmethod
    def complete(cls, names: Sequence[str]) -> CommunicationGraph:
        n = len(names)
        return cls(names, [(names[i], names[j]) for i in range(n) for j in range(i + 1, n)])
