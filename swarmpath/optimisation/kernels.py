"""Compiled inner loops of the 'fast' minimiser (Numba).

A round's interior-point solve takes a hundred or so Newton steps over a few hundred
small constraint rows; in NumPy each step is some two hundred array calls on short
arrays and their overhead is all the time. Here a step is a few loops over the rows.

Everything the solve touches lives here, once: the constraint features and their
Jacobians (:func:`constraints`), the objective (:func:`objective`), the guard
(:func:`guard_ok`, with the signed segment-polygon distance of
:mod:`~swarmpath.optimisation.features`), the banded Newton system and its Cholesky
factorisation, and the barrier loop itself (:func:`solve`). The models of
:mod:`~swarmpath.optimisation.model` are built in NumPy and call these for every
evaluation, so there is one implementation of each formula.

Conventions: ``P`` is a path flattened to (r n, 2) points; point ``p`` of an interior
configuration is variable pair ``2 (p - n), 2 (p - n) + 1``; ``cols`` hold those variable
indices per row, -1 for a fixed point or padding. Symmetric band matrices are stored
column by column: ``ab[j, u + i - j] = H[i, j]`` for ``i <= j`` (LAPACK's upper form,
transposed, so that the factorisation's inner loops run along memory).

Compiled functions are cached on disk (``cache=True``): the first use on a machine
compiles them (seconds), later processes load them.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_jit = numba.njit(cache=True, nogil=True)


# ---------------------------------------------------------------------------- geometry


@_jit
def _closest(px, py, ax, ay, bx, by):
    """Closest point to p on the segment a -> b, and its parameter t in [0, 1]."""
    abx, aby = bx - ax, by - ay
    t = ((px - ax) * abx + (py - ay) * aby) / max(abx * abx + aby * aby, 1e-300)
    t = min(max(t, 0.0), 1.0)
    return ax + t * abx, ay + t * aby, t


@_jit
def _unit(dx, dy, fx, fy):
    """Unit vector along d (f where d is zero) and the norm of d."""
    dn = math.sqrt(dx * dx + dy * dy)
    if dn < 1e-12:
        return fx, fy, dn
    return dx / dn, dy / dn, dn


@_jit
def gap_1(ax, ay, bx, by, V, N, valid):
    """Largest separating-axis gap between a segment and one convex polygon.

    Axes: the polygon's edge normals and the segment's normal both ways. Positive
    exactly when the two are apart, and then at most their distance; otherwise minus
    the depth of penetration.
    """
    best = -np.inf
    for j in range(V.shape[0]):
        if valid[j]:
            na = N[j, 0] * ax + N[j, 1] * ay
            nb = N[j, 0] * bx + N[j, 1] * by
            best = max(best, min(na, nb) - (N[j, 0] * V[j, 0] + N[j, 1] * V[j, 1]))
    abx, aby = bx - ax, by - ay
    length = math.sqrt(abx * abx + aby * aby)
    if length > 0:
        nx, ny = aby / length, -abx / length
        on = ax * nx + ay * ny
        hi, lo = -np.inf, np.inf
        for j in range(V.shape[0]):
            if valid[j]:
                proj = V[j, 0] * nx + V[j, 1] * ny
                hi, lo = max(hi, proj), min(lo, proj)
        best = max(best, max(on - hi, lo - on))
    return best


@_jit
def distance_1(ax, ay, bx, by, V, E, N, valid):
    """Signed distance between a segment and one convex polygon.

    Positive: the Euclidean distance (the closest pair is a segment end and an edge,
    or a vertex and the segment). Otherwise minus the depth of penetration
    (:func:`gap_1`).
    """
    best = gap_1(ax, ay, bx, by, V, N, valid)
    if best <= 0:
        return best
    dist = np.inf
    for j in range(V.shape[0]):
        if valid[j]:
            cx, cy, _ = _closest(ax, ay, V[j, 0], V[j, 1], E[j, 0], E[j, 1])
            dist = min(dist, math.hypot(ax - cx, ay - cy))
            cx, cy, _ = _closest(bx, by, V[j, 0], V[j, 1], E[j, 0], E[j, 1])
            dist = min(dist, math.hypot(bx - cx, by - cy))
            cx, cy, _ = _closest(V[j, 0], V[j, 1], ax, ay, bx, by)
            dist = min(dist, math.hypot(V[j, 0] - cx, V[j, 1] - cy))
    return dist


@_jit
def rows_distance(a, b, piece, V, E, N, valid):
    """:func:`distance_1` of each row's segment a -> b and its polygon ``piece`` of
    (V, E, N, valid)."""
    out = np.empty(a.shape[0])
    for m in range(a.shape[0]):
        p = piece[m]
        out[m] = distance_1(a[m, 0], a[m, 1], b[m, 0], b[m, 1], V[p], E[p], N[p], valid[p])
    return out


@_jit
def _pair_closest(P, pts):
    """Closest offset of a pair along a segment (points ``pts`` = i0, j0, i1, j1: the
    pair at both ends), the progress s where it occurs and the offset's change V along
    the segment. A pair in rigid motion has its minimum everywhere: the middle is a
    valid subgradient that speaks for both ends."""
    d0x, d0y = P[pts[0], 0] - P[pts[1], 0], P[pts[0], 1] - P[pts[1], 1]
    vx, vy = P[pts[2], 0] - P[pts[3], 0] - d0x, P[pts[2], 1] - P[pts[3], 1] - d0y
    vv = vx * vx + vy * vy
    s = min(max(-(d0x * vx + d0y * vy) / vv, 0.0), 1.0) if vv > 1e-18 else 0.5
    return d0x + s * vx, d0y + s * vy, s, vx, vy


@_jit
def _bend(ux, uy, dist, vx, vy, s, out):
    """Concave curvature of a distance to a moving segment, as a rank-one factor.

    ``h(D0, D1, s) = |D0 + s (D1 - D0)|`` minimised over s in [0, 1] has, at an interior
    minimiser (foot along u, ``V = D1 - D0``), the Hessian ``a a^T - b b^T`` on (D0, D1)
    (the Schur complement of the partial minimisation): ``a = [(1 - s) w; s w] / sqrt|D|``
    (w perpendicular to u) and ``b = h_xs / sqrt(h_ss)``, ``h_xs = [-u; u] + [(1 - s);
    s] Q V``, ``Q = w w^T / |D|``, ``h_ss = V^T Q V``. It has one negative eigenvalue
    lam, eigenvector v in the span of a and b; ``out`` (4,) gets ``sqrt(-lam) v``, zero
    at a clipped or undefined minimiser and at distance 0.
    """
    out[:] = 0.0
    wx, wy = -uy, ux
    sigma = wx * vx + wy * vy
    # At distance 0 (a segment through an obstacle corner, allowed without a radius) the
    # curvature is unbounded: the row keeps its linear part only.
    if not (0.0 < s < 1.0 and abs(sigma) > 1e-9 and dist > 1e-12):
        return
    root = math.sqrt(dist)
    a0, a1, a2, a3 = (1 - s) * wx / root, (1 - s) * wy / root, s * wx / root, s * wy / root
    qx, qy = sigma / dist * wx, sigma / dist * wy
    k = root / abs(sigma)
    b0, b1 = (-ux + (1 - s) * qx) * k, (-uy + (1 - s) * qy) * k
    b2, b3 = (ux + s * qx) * k, (uy + s * qy) * k
    aa = a0 * a0 + a1 * a1 + a2 * a2 + a3 * a3
    bb = b0 * b0 + b1 * b1 + b2 * b2 + b3 * b3
    ab = a0 * b0 + a1 * b1 + a2 * b2 + a3 * b3
    # Eigenvalues of diag(1, -1) [[aa, ab], [ab, bb]]; the Gram determinant by
    # Lagrange's identity, free of the cancellation of aa bb - ab^2.
    gram = ((a0 * b1 - a1 * b0) ** 2 + (a0 * b2 - a2 * b0) ** 2 + (a0 * b3 - a3 * b0) ** 2
            + (a1 * b2 - a2 * b1) ** 2 + (a1 * b3 - a3 * b1) ** 2 + (a2 * b3 - a3 * b2) ** 2)
    root_disc = math.sqrt(max((aa + bb) ** 2 - 4.0 * ab * ab, 0.0))
    lam = -gram / max(0.5 * (aa - bb + root_disc), 1e-300) if aa >= bb else 0.5 * (aa - bb - root_disc)
    c = aa - lam
    v0, v1, v2, v3 = -ab * a0 + c * b0, -ab * a1 + c * b1, -ab * a2 + c * b2, -ab * a3 + c * b3
    vn = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2 + v3 * v3)
    if vn > 0 and lam < 0:
        f = math.sqrt(-lam) / vn
        out[0], out[1], out[2], out[3] = v0 * f, v1 * f, v2 * f, v3 * f


# ---------------------------------------------------------------------------- model


@_jit
def constraints(P, cons, g, coef, curv, jac):
    """Constraint values ``g`` (shifted) and, with ``jac``, partials and curvature.

    ``cons`` = (sep (m0, 4) points i0 j0 i1 j1; rng (m1, 2); vtx (m2, 2) segment ends;
    vtx_at, vtx_out (m2, 2) the obstacle vertex and its outward bisector; edg (m3,)
    points; edg_a, edg_b, edg_out (m3, 2) the obstacle edge and its normal; limits
    (separation, range, clearance); shift (m,)). Rows come in that order. ``coef``
    (m, 4, 2): partial derivatives by the row's points; ``curv`` (m, 4, 2): the concave
    part of the row's Hessian as one rank-one factor (``-hess g <= curv curv^T``, equal
    on the concave side): range edges, and separation and obstacle corners where the
    closest point is inside the segment (:func:`_bend`); distances of points to fixed
    edges are convex.
    """
    sep, rng, vtx, vtx_at, vtx_out, edg, edg_a, edg_b, edg_out, limits, shift = cons
    bent = np.zeros(4)
    if jac:
        coef[:] = 0.0
        curv[:] = 0.0
    m = 0
    # Separation: distance from the origin to the segment of the pair's offsets.
    for q in range(sep.shape[0]):
        ex, ey, s, vx, vy = _pair_closest(P, sep[q])
        ux, uy, d = _unit(ex, ey, 1.0, 0.0)
        g[m] = d - limits[0] + shift[m]
        if jac:
            coef[m, 0, 0], coef[m, 0, 1] = (1 - s) * ux, (1 - s) * uy
            coef[m, 1, 0], coef[m, 1, 1] = -(1 - s) * ux, -(1 - s) * uy
            coef[m, 2, 0], coef[m, 2, 1] = s * ux, s * uy
            coef[m, 3, 0], coef[m, 3, 1] = -s * ux, -s * uy
            _bend(ux, uy, d, vx, vy, s, bent)
            curv[m, 0, 0], curv[m, 0, 1], curv[m, 2, 0], curv[m, 2, 1] = bent[0], bent[1], bent[2], bent[3]
            curv[m, 1, 0], curv[m, 1, 1], curv[m, 3, 0], curv[m, 3, 1] = -bent[0], -bent[1], -bent[2], -bent[3]
        m += 1
    # Range: edge lengths; limit - |e| bends down across e: -hess = w w^T / |e|.
    for q in range(rng.shape[0]):
        a, b = rng[q, 0], rng[q, 1]
        ux, uy, d = _unit(P[a, 0] - P[b, 0], P[a, 1] - P[b, 1], 0.0, 0.0)
        g[m] = limits[1] - d + shift[m]
        if jac:
            coef[m, 0, 0], coef[m, 0, 1] = -ux, -uy
            coef[m, 1, 0], coef[m, 1, 1] = ux, uy
            root = 1.0 / math.sqrt(max(d, 1e-9))
            curv[m, 0, 0], curv[m, 0, 1] = -uy * root, ux * root
            curv[m, 1, 0], curv[m, 1, 1] = uy * root, -ux * root
        m += 1
    # Obstacle vertices against MAV segments.
    for q in range(vtx.shape[0]):
        a, b = vtx[q, 0], vtx[q, 1]
        cx, cy, t = _closest(vtx_at[q, 0], vtx_at[q, 1], P[a, 0], P[a, 1], P[b, 0], P[b, 1])
        ux, uy, d = _unit(cx - vtx_at[q, 0], cy - vtx_at[q, 1], vtx_out[q, 0], vtx_out[q, 1])
        g[m] = d - limits[2] + shift[m]
        if jac:
            coef[m, 0, 0], coef[m, 0, 1] = (1 - t) * ux, (1 - t) * uy
            coef[m, 1, 0], coef[m, 1, 1] = t * ux, t * uy
            _bend(ux, uy, d, P[b, 0] - P[a, 0], P[b, 1] - P[a, 1], t, bent)
            curv[m, 0, 0], curv[m, 0, 1], curv[m, 1, 0], curv[m, 1, 1] = bent[0], bent[1], bent[2], bent[3]
        m += 1
    # Configuration positions against obstacle edges (convex: nothing to add).
    for q in range(edg.shape[0]):
        p = edg[q]
        cx, cy, _ = _closest(P[p, 0], P[p, 1], edg_a[q, 0], edg_a[q, 1], edg_b[q, 0], edg_b[q, 1])
        ux, uy, d = _unit(P[p, 0] - cx, P[p, 1] - cy, edg_out[q, 0], edg_out[q, 1])
        g[m] = d - limits[2] + shift[m]
        if jac:
            coef[m, 0, 0], coef[m, 0, 1] = ux, uy
        m += 1


@_jit
def objective(P, r, n, eps, scale, grad, blocks, derive, vmap):
    """The scaled team length ``scale sum sqrt(|d|^2 + eps^2)`` over the segments.

    With ``derive``: ``grad`` (the variables; ``vmap[p]`` is the first of point p's two,
    -1 for a fixed point) and ``blocks`` ((r - 1) n, 2, 2), each segment's Hessian
    ``scale (I - u u^T) / ell`` on the difference of its ends.
    """
    f = 0.0
    if derive:
        grad[:] = 0.0
    for k in range(r - 1):
        for i in range(n):
            p0, p1 = k * n + i, (k + 1) * n + i
            dx, dy = P[p1, 0] - P[p0, 0], P[p1, 1] - P[p0, 1]
            ell = math.sqrt(dx * dx + dy * dy + eps * eps)
            f += ell
            if derive:
                ux, uy = dx / ell, dy / ell
                v0, v1 = vmap[p0], vmap[p1]
                if v0 >= 0:  # p0 is a variable: the segment pulls it forward
                    grad[v0] -= scale * ux
                    grad[v0 + 1] -= scale * uy
                if v1 >= 0:
                    grad[v1] += scale * ux
                    grad[v1 + 1] += scale * uy
                s = k * n + i
                blocks[s, 0, 0] = scale * (1.0 - ux * ux) / ell
                blocks[s, 1, 1] = scale * (1.0 - uy * uy) / ell
                blocks[s, 0, 1] = blocks[s, 1, 0] = -scale * ux * uy / ell
    return f * scale


@_jit
def guard_ok(P, guard):
    """Whether every guarded (segment, piece) keeps its limit and every unmodelled pair
    its separation (``guard`` = (a, b, piece, limit, V, E, N, valid, sep (G, 4), sep
    squared limit)). The separating-axis gap is at most the distance: where it clears
    the limit, no distance is needed."""
    a, b, piece, limit, V, E, N, valid, sep, sep_limit2 = guard
    for q in range(a.shape[0]):
        p, ia, ib = piece[q], a[q], b[q]
        if gap_1(P[ia, 0], P[ia, 1], P[ib, 0], P[ib, 1], V[p], N[p], valid[p]) <= limit[q]:
            if not distance_1(P[ia, 0], P[ia, 1], P[ib, 0], P[ib, 1], V[p], E[p], N[p], valid[p]) > limit[q]:
                return False
    for q in range(sep.shape[0]):
        ex, ey, _, _, _ = _pair_closest(P, sep[q])
        if not ex * ex + ey * ey > sep_limit2:
            return False
    return True


# ---------------------------------------------------------------------------- Newton system


@_jit
def _cholesky_band(ab, u):
    """In-place upper Cholesky factor of a band matrix; False if not positive definite."""
    nv = ab.shape[0]
    for j in range(nv):
        s = ab[j, u]
        for k in range(max(0, j - u), j):
            s -= ab[j, u + k - j] ** 2
        if not s > 0.0:
            return False
        ajj = math.sqrt(s)
        ab[j, u] = ajj
        for i in range(j + 1, min(nv, j + u + 1)):
            s = ab[i, u + j - i]
            for k in range(max(0, i - u), j):
                s -= ab[j, u + k - j] * ab[i, u + k - i]
            ab[i, u + j - i] = s / ajj
    return True


@_jit
def _solve_band(ab, u, rhs):
    """Solve ``U^T U x = rhs`` with the factor of :func:`_cholesky_band`."""
    nv = ab.shape[0]
    y = rhs.copy()
    for i in range(nv):
        s = y[i]
        for k in range(max(0, i - u), i):
            s -= ab[i, u + k - i] * y[k]
        y[i] = s / ab[i, u]
    for i in range(nv - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, min(nv, i + u + 1)):
            s -= ab[k, u + i - k] * y[k]
        y[i] = s / ab[i, u]
    return y


@_jit
def _damped_solve(H, u, rhs, damping):
    """Solve ``(H + damping I) dx = rhs`` for the positive semi-definite band H, raising
    the damping a hundredfold while the factorisation fails."""
    diag_max = max(H[:, u].max(), 1e-12) if H.shape[0] else 1e-12
    tau = max(damping, 1e-12 * diag_max)
    for _ in range(8):
        ab = H.copy()
        ab[:, u] += tau
        if _cholesky_band(ab, u):
            return _solve_band(ab, u, rhs)
        tau *= 100.0
    return rhs / diag_max


# Sparse LDL^T (the up-looking factorisation of QDLDL, Stellato, Banjac et al. 2020, after
# Davis 2005): for teams whose band is mostly empty. The pattern is fixed for a round:
# the symbolic part (elimination tree, column counts, the rows' slots) runs once per
# solve, the numeric part once per Newton system. Matrices are the upper triangle of a
# symmetric matrix in CSC form (``Ap``, ``Ai`` sorted), already in the fill-reducing order.


@_jit
def ldl_symbolic(Ap, Ai):
    """Elimination tree and nonzeros per column of L for the upper CSC pattern (Ap, Ai):
    returns ``(etree, Lp)`` (-1 for a root; ``Lp`` the column pointers of L)."""
    nv = Ap.shape[0] - 1
    etree = np.full(nv, -1, dtype=np.int64)
    lnz = np.zeros(nv, dtype=np.int64)
    mark = np.full(nv, -1, dtype=np.int64)
    for j in range(nv):
        mark[j] = j
        for p in range(Ap[j], Ap[j + 1]):
            i = Ai[p]
            while i < j and mark[i] != j:
                if etree[i] == -1:
                    etree[i] = j
                lnz[i] += 1
                mark[i] = j
                i = etree[i]
    Lp = np.zeros(nv + 1, dtype=np.int64)
    for j in range(nv):
        Lp[j + 1] = Lp[j] + lnz[j]
    return etree, Lp


@_jit
def _ldl_factor(Ap, Ai, Ax, etree, Lp, Li, Lx, D):
    """Numeric LDL^T into (Lp, Li, Lx) and D; False unless every pivot is positive
    (then the matrix is positive definite)."""
    nv = Ap.shape[0] - 1
    y = np.zeros(nv)
    used = np.zeros(nv, dtype=np.bool_)
    nxt = Lp[:-1].copy()
    stack = np.empty(nv, dtype=np.int64)
    pattern = np.empty(nv, dtype=np.int64)
    for k in range(nv):
        # The pattern of row k of L: the etree paths from the column's entries.
        top = 0
        d = 0.0
        for p in range(Ap[k], Ap[k + 1]):
            i = Ai[p]
            if i == k:
                d = Ax[p]
                continue
            y[i] = Ax[p]
            depth = 0
            while i != -1 and i < k and not used[i]:
                used[i] = True
                stack[depth] = i
                depth += 1
                i = etree[i]
            while depth > 0:
                depth -= 1
                pattern[top] = stack[depth]
                top += 1
        for t in range(top - 1, -1, -1):
            c = pattern[t]
            yc = y[c]
            for q in range(Lp[c], nxt[c]):
                y[Li[q]] -= Lx[q] * yc
            lc = yc / D[c]
            Li[nxt[c]] = k
            Lx[nxt[c]] = lc
            nxt[c] += 1
            d -= yc * lc
            y[c] = 0.0
            used[c] = False
        if not d > 0.0:
            return False
        D[k] = d
    return True


@_jit
def _ldl_solve(Lp, Li, Lx, D, b):
    """Solve ``L D L^T x = b``."""
    x = b.copy()
    nv = x.shape[0]
    for j in range(nv):
        for q in range(Lp[j], Lp[j + 1]):
            x[Li[q]] -= Lx[q] * x[j]
    for j in range(nv):
        x[j] /= D[j]
    for j in range(nv - 1, -1, -1):
        s = x[j]
        for q in range(Lp[j], Lp[j + 1]):
            s -= Lx[q] * x[Li[q]]
        x[j] = s
    return x


@_jit
def _slot(Ap, Ai, row, col):
    """Position of entry (row, col), row <= col, in the CSC arrays (binary search)."""
    lo, hi = Ap[col], Ap[col + 1] - 1
    while lo < hi:
        mid = (lo + hi) // 2
        if Ai[mid] < row:
            lo = mid + 1
        else:
            hi = mid
    return lo


@_jit
def sparse_slots(Ap, Ai, perm_inv, cols):
    """Positions in the values array of every (a, b) coupling of the rows' columns
    ``cols`` (R, c): (R, c, c) int64, -1 where a column is fixed or padding; the
    variables map to the factorisation's order through ``perm_inv``."""
    R, c = cols.shape
    out = np.full((R, c, c), -1, dtype=np.int64)
    for q in range(R):
        for a in range(c):
            ca = cols[q, a]
            if ca < 0:
                continue
            for b in range(c):
                cb = cols[q, b]
                if cb < 0:
                    continue
                i, j = perm_inv[ca], perm_inv[cb]
                out[q, a, b] = _slot(Ap, Ai, min(i, j), max(i, j))
    return out


