"""Deploy's file mode: a team through doors and aisles one behind the other, in waves.

Where the team's shortest routes meet in a door or an aisle narrower than the team, no
waiting in step lets it through (:func:`~swarmpath.planning.deploy.coordinate` runs out of
patience or budget on generated warehouse and passages maps of 32-60 MAVs). Here each MAV
flies its own shortest route to its place, all at one speed, and they go in turn:

* *Order.* MAVs leave in the order of their distance to the formation (nearest first), and
  the first to come takes the place deepest in it (farthest from the team): a MAV never
  has to pass one that stands at its place, nor one waiting at its start for its turn
  (that one is further back).
* *Timing.* MAV k reaches the point of its route nearest the formation's entry (its cell
  nearest the team) ``k * gap`` after the first, ``gap`` = :data:`FILE_SPACING`
  ``min_separation`` (at most
  ``max_range / min_neighbors``, so a file keeps its links): where routes meet at a
  corner from two sides, two MAVs a gap apart along them keep ``gap / sqrt(2)``.
* *Waves.* A joint step advances the clock a stride, cut where any moving MAV reaches the
  next bend of its route (so every MAV flies straight pieces of its route and the file
  keeps its gaps: MAVs that stop at bends and catch up after stalled the file). The checker
  judges it; where it refuses, one batch of proposals is judged at once (the MAVs from
  each rank on wait, the MAVs up to each rank wait, each mover alone waits, half a step)
  and the feasible one that moves the team furthest is kept: the MAVs that wait keep
  their places and their turn, the clock goes on for the others.

Every step is the exact checker's (:meth:`FeasibilityChecker.is_valid_motions`); nothing
here judges a rule. Raises :class:`~swarmpath.errors.SwarmpathError` where the team stalls.
"""

from __future__ import annotations

import numpy as np

from swarmpath.errors import SwarmpathError

#: Joint steps in a row that no proposal moves before the file gives up (each a quarter of the last).
PATIENCE = 6
#: Spacing of MAVs one behind the other, in min_separation: two meeting at a corner keep 1.1 of it.
FILE_SPACING = 1.1 * np.sqrt(2)


class Routes:
    """Polylines (one per MAV) and positions at arc-length progress along them, vectorised."""

    def __init__(self, routes: list[np.ndarray]):
        m = max(len(R) for R in routes)
        self.pts = np.stack([np.vstack([R, np.repeat(R[-1:], m - len(R), axis=0)]) for R in routes])  # (n, m, 2)
        seg = np.linalg.norm(np.diff(self.pts, axis=1), axis=-1)
        self.cum = np.concatenate([np.zeros((len(routes), 1)), np.cumsum(seg, axis=1)], axis=1)  # (n, m)
        self.bends = [np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(R, axis=0), axis=1))]) for R in routes]
        self.length = self.cum[:, -1]
        self._rows = np.arange(len(routes))

    def at(self, s: np.ndarray) -> np.ndarray:
        """Positions (..., n, 2) at progress s (..., n), m along each route."""
        k = np.clip(np.sum(self.cum <= s[..., None], axis=-1) - 1, 0, self.cum.shape[1] - 2)
        a, b = self.cum[self._rows, k], self.cum[self._rows, k + 1]
        t = np.clip((s - a) / np.where(b > a, b - a, 1.0), 0.0, 1.0)[..., None]
        return (1 - t) * self.pts[self._rows, k] + t * self.pts[self._rows, k + 1]

    def next_bend(self, s: np.ndarray) -> np.ndarray:
        """Arc length of each route's next vertex beyond s (its length at the end)."""
        return np.array([c[min(np.searchsorted(c, si + 1e-9), len(c) - 1)] for si, c in zip(s, self.bends)])


