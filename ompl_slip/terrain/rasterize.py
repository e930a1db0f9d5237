"""Triangle rasterisation on a regular raster, in numpy: the top surface of a mesh seen from above.

The rule is the one a downward ray cast through every cell centre gives, computed without one:
for each face (z up), the cell centres inside its x-y projection are enumerated from its bounding
box in cell units, tested with barycentric coordinates (a centre on an edge belongs to every face
that shares it), and given the height of the face's plane there. Where several faces cover a
centre the highest wins (the top surface of an overhang or a closed solid); centres no face covers
are holes. Faces at exactly the same height (a centre on a shared edge) resolve to the lowest
face index, so the result does not depend on the chunking. Faces with ``|n_z| <= TOL.zero`` are left out: they have no area seen from above
(they are walls: :attr:`ompl_slip.ground.MeshGround.breaks` makes the cells they touch untraversable).

Work is proportional to the number of (face, candidate cell) pairs, processed in chunks of
``chunk`` pairs so that memory stays bounded whatever the faces' sizes (two triangles over a
200 m square at 0.1 m are 8 M pairs, in eight chunks). ``benchmarks/bench_terrain.py`` measures
it against trimesh's ray casting (rtree and embree backends).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ompl_slip.tolerances import TOL

__all__ = ["DEFAULT_CHUNK", "rasterize_triangles"]

_NO_FACE = np.iinfo(np.int64).max

#: (face, cell) pairs handled at once; ~100 bytes each in flight (about 100 MB per chunk).
DEFAULT_CHUNK = 1 << 20


def rasterize_triangles(
    triangles: NDArray[np.float64],
    face_normals: NDArray[np.float64],
    origin: tuple[float, float],
    shape: tuple[int, int],
    cell_size: float,
    *,
    chunk: int = DEFAULT_CHUNK,
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Highest face under each cell centre of a raster, and its height there.

    Parameters
    ----------
    triangles : (m, 3, 3) array, m
        Face vertices, z up.
    face_normals : (m, 3) array
        Unit normals of the faces (either orientation); the height is computed on the plane
        through the first vertex with this normal, as a ray cast computes it.
    origin : (x0, y0), m
        Lower-left corner of cell (0, 0); cell ``(i, j)`` has its centre at
        ``(x0 + (j + 0.5) h, y0 + (i + 0.5) h)``.
    shape : (ny, nx)
    cell_size : float, m
    chunk : int
        (face, cell) pairs processed at once (bounds the working memory).

    Returns
    -------
    heights : (ny, nx) array, m
        NaN where no face covers the cell centre.
    face : (ny, nx) int array
        Index of the face that gives the height, -1 in holes.
    """
    tri = np.asarray(triangles, dtype=np.float64).reshape(-1, 3, 3)
    normals = np.asarray(face_normals, dtype=np.float64).reshape(-1, 3)
    ny, nx = (int(v) for v in shape)
    h = float(cell_size)
    x0, y0 = float(origin[0]), float(origin[1])
    best_z = np.full(ny * nx, -np.inf)
    best_f = np.full(ny * nx, -1, dtype=np.int64)

    faces = np.flatnonzero(np.abs(normals[:, 2]) > TOL.zero)
    # Candidate cells of each face: the centres inside its bounding box, in cell units
    # (centre of column j at u = j); a margin so that the barycentric test alone decides.
    margin = 1e-6
    u = (tri[faces, :, 0] - x0) / h - 0.5
    v = (tri[faces, :, 1] - y0) / h - 0.5
    j_lo = np.maximum(np.ceil(u.min(axis=1) - margin), 0).astype(np.int64)
    j_hi = np.minimum(np.floor(u.max(axis=1) + margin), nx - 1).astype(np.int64)
    i_lo = np.maximum(np.ceil(v.min(axis=1) - margin), 0).astype(np.int64)
    i_hi = np.minimum(np.floor(v.max(axis=1) + margin), ny - 1).astype(np.int64)
    width = np.maximum(j_hi - j_lo + 1, 0)
    counts = width * np.maximum(i_hi - i_lo + 1, 0)
    keep = counts > 0
    faces, j_lo, i_lo, width, counts = faces[keep], j_lo[keep], i_lo[keep], width[keep], counts[keep]
    ends = np.cumsum(counts)
    total = int(ends[-1]) if len(ends) else 0

    # Per face: the 2-D edge vectors for barycentric coordinates (in world units, relative to the
    # first vertex: exact enough on UTM-sized coordinates) and the plane for the height.
    a = tri[faces, 0]
    e1 = tri[faces, 1, :2] - a[:, :2]
    e2 = tri[faces, 2, :2] - a[:, :2]
    det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    n = normals[faces]
    n = np.where(n[:, 2:3] < 0.0, -n, n)
    tol = TOL.zero

    for k0 in range(0, total, chunk):
        k = np.arange(k0, min(k0 + chunk, total), dtype=np.int64)
        f = np.searchsorted(ends, k, side="right")  # index into `faces`
        local = k - (ends[f] - counts[f])
        i = i_lo[f] + local // width[f]
        j = j_lo[f] + local % width[f]
        px = x0 + (j + 0.5) * h
        py = y0 + (i + 0.5) * h
        dx = px - a[f, 0]
        dy = py - a[f, 1]
        # Barycentric coordinates (1 - s - t, s, t) of the centre in the face's x-y projection.
        inv = 1.0 / det[f]
        s = (dx * e2[f, 1] - dy * e2[f, 0]) * inv
        t = (e1[f, 0] * dy - e1[f, 1] * dx) * inv
        inside = (s > -tol) & (t > -tol) & (1.0 - s - t > -tol)
        f, i, j, dx, dy = f[inside], i[inside], j[inside], dx[inside], dy[inside]
        nf = n[f]
        z = a[f, 2] - (nf[:, 0] * dx + nf[:, 1] * dy) / nf[:, 2]
        cell = i * nx + j
        prior = best_z[cell]
        np.maximum.at(best_z, cell, z)
        now = best_z[cell]
        raised = now > prior  # the cell's top rose in this chunk: its face is chosen anew
        best_f[cell[raised]] = _NO_FACE
        top = raised & (z == now)
        np.minimum.at(best_f, cell[top], faces[f[top]])  # equal heights: the lowest face index

    best_f[best_f == _NO_FACE] = -1

    heights = np.where(best_f >= 0, best_z, np.nan)
    return heights.reshape(ny, nx), best_f.reshape(ny, nx)