@_jit
def _damped_sparse(system, Hx, rhs, damping):
    """:func:`_damped_solve` for the sparse system (``system`` from
    :func:`swarmpath.optimisation.barrier.newton_system`)."""
    Ap, Ai, perm_inv, diag, etree, Lp = system[0], system[1], system[2], system[3], system[4], system[5]
    nv = rhs.shape[0]
    diag_max = 1e-12
    for j in range(nv):
        diag_max = max(diag_max, Hx[diag[j]])
    tau = max(damping, 1e-12 * diag_max)
    Li, Lx, D = np.empty(Lp[-1], dtype=np.int64), np.empty(Lp[-1]), np.empty(nv)
    b = np.empty(nv)
    for j in range(nv):
        b[perm_inv[j]] = rhs[j]
    for _ in range(8):
        ab = Hx.copy()
        for j in range(nv):
            ab[diag[j]] += tau
        if _ldl_factor(Ap, Ai, ab, etree, Lp, Li, Lx, D):
            x = _ldl_solve(Lp, Li, Lx, D, b)
            out = np.empty(nv)
            for j in range(nv):
                out[j] = x[perm_inv[j]]
            return out
        tau *= 100.0
    return rhs / diag_max


# Block-tridiagonal Cholesky, for large teams. Variables are ordered configuration by
# configuration, so the Hessian is block tridiagonal with 2n x 2n blocks (a configuration
# couples only with its neighbours). It is factorised block by block,
# ``S_c = D_c - M_{c-1}^T M_{c-1} = L_c L_c^T`` and ``M_c = L_c^{-1} E_c`` (``E_c`` couples
# configurations c and c + 1), each block operation a LAPACK/BLAS call (NumPy's, through
# Numba): about twice the flops of the sparse LDL^T on a 50-MAV round, but at the speed
# of dense matrix products instead of scattered scalar updates. ``Hb`` (2 R - 1, b, b)
# holds ``D_c`` at ``2 c`` (its upper triangle) and ``E_c`` at ``2 c + 1``.
#
# ``E_c`` is sparse (a MAV couples with itself and its near neighbours at the next
# configuration), and a column of ``L_c^{-1} E_c`` is zero above the first nonzero of the
# same column of ``E_c``. So ``M_c`` is computed and kept in panels of ``_PANEL`` columns,
# each from the first row any of its columns needs, and ``M^T M`` multiplies panels from
# the later first row of the two, its upper panels only (it is symmetric): on fields-200's
# first round (31 blocks of 400 x 400) half the multiplications of the whole blocks.