class CellTree:
    """Shortest paths from the entry cell to every cell of a formation along lattice links
    (parents ``parent``, path lengths ``depth``, the cells in pre-order ``preorder``); a
    cell the links do not reach hangs straight off the entry."""

    def __init__(self, cells: np.ndarray, parent: np.ndarray, depth: np.ndarray):
        self.cells, self.parent, self.depth = cells, parent, depth
        children = [[] for _ in cells]
        for k in np.argsort(depth, kind="stable"):
            if parent[k] >= 0:
                children[parent[k]].append(int(k))
        root = int(np.flatnonzero(parent < 0)[0])
        order, todo = [], [root]
        while todo:
            k = todo.pop()
            order.append(k)
            todo += children[k][::-1]
        self.preorder = np.array(order)

    def path(self, k: int) -> np.ndarray:
        """The cells from the entry to cell k (m, 2)."""
        out = [k]
        while self.parent[out[-1]] >= 0:
            out.append(int(self.parent[out[-1]]))
        return self.cells[out[::-1]]


def neighbour_links(cells: np.ndarray, checker) -> np.ndarray:
    """(m, m) bool: lattice neighbours (cells at most 1 % beyond either's nearest
    neighbour) that the checker links (:meth:`~FeasibilityChecker.edges_among`) and a
    MAV flies straight between (:meth:`~FeasibilityChecker.mav_motions_valid`)."""
    from scipy.spatial import cKDTree

    m = len(cells)
    if m < 2:
        return np.zeros((m, m), dtype=bool)
    nearest = cKDTree(cells).query(cells, k=2)[0][:, 1]
    E = np.linalg.norm(cells[:, None] - cells[None], axis=-1)
    link = checker.edges_among(cells) & (E <= 1.01 * np.minimum(nearest[:, None], nearest[None]) + 1e-9)
    i, j = np.nonzero(np.triu(link))
    free = checker.mav_motions_valid(cells[i], cells[j])
    out = np.zeros((m, m), dtype=bool)
    out[i[free], j[free]] = out[j[free], i[free]] = True
    return out


