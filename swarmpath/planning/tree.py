"""The search tree: joint configurations with a parent index, in growable arrays.

The thesis (Hobza 2015, section 4.1) keeps the tree as a matrix whose columns are
``[i, j, x1, y1, ..., xn, yn]`` (node, parent, positions). Here the same data live in
parallel arrays, with what the expansion needs per node: each MAV's heading (the
direction it flew from the parent, rad; NaN at the root), the team centroid (for the
nearest-node query), the coverage value of the configuration, and for guided descent
(:mod:`swarmpath.planning.guide`) the team's distance to its nearest goal area, which
goal that is, and how often a descent from the node gave nothing new.
"""

from __future__ import annotations

import numpy as np


class Tree:
    """Joint configurations (N, n, 2) grown from one root.

    Parameters
    ----------
    root : (n, 2) the start configuration, m
    capacity : int
        initial room, doubled whenever full.
    """

    def __init__(self, root: np.ndarray, *, capacity: int = 1024):
        root = np.asarray(root, dtype=float)
        n = root.shape[0]
        self.n = n
        self.size = 0
        self.nodes = np.empty((capacity, n, 2))
        self.parent = np.empty(capacity, dtype=np.int64)
        self.heading = np.empty((capacity, n))
        self.centroid = np.empty((capacity, 2))
        self.value = np.zeros(capacity)
        self.touches = np.zeros(capacity, dtype=bool)
        self.potential = np.full(capacity, np.inf)
        self.goal = np.zeros(capacity, dtype=np.int64)
        self.fails = np.zeros(capacity, dtype=np.int64)
        self._children: set[tuple[int, bytes]] = set()
        self.add(root[None], np.array([-1]), np.full((1, n), np.nan))

    def _grow(self, need: int) -> None:
        cap = self.nodes.shape[0]
        if self.size + need <= cap:
            return
        new = max(2 * cap, self.size + need)
        for name in ("nodes", "parent", "heading", "centroid", "value", "touches", "potential", "goal", "fails"):
            old = getattr(self, name)
            arr = np.full((new,) + old.shape[1:], np.inf if name == "potential" else 0, dtype=old.dtype)
            arr[: self.size] = old[: self.size]
            setattr(self, name, arr)

    def add(self, Q: np.ndarray, parent: np.ndarray, heading: np.ndarray) -> np.ndarray:
        """Append configurations Q (B, n, 2) with their parents (B,) and headings (B, n); their indices."""
        B = Q.shape[0]
        self._grow(B)
        idx = np.arange(self.size, self.size + B)
        self.nodes[idx] = Q
        self.parent[idx] = parent
        self.heading[idx] = heading
        self.centroid[idx] = Q.mean(axis=1)
        self.size += B
        return idx

    def is_new_child(self, parent: int, q: np.ndarray, *, record: bool = True) -> bool:
        """Whether ``parent`` has no child at configuration q (n, 2) yet; records it (unless
        ``record`` is False: a proposal that may still lose to another).

        A node's children are fixed by the candidate steps the MAVs pick, and nearby
        random points (or repeated descents) often yield the same picks: a repeat would
        add a duplicate node. The same picks give bitwise the same positions.
        """
        key = (int(parent), np.ascontiguousarray(q, dtype=float).tobytes())
        if key in self._children:
            return False
        if record:
            self._children.add(key)
        return True

    def nearest(self, P: np.ndarray) -> np.ndarray:
        """Index of the node whose team centroid is nearest to each point P (B, 2)."""
        c = self.centroid[: self.size]
        d2 = ((P[:, None, :] - c[None, :, :]) ** 2).sum(axis=-1)
        return np.argmin(d2, axis=1)

    def path_to(self, index: int) -> np.ndarray:
        """The joint path (r, n, 2) from the root to node ``index``."""
        chain = []
        i = int(index)
        while i >= 0:
            chain.append(i)
            i = int(self.parent[i])
        return self.nodes[np.array(chain[::-1])].copy()

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the nodes (N, n, 2) and parents (N,)."""
        return self.nodes[: self.size].copy(), self.parent[: self.size].copy()