#: Rows of a triangular solve reduced at once by one matrix product.
_TRSM_ROWS = 32
#: Columns of a block's ``M_c`` per panel.
_PANEL = 32


@_jit
def block_work(R, b):
    """Work space of :func:`_damped_blocks` for R blocks of b variables: ``L`` (R, b, b),
    ``M`` in panels (R - 1, P, b, w) and each panel's first row (R - 1, P)."""
    w = min(_PANEL, max(b, 1))
    P = (b + w - 1) // w
    return np.empty((R, b, b)), np.empty((max(R - 1, 0), P, b, w)), np.zeros((max(R - 1, 0), P), dtype=np.int64)


@_jit
def _block_put(Hb, ca, cb, v):
    """Add v at (ca, cb), ca <= cb, of the block-tridiagonal matrix ``Hb``."""
    b = Hb.shape[1]
    ci, cj = ca // b, cb // b
    Hb[ci + cj, ca - ci * b, cb - cj * b] += v


@_jit
def _lower_solve(L, X, f):
    """``X <- L[f:, f:]^{-1} X`` in place for a lower triangular L (b, b) and X (b - f, w),
    rows in groups: each group is first reduced by one matrix product with the rows
    already solved."""
    m, w = X.shape
    for i0 in range(0, m, _TRSM_ROWS):
        i1 = min(i0 + _TRSM_ROWS, m)
        if i0 > 0:
            X[i0:i1] -= np.ascontiguousarray(L[f + i0:f + i1, f:f + i0]) @ X[:i0]
        for i in range(i0, i1):
            for k in range(i0, i):
                lik = L[f + i, f + k]
                for j in range(w):
                    X[i, j] -= lik * X[k, j]
            inv = 1.0 / L[f + i, f + i]
            for j in range(w):
                X[i, j] *= inv


