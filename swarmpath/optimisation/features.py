"""Convex pieces of the obstacle union, for smooth clearance models.

The signed distance between a MAV's segment and a convex polygon has a closed form
(:func:`segment_polygon_distance`), and a segment keeps its distance from the union of
the obstacles exactly when it keeps it from every convex piece of a decomposition. The
pieces are a constrained Delaunay triangulation of the checker's own union (so they
describe the obstacles the checker decides on), with neighbouring triangles merged
while the merge stays convex (Hertel and Mehlhorn 1983).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np
import shapely

from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.optimisation import kernels


@dataclass(frozen=True)
class ConvexPieces:
    """Convex polygons padded to K vertices, counter-clockwise.

    vertices, (P, K, 2) m; a piece with fewer vertices repeats its last one
    ends, (P, K, 2) the other end of the edge that starts at each vertex
    normals, (P, K, 2) unit outward normals of those edges (0 on padding)
    vertex_normals, (P, K, 2) unit outward bisectors at the vertices
    valid, (P, K) bool, False on padding
    """

    vertices: np.ndarray
    ends: np.ndarray
    normals: np.ndarray
    vertex_normals: np.ndarray
    valid: np.ndarray

    def __len__(self) -> int:
        return self.vertices.shape[0]


_CACHE: "weakref.WeakKeyDictionary[FeasibilityChecker, ConvexPieces]" = weakref.WeakKeyDictionary()


def convex_pieces(checker: FeasibilityChecker) -> ConvexPieces:
    """The convex decomposition of ``checker.union`` (cached per checker)."""
    found = _CACHE.get(checker)
    if found is None:
        polys = _decompose(checker.union) if checker.union is not None else []
        found = _CACHE[checker] = _pack(polys)
    return found


def _decompose(union: shapely.Geometry) -> list[np.ndarray]:
    """Convex polygons (vertex arrays, CCW) whose union is ``union``."""
    out = []
    for poly in shapely.get_parts(union):
        if not isinstance(poly, shapely.Polygon) or poly.is_empty:
            continue
        if abs(poly.convex_hull.area - poly.area) <= 1e-9 * max(poly.area, 1.0):
            out.append(poly)
            continue
        out += _merge(list(shapely.get_parts(shapely.constrained_delaunay_triangles(poly))))
    # Simplifying by 0 drops repeated and collinear vertices (no zero-length edges).
    return [np.asarray(shapely.geometry.polygon.orient(shapely.simplify(p, 0.0), 1.0).exterior.coords)[:-1] for p in out]


def _merge(pieces: list[shapely.Polygon]) -> list[shapely.Polygon]:
    """Greedily merge pieces that share an edge while the union stays convex."""
    merged = True
    while merged:
        merged = False
        for a in range(len(pieces)):
            for b in range(a + 1, len(pieces)):
                shared = pieces[a].intersection(pieces[b])
                if shared.length <= 0:
                    continue
                union = shapely.union(pieces[a], pieces[b])
                if isinstance(union, shapely.Polygon) and abs(union.convex_hull.area - union.area) <= 1e-9 * union.area:
                    pieces[a] = union
                    del pieces[b]
                    merged = True
                    break
            if merged:
                break
    return pieces


def _pack(polys: list[np.ndarray]) -> ConvexPieces:
    K = max((len(p) for p in polys), default=3)
    P = len(polys)
    V = np.zeros((P, K, 2))
    E = np.zeros((P, K, 2))
    N = np.zeros((P, K, 2))
    VN = np.zeros((P, K, 2))
    valid = np.zeros((P, K), dtype=bool)
    for k, v in enumerate(polys):
        m = len(v)
        V[k, :m], V[k, m:] = v, v[-1]
        E[k, :m], E[k, m:] = np.roll(v, -1, axis=0), v[-1]
        d = E[k, :m] - V[k, :m]
        N[k, :m] = np.stack([d[:, 1], -d[:, 0]], axis=1) / np.linalg.norm(d, axis=1, keepdims=True)
        bis = N[k, :m] + np.roll(N[k, :m], 1, axis=0)
        VN[k, :m] = bis / np.maximum(np.linalg.norm(bis, axis=1, keepdims=True), 1e-12)
        valid[k, :m] = True
    return ConvexPieces(V, E, N, VN, valid)


def segment_polygon_distance(a: np.ndarray, b: np.ndarray, V, E, N, valid) -> np.ndarray:
    """Signed distance between segments ``a -> b`` and convex polygons.

    Positive: the Euclidean distance (the closest pair is a segment end and an edge, or
    a vertex and the segment). Zero or negative: minus the depth of penetration, the
    largest separating-axis gap over the polygon's edge normals and the segment's normal
    (for convex polygons these axes decide whether the two meet).

    Parameters
    ----------
    a, b : (M, 2) segment ends, m
    V, E, N, valid : (M, K, ...) the polygons' vertices, edge ends, normals, padding mask

    Returns
    -------
    (M,) signed distances, m

    Examples
    --------
    >>> sq = np.array([[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]])
    >>> ends = np.roll(sq, -1, axis=1)
    >>> d = ends - sq
    >>> N = np.stack([d[..., 1], -d[..., 0]], axis=-1)
    >>> ok = np.ones((1, 4), dtype=bool)
    >>> segment_polygon_distance(np.array([[2.0, -1.0]]), np.array([[2.0, 2.0]]), sq, ends, N, ok)
    array([1.])
    >>> segment_polygon_distance(np.array([[0.5, -1.0]]), np.array([[0.5, 2.0]]), sq, ends, N, ok)
    array([-0.5])
    """
    f = lambda v: np.ascontiguousarray(v, dtype=float)  # noqa: E731
    return kernels.rows_distance(f(a), f(b), np.arange(len(a)), f(V), f(E), f(N), np.ascontiguousarray(valid, dtype=bool))