def cell_tree(cells: np.ndarray, entry: int, checker) -> CellTree:
    """The formation's cells as a tree of shortest paths along :func:`neighbour_links` from ``entry``."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    m = len(cells)
    E = np.linalg.norm(cells[:, None] - cells[None], axis=-1)
    i, j = np.nonzero(np.triu(neighbour_links(cells, checker)))
    graph = csr_matrix((E[i, j], (i, j)), shape=(m, m))
    depth, pred = dijkstra(graph, directed=False, indices=entry, return_predecessors=True)
    far = ~np.isfinite(depth)
    depth[far], pred[far] = E[entry, far], entry
    pred[entry] = -1
    return CellTree(cells, pred.astype(int), depth)


def file_order(near: np.ndarray, tree: CellTree) -> tuple[np.ndarray, np.ndarray]:
    """(rank, cells): MAV ``rank[k]`` leaves k-th and goes to cell ``cells[k]`` (see module).

    ``near`` (n,) is each MAV's shortest-path length to the entry (ties to the lower
    index); the cells are taken in the tree's reverse pre-order, so a MAV's way there
    passes no cell taken before, and every taken cell's parent is taken or on that way.
    """
    n = len(near)
    return np.lexsort((np.arange(n), near)), tree.preorder[::-1]


def file_gap(checker) -> float:
    """The spacing of MAVs one behind the other in the file, m (see module)."""
    links = checker.min_neighbors if checker.mode == "nearest" else 1
    return float(min(FILE_SPACING * checker.min_separation, 0.95 * checker.max_range / max(1, links)))


def fly_file(routes: list[np.ndarray], rank: np.ndarray, entry: np.ndarray, checker, *, stride: float,
             patience: int = PATIENCE) -> tuple[np.ndarray, int]:
    """A feasible joint path along the routes flown in file (see module): W (r, n, 2) and the
    joint steps tried. ``rank`` is the leaving order, ``entry`` the formation's entry point."""
    R = Routes(routes)
    n = len(routes)
    gap = file_gap(checker)
    # Arc length where each route comes nearest the entry; MAV rank[k] is there at k * gap.
    reach = np.array([_nearest_arc(route, entry) for route in routes])
    t0 = np.empty(n)
    t0[rank] = np.arange(n) * gap - reach[rank]
    t0 -= t0.min()
    order = np.empty(n, dtype=int)
    order[rank] = np.arange(n)  # each MAV's place in the file
    s = np.zeros(n)
    L = R.length
    W = [R.at(s)]
    clock, rounds, stuck, step = 0.0, 0, 0, stride
    budget = 20 * (int((L.max() + t0.max()) / stride) + 1) + 40 * n * max(len(b) for b in R.bends)
    while np.any(s < L - 1e-12):
        rounds += 1
        if rounds > budget:
            raise SwarmpathError(f"deploy planner: the file reached no formation within {budget} joint steps")
        # Who moves in the clock's next stride.
        want = np.clip(clock + step - t0, 0.0, L)
        moving = want > s + 1e-12
        if not moving.any():  # everyone waits for their turn: jump to the next start
            clock = float(np.min(np.where(s < L - 1e-12, t0 + s, np.inf)))
            continue
        # The step ends where the first mover reaches the next bend of its route.
        bend = R.next_bend(s)
        dt = float(min(step, np.min(bend[moving] - s[moving] + np.maximum(t0[moving] + s[moving] - clock, 0.0))))
        target = np.maximum(np.minimum(np.clip(clock + dt - t0, 0.0, L), np.where(moving, bend, s)), s)
        q0 = W[-1]
        q1 = R.at(target)
        if checker.is_valid_motion(q0, q1):
            s, clock, stuck, step = target, clock + dt, 0, stride
            W.append(q1)
            continue
        for proposals in _waves(s, target, order):
            Q1 = R.at(proposals)
            ok = checker.is_valid_motions(np.broadcast_to(q0, Q1.shape), Q1)
            gain = np.where(ok, (proposals - s).sum(axis=1), -1.0)
            k = int(np.argmax(gain))
            if gain[k] > 1e-12:
                break
        else:
            stuck += 1
            if stuck > patience:
                raise SwarmpathError(f"deploy planner: the file stalled {np.count_nonzero(s < L - 1e-12)} MAVs "
                                     f"short of the formation")
            step /= 4  # a shorter step may pass where a longer one breaks a rule
            continue
        held = (proposals[k] < target - 1e-12) & moving
        # The waiting MAVs lose the time they waited: their turn comes that much later.
        t0 = np.where(held, clock + dt - proposals[k], t0)
        s, clock, stuck, step = proposals[k], clock + dt, 0, stride
        W.append(Q1[k])
    return np.array(W), rounds


def _nearest_arc(route: np.ndarray, point: np.ndarray) -> float:
    """Arc length along a polyline (m, 2) of its point nearest ``point``."""
    if len(route) < 2:
        return 0.0
    a, d = route[:-1], np.diff(route, axis=0)
    dd = np.einsum("ij,ij->i", d, d)
    t = np.clip(np.einsum("ij,ij->i", point - a, d) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
    k = int(np.argmin(np.linalg.norm(a + t[:, None] * d - point, axis=1)))
    return float(np.sum(np.sqrt(dd[:k])) + t[k] * np.sqrt(dd[k]))


def _waves(s: np.ndarray, target: np.ndarray, order: np.ndarray):
    """Batches of proposals (m, n) of progress for a step the checker refused, the cheap
    first (see module): half the step, the MAVs from each place in the file on wait, the
    MAVs up to each place wait; then each mover alone waits, each mover alone moves."""
    movers = np.flatnonzero(target > s + 1e-12)
    places = np.unique(order[movers])
    tail = order[None] >= places[:, None]  # (m, n): from place p on, wait
    head = order[None] <= places[:, None]
    yield np.vstack([s + 0.5 * (target - s)[None], np.where(np.vstack([tail, head]), s, target)])
    alone = movers[:, None] == np.arange(len(s))[None]
    yield np.where(np.vstack([alone, ~alone]), s, target)
