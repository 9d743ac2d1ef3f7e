"""Brute-force oracles shared by tests: plain-Python walks the library code must agree with."""

from __future__ import annotations

from collections import deque

import numpy as np


def neighbours(F: np.ndarray, n: int) -> list[set[int]]:
    """Vertex neighbour sets of a triangle mesh with ``n`` vertices (degenerate edges left out)."""
    nb: list[set[int]] = [set() for _ in range(n)]
    for a, b, c in F:
        for i, j in ((a, b), (b, c), (c, a)):
            if i != j:
                nb[i].add(int(j))
                nb[j].add(int(i))
    return nb


def bfs_hops(F: np.ndarray, n: int, source: int) -> np.ndarray:
    """Hops from ``source`` by a plain breadth-first walk over the edges (inf: unreachable)."""
    nb = neighbours(F, n)
    hops = np.full(n, np.inf)
    hops[source] = 0
    queue = deque([source])
    while queue:
        u = queue.popleft()
        for w in nb[u]:
            if hops[w] == np.inf:
                hops[w] = hops[u] + 1
                queue.append(w)
    return hops