@_jit
def _minus_gram(S, Mp, first):
    """``S -= M^T M`` for M in panels Mp (P, b, w), each zero above its first row."""
    P, b, w = Mp.shape
    for p in range(P):
        p0, p1 = p * w, min(b, (p + 1) * w)
        for q in range(p, P):
            q0, q1 = q * w, min(b, (q + 1) * w)
            g = max(first[p], first[q])
            if g >= b:
                continue
            G = Mp[p, g:].T @ Mp[q, g:]
            for i in range(p1 - p0):
                for j in range(q1 - q0):
                    S[p0 + i, q0 + j] -= G[i, j]
                    if q > p:
                        S[q0 + j, p0 + i] -= G[i, j]


@_jit
def _block_factor(Hb, tau, L, M, first):
    """The factors ``L_c``, ``M_c`` (in panels, with their first rows) of ``Hb + tau I``;
    False if it is not positive definite."""
    R, b = L.shape[0], L.shape[1]
    w = M.shape[3] if R > 1 else 1
    S = np.empty((b, b))
    for c in range(R):
        D = Hb[2 * c]
        for i in range(b):
            for j in range(i):
                S[i, j] = S[j, i] = D[j, i]
            S[i, i] = D[i, i] + tau
        if c > 0:
            _minus_gram(S, M[c - 1], first[c - 1])
        try:
            L[c] = np.linalg.cholesky(S)
        except Exception:  # not positive definite
            return False
        if c < R - 1:
            E = Hb[2 * c + 1]
            for p in range(M.shape[1]):
                p0, p1 = p * w, min(b, (p + 1) * w)
                f = b
                for j in range(p0, p1):
                    for i in range(f):
                        if E[i, j] != 0.0:
                            f = i
                            break
                first[c, p] = f
                X = np.zeros((b - f, w))
                for i in range(f, b):
                    for j in range(p0, p1):
                        X[i - f, j - p0] = E[i, j]
                _lower_solve(L[c], X, f)
                M[c, p, :f] = 0.0
                M[c, p, f:] = X
    return True


