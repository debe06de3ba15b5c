"""Hand-built test geometry whose distances are known in closed form.

Every builder returns plain arrays plus the parameters a test needs to compute the exact answer
(row index, angle, ...), so expected numbers never come from the code under test.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

#: The repository's own copies of the real test meshes (credits in data/meshes/README.md).
MESHES = Path(__file__).resolve().parents[1] / "data" / "meshes"


def grid(nx: int, ny: int, width: float = 1.0, height: float = 1.0):
    """A flat (nx x ny)-vertex grid in the z = 0 plane, split into triangles along one diagonal.

    Returns vertices (nx*ny, 3), faces, and the column/row index of each vertex.
    """
    xs = np.linspace(0.0, width, nx)
    ys = np.linspace(0.0, height, ny)
    col, row = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    col, row = col.ravel(), row.ravel()
    V = np.stack([xs[col], ys[row], np.zeros(col.size)], axis=1)
    F = []
    for c in range(nx - 1):
        for r in range(ny - 1):
            a, b = c * ny + r, (c + 1) * ny + r
            F += [(a, b, b + 1), (a, b + 1, a + 1)]
    return V, np.array(F, dtype=np.int64), col, row


def strip(rows: int = 61, columns: int = 3, width: float = 0.2):
    """The patent's FIG. 5C geometry: a flat strip, y from 0 to 1 in ``rows - 1`` equal steps."""
    return grid(columns, rows, width=width, height=1.0)


def cylinder_strip(radius: float = 1.0, angle: float = np.pi, sections: int = 121, length: float = 0.3, rings: int = 4):
    """Part of a cylinder: theta in [0, angle] (``sections`` columns), z in [0, length].

    Returns vertices, faces, and the angle theta of each vertex.
    """
    th = np.linspace(0.0, angle, sections)
    zs = np.linspace(0.0, length, rings)
    i, k = np.meshgrid(np.arange(sections), np.arange(rings), indexing="ij")
    i, k = i.ravel(), k.ravel()
    V = np.stack([radius * np.cos(th[i]), radius * np.sin(th[i]), zs[k]], axis=1)
    F = []
    for a_ in range(sections - 1):
        for b_ in range(rings - 1):
            a, b = a_ * rings + b_, (a_ + 1) * rings + b_
            F += [(a, b, b + 1), (a, b + 1, a + 1)]
    return V, np.array(F, dtype=np.int64), th[i]


def thin_disk(radius: float = 1.0, thickness: float = 0.05, rings: int = 30, sectors: int = 64, rim_rows: int = 3):
    """A closed thin disk (a flat cylinder with capped faces), finely tessellated on both faces.

    Returns vertices, faces, and a label per vertex: "top", "bottom" or "rim", plus the index of
    the top and bottom centre vertices.
    """
    V = []
    labels = []
    F = []

    def cap(z: float, flip: bool, label: str) -> tuple[int, list[list[int]]]:
        centre = len(V)
        V.append((0.0, 0.0, z))
        labels.append(label)
        ring_ids = []
        for r in range(1, rings + 1):
            ids = []
            rr = radius * r / rings
            for s in range(sectors):
                t = 2 * np.pi * s / sectors
                ids.append(len(V))
                V.append((rr * np.cos(t), rr * np.sin(t), z))
                labels.append(label if r < rings else "rim")
            ring_ids.append(ids)
        for s in range(sectors):
            s2 = (s + 1) % sectors
            tri = (centre, ring_ids[0][s], ring_ids[0][s2])
            F.append(tri[::-1] if flip else tri)
        for r in range(rings - 1):
            inner, outer = ring_ids[r], ring_ids[r + 1]
            for s in range(sectors):
                s2 = (s + 1) % sectors
                for tri in ((inner[s], outer[s], outer[s2]), (inner[s], outer[s2], inner[s2])):
                    F.append(tri[::-1] if flip else tri)
        return centre, ring_ids

    top, top_rings = cap(thickness / 2, False, "top")
    bottom, bottom_rings = cap(-thickness / 2, True, "bottom")
    # the rim band: rows of vertices between the two outer rings
    prev = top_rings[-1]
    for j in range(1, rim_rows + 2):
        if j == rim_rows + 1:
            cur = bottom_rings[-1]
        else:
            z = thickness / 2 - thickness * j / (rim_rows + 1)
            cur = []
            for s in range(sectors):
                t = 2 * np.pi * s / sectors
                cur.append(len(V))
                V.append((radius * np.cos(t), radius * np.sin(t), z))
                labels.append("rim")
        for s in range(sectors):
            s2 = (s + 1) % sectors
            F.append((prev[s], cur[s], cur[s2]))
            F.append((prev[s], cur[s2], prev[s2]))
        prev = cur
    return np.array(V), np.array(F, dtype=np.int64), np.array(labels), top, bottom


def icosphere(subdivisions: int = 6):
    """A unit icosphere (trimesh's): 40,962 vertices at 6 subdivisions."""
    import trimesh

    s = trimesh.creation.icosphere(subdivisions=subdivisions)
    V = np.asarray(s.vertices, dtype=np.float64)
    V /= np.linalg.norm(V, axis=1, keepdims=True)
    return V, np.asarray(s.faces, dtype=np.int64)


def great_circle(V: np.ndarray, i: int) -> np.ndarray:
    """Exact distance on the unit sphere from vertex i to every vertex."""
    return np.arccos(np.clip(V @ V[i], -1.0, 1.0))


def point_to_polyline(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Exact planar distance from points (k, 2) to a polyline (p, 2), brute force."""
    a, b = poly[:-1], poly[1:]
    ab = b - a
    t = np.einsum("kpi,pi->kp", points[:, None, :] - a[None], ab) / np.einsum("pi,pi->p", ab, ab)
    t = np.clip(t, 0, 1)
    closest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(points[:, None, :] - closest, axis=2).min(axis=1)