@_jit
def _block_solve(L, M, first, rhs):
    """Solve with the factors of :func:`_block_factor`: forward through the blocks with
    ``L_c`` and ``M_{c-1}^T``, then back with ``L_c^T`` and ``M_c``."""
    R, b = L.shape[0], L.shape[1]
    w = M.shape[3] if R > 1 else 1
    y = rhs.reshape(R, b).copy()
    for c in range(R):
        yc = y[c]
        if c > 0:  # minus M_{c-1}^T y_{c-1}, panel by panel from its first row
            yp = y[c - 1]
            for p in range(M.shape[1]):
                p0, p1 = p * w, min(b, (p + 1) * w)
                for i in range(first[c - 1, p], b):
                    for j in range(p1 - p0):
                        yc[p0 + j] -= M[c - 1, p, i, j] * yp[i]
        Lc = L[c]
        for i in range(b):
            s = yc[i]
            for k in range(i):
                s -= Lc[i, k] * yc[k]
            yc[i] = s / Lc[i, i]
    for c in range(R - 1, -1, -1):
        yc = y[c]
        if c < R - 1:  # minus M_c y_{c+1}
            yn = y[c + 1]
            for p in range(M.shape[1]):
                p0, p1 = p * w, min(b, (p + 1) * w)
                for i in range(first[c, p], b):
                    s = 0.0
                    for j in range(p1 - p0):
                        s += M[c, p, i, j] * yn[p0 + j]
                    yc[i] -= s
        Lc = L[c]
        for i in range(b - 1, -1, -1):  # L_c^T: row i of L_c updates the entries above
            yc[i] /= Lc[i, i]
            for k in range(i):
                yc[k] -= Lc[i, k] * yc[i]
    return y.reshape(-1)


@_jit
def _damped_blocks(Hb, rhs, damping, L, M, first):
    """:func:`_damped_solve` for the block-tridiagonal matrix ``Hb``; ``L``, ``M`` and
    ``first`` are the factors' work space (:func:`block_work`)."""
    R, b = (Hb.shape[0] + 1) // 2, Hb.shape[1]
    diag_max = 1e-12
    for c in range(R):
        for j in range(b):
            diag_max = max(diag_max, Hb[2 * c, j, j])
    tau = max(damping, 1e-12 * diag_max)
    for _ in range(8):
        if _block_factor(Hb, tau, L, M, first):
            return _block_solve(L, M, first, rhs)
        tau *= 100.0
    return rhs / diag_max


@_jit
def _jacobian_times(cols, coef, dx):
    out = np.zeros(cols.shape[0])
    for q in range(cols.shape[0]):
        s = 0.0
        for a in range(cols.shape[1]):
            if cols[q, a] >= 0:
                s += coef[q, a] * dx[cols[q, a]]
        out[q] = s
    return out


@_jit
def _phi(f, g, x, lo, hi, mu):
    s = 0.0
    for v in g:
        s += math.log(v)
    for j in range(x.shape[0]):
        s += math.log(x[j] - lo[j]) + math.log(hi[j] - x[j])
    return f - mu * s


@_jit
def _dual_step(z, dz):
    """``z + a dz`` with the largest a in (0, 1] keeping 1 % of every z."""
    a = 1.0
    for j in range(z.shape[0]):
        if dz[j] < 0:
            a = min(a, -0.99 * z[j] / dz[j])
    return z + a * dz


# ---------------------------------------------------------------------------- the solve


@_jit
def _evaluate(P, y, vmap, vpts, n, r, eps, scale, cons, guard, g, coef, curv, grad_f, blocks, derive):
    """Objective at the variables y (of the points ``vpts``, two each); constraints into
    g; with ``derive`` their derivatives (and True), else the guard's verdict."""
    for j in range(vpts.shape[0]):
        P[vpts[j], 0], P[vpts[j], 1] = y[2 * j], y[2 * j + 1]
    f = objective(P, r, n, eps, scale, grad_f, blocks, derive, vmap)
    constraints(P, cons, g, coef, curv, derive)
    return f, True if derive else guard_ok(P, guard)


@_jit
def _assemble(H, Hx, Hb, system, grad, u, x, lo, hi, mu, z, zl, zu, g, coef, curv, cols, grad_f, blocks, hess_cols):
    """The primal-dual Hessian ``J^T diag(z / g) J + z curv curv^T`` + the objective's +
    the box terms, in band storage ``H``, for a sparse ``system`` in its values ``Hx``,
    or in the blocks ``Hb`` (:func:`_damped_blocks`), whichever is not empty; and the
    barrier gradient (``coef``, ``curv`` as (m, 8) rows on ``cols``)."""
    sparse, blocked = Hx.shape[0] > 0, Hb.shape[0] > 0
    diag_at, jac_slots, hess_slots = system[3], system[6], system[7]
    if sparse:
        Hx[:] = 0.0
    elif blocked:
        Hb[:] = 0.0
    else:
        H[:] = 0.0
    for s in range(hess_cols.shape[0]):
        # [[B, -B], [-B, B]] on the segment's ends.
        B = blocks[s]
        for a in range(4):
            ca = hess_cols[s, a]
            if ca < 0:
                continue
            for b in range(4):
                cb = hess_cols[s, b]
                if cb >= ca:
                    v = B[a % 2, b % 2] if (a < 2) == (b < 2) else -B[a % 2, b % 2]
                    if sparse:
                        Hx[hess_slots[s, a, b]] += v
                    elif blocked:
                        _block_put(Hb, ca, cb, v)
                    else:
                        H[cb, u + ca - cb] += v
    grad[:] = grad_f
    idx = np.empty(8, dtype=np.int64)
    for q in range(cols.shape[0]):
        # The row's variables (fixed points and padding have none).
        k = 0
        for a in range(8):
            if cols[q, a] >= 0:
                idx[k] = a
                k += 1
        w1, w2 = z[q] / g[q], z[q]
        for i in range(k):
            a = idx[i]
            ca = cols[q, a]
            grad[ca] -= mu / g[q] * coef[q, a]
            for j in range(k):
                b = idx[j]
                cb = cols[q, b]
                if cb >= ca:
                    v = w1 * coef[q, a] * coef[q, b] + w2 * curv[q, a] * curv[q, b]
                    if sparse:
                        Hx[jac_slots[q, a, b]] += v
                    elif blocked:
                        _block_put(Hb, ca, cb, v)
                    else:
                        H[cb, u + ca - cb] += v
    diag = np.empty(x.shape[0])
    for j in range(x.shape[0]):
        s_lo, s_hi = x[j] - lo[j], hi[j] - x[j]
        if sparse:
            Hx[diag_at[j]] += zl[j] / s_lo + zu[j] / s_hi
            diag[j] = Hx[diag_at[j]]
        elif blocked:
            c, i = j // Hb.shape[1], j % Hb.shape[1]
            Hb[2 * c, i, i] += zl[j] / s_lo + zu[j] / s_hi
            diag[j] = Hb[2 * c, i, i]
        else:
            H[j, u] += zl[j] / s_lo + zu[j] / s_hi
            diag[j] = H[j, u]
        grad[j] += mu / s_hi - mu / s_lo
    # The damping's scale: the mean curvature, with the huge ones of constraints hugging
    # their limits capped so that they do not stiffen every direction.
    if x.shape[0] == 0:
        return 1.0
    return np.mean(np.minimum(diag, 100.0 * np.median(diag)))


@_jit
def _step_limit(x, dx, lo, hi, step_cap, g, change):
    """Largest step in (0, 1] staying 1 % inside the box, within the displacement cap,
    and keeping every linearised constraint at 10 % of its value."""
    alpha = 1.0
    for j in range(x.shape[0]):
        if dx[j] < 0:
            alpha = min(alpha, 0.99 * (lo[j] - x[j]) / dx[j])
        elif dx[j] > 0:
            alpha = min(alpha, 0.99 * (hi[j] - x[j]) / dx[j])
    move = 0.0
    for j in range(x.shape[0] // 2):
        move = max(move, math.hypot(dx[2 * j], dx[2 * j + 1]))
    if move * alpha > step_cap:
        alpha = step_cap / move
    for q in range(g.shape[0]):
        if change[q] < 0:
            alpha = min(alpha, 0.9 * g[q] / -change[q])
    return alpha


@_jit
def solve(P, x0, lo, hi, vmap, vpts, n, r, eps, scale, cons, guard, cols, hess_cols, u, system, blocked, mu0, mu_final,
          mu_factor, max_newton, step_cap):
    """The barrier loop of :func:`swarmpath.optimisation.barrier.solve_barrier`.

    Returns ``(x, n_newton, mu, converged, guarded, z)``. ``P`` (r n, 2) holds the fixed
    points and is used as the work buffer of the variables' points ``vpts`` (``vmap``:
    each point's first variable, -1 if fixed; configuration by configuration, the same
    MAVs free in each). Newton systems are
    block tridiagonal with ``blocked``, else banded (half-bandwidth ``u``) unless
    ``system`` holds a sparse pattern (:func:`swarmpath.optimisation.barrier.newton_system`).
    """
    nv, m = x0.shape[0], cols.shape[0]
    g, gt = np.empty(m), np.empty(m)
    coef, curv = np.zeros((m, 4, 2)), np.zeros((m, 4, 2))
    coef8, curv8 = coef.reshape(m, 8), curv.reshape(m, 8)  # views: rows on cols
    grad_f, blocks = np.zeros(nv), np.zeros((hess_cols.shape[0], 2, 2))
    sparse = system[0].shape[0] > 0
    b = nv // (r - 2) if r > 2 else 2 * n  # the variables of one configuration
    H = np.zeros((0, 1)) if sparse or blocked else np.zeros((nv, u + 1))
    Hx = np.zeros(system[1].shape[0] if sparse else 0)
    Hb = np.zeros((2 * (nv // b) - 1, b, b)) if blocked and nv else np.zeros((0, 1, 1))
    Lb, Mb, Fb = block_work((Hb.shape[0] + 1) // 2, b)  # its factors
    grad = np.zeros(nv)
    x = x0.copy()
    mu = mu0
    f, _ = _evaluate(P, x, vmap, vpts, n, r, eps, scale, cons, guard, gt, coef, curv, grad_f, blocks, False)
    phi = _phi(f, gt, x, lo, hi, mu)
    z = mu / gt
    zl, zu = mu / (x - lo), mu / (hi - x)
    lam = 1e-2  # Levenberg-Marquardt weight, in units of kappa
    have_d = have_H = False
    f_d = kappa = 0.0
    steps = 0
    while steps < max_newton:
        if not have_d:
            f_d, _ = _evaluate(P, x, vmap, vpts, n, r, eps, scale, cons, guard, g, coef, curv, grad_f, blocks, True)
            have_d, have_H = True, False
        if not have_H:
            kappa = _assemble(H, Hx, Hb, system, grad, u, x, lo, hi, mu, z, zl, zu, g, coef8, curv8, cols, grad_f, blocks, hess_cols)
            have_H = True
        if blocked:
            dx = _damped_blocks(Hb, -grad, lam * kappa, Lb, Mb, Fb)
        elif sparse:
            dx = _damped_sparse(system, Hx, -grad, lam * kappa)
        else:
            dx = _damped_solve(H, u, -grad, lam * kappa)
        steps += 1
        lin = grad @ dx
        quad = -lin - lam * kappa * (dx @ dx)  # dx^T H dx, from (H + lam I) dx = -grad
        change = _jacobian_times(cols, coef8, dx)
        alpha = first = _step_limit(x, dx, lo, hi, step_cap, g, change)
        if not -alpha * lin - 0.5 * alpha**2 * quad > mu:
            # Centred to within mu (the objective is about 1): the next weight.
            # (mu0 times powers of mu_factor lands a rounding error above mu_final.)
            if mu <= mu_final * (1.0 + 1e-9):
                return x, steps, mu, True, False, z
            mu *= mu_factor
            phi = _phi(f_d, g, x, lo, hi, mu)
            z = np.minimum(z, 1e3 * mu / g)
            zl, zu = zl * mu_factor, zu * mu_factor
            # Same point: the derivatives stand, only the system changes with mu.
            have_H = False
            continue
        accepted = False
        refused = 0
        trial = x
        phit = pred = 0.0
        for _ in range(8):
            trial = x + alpha * dx
            ft, ok = _evaluate(P, trial, vmap, vpts, n, r, eps, scale, cons, guard, gt, coef, curv, grad_f, blocks, False)
            if m and gt.min() <= 0:
                alpha *= 0.5
                continue
            if not ok:
                refused += 1
                alpha *= 0.5
                continue
            phit = _phi(ft, gt, trial, lo, hi, mu)
            pred = -alpha * lin - 0.5 * alpha**2 * quad
            accepted = phi - phit >= 0.1 * pred
            break
        if refused >= 2:
            return (trial if accepted else x), steps, mu, False, True, z
        if not accepted:
            lam *= 4.0
            continue
        if first < 0.5:
            # A constraint cut the step short: the Newton direction runs into it, a
            # more damped one turns along it.
            lam *= 2.0
        elif alpha == first and phi - phit > 0.75 * pred:
            lam = max(lam / 4.0, 1e-6)
        # Dual steps towards mu / slack along the linearised change of the slacks.
        step = alpha * dx
        z = _dual_step(z, mu / g - z - z / g * (alpha * change))
        zl = _dual_step(zl, mu / (x - lo) - zl - zl / (x - lo) * step)
        zu = _dual_step(zu, mu / (hi - x) - zu + zu / (hi - x) * step)
        x, phi, have_d = trial, phit, False
    return x, steps, mu, False, False, z
