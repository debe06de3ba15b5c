"""``greville.py``: surface-metric fronts between control points, through their Greville points.

Expected distances are hand geometry: on a flat sheet a front from a straight row of sources is
a plane wave (distance = the offset of the target's Greville point); on a closed tube the two
ways round are the same length.
"""

from __future__ import annotations

import numpy as np
from falloff.engine import greville as G


def test_grid_faces_of_a_square_of_four():
    # 0 1      two counter-clockwise triangles (in the (a, b) plane) splitting the square
    # 2 3      along its 0-3 diagonal
    assert G.grid_faces(2, 2).tolist() == [[0, 2, 3], [0, 3, 1]]
    f = G.grid_faces(4, 3)
    assert f.shape == (2 * 3 * 2, 3) and f.dtype == np.int64 and f.max() == 11
    # every inner grid edge is shared by exactly two triangles
    edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert sorted(set(counts.tolist())) == [1, 2]
    assert (counts == 1).sum() == 2 * (3 + 2)  # the boundary: 10 grid edges round a 4 x 3 grid


def test_grid_mesh_keeps_a_collapsed_row():
    u, v = np.meshgrid(np.linspace(0, 1, 4), np.linspace(0, 1, 3), indexing="ij")
    pts = np.stack([u * v, v, np.zeros_like(u)], axis=-1)  # row v = 0 collapses to one point
    mesh = G.grid_mesh(pts, "fan")
    assert mesh.n_vertices == 12 and mesh.n_faces == 12 and mesh.name == "fan"
    np.testing.assert_array_equal(mesh.vertices, pts.reshape(-1, 3))


def _sheet(mu: int = 13, mv: int = 9):
    """A flat 1.2 x 0.8 sheet sampled on a grid, with control points at every third/second line."""
    x, y = np.meshgrid(np.linspace(0, 1.2, mu), np.linspace(0, 0.8, mv), indexing="ij")
    pts = np.stack([x, y, np.zeros_like(x)], axis=-1)
    iu, iv = np.arange(0, mu, 3), np.arange(0, mv, 2)  # 5 x 5 control points
    return pts, iu, iv


def test_seeds_of_neighbouring_sources_are_the_segment_between_them():
    pts, iu, iv = _sheet()
    gm = G.GrevilleMarcher(pts, iu, iv)
    nv = len(iv)
    # control points (0, 0) and (1, 0): grid rows 0..3 of column 0, start distances 0 -> 0.3
    verts, d = gm.seeds(np.array([0, nv]), np.array([0.0, 0.3]))
    xy = gm.mesh.vertices[verts][:, :2]
    order = np.argsort(xy[:, 0])
    np.testing.assert_allclose(xy[order], [[0, 0], [0.1, 0], [0.2, 0], [0.3, 0]], atol=1e-12)
    np.testing.assert_allclose(d[order], [0, 0.1, 0.2, 0.3], atol=1e-12)
    # two sources that are not neighbours on the net are two points, no segment
    verts, _ = gm.seeds(np.array([0, 2 * nv]))
    assert len(verts) == 2


def test_field_from_a_row_of_sources_is_a_plane_wave():
    pts, iu, iv = _sheet()
    gm = G.GrevilleMarcher(pts, iu, iv)
    nv = len(iv)
    row0 = np.arange(nv)  # control points (0, j): the line x = 0
    d = gm.field(row0)
    greville_x = pts[iu][:, iv][..., 0].ravel()
    np.testing.assert_allclose(d, greville_x, atol=1e-9)
    # a column of sources: the line y = 0
    d = gm.field(np.arange(len(iu)) * nv)
    np.testing.assert_allclose(d, pts[iu][:, iv][..., 1].ravel(), atol=1e-9)


def test_sparse_answers_for_the_targets_within_the_limit():
    pts, iu, iv = _sheet()
    gm = G.GrevilleMarcher(pts, iu, iv)
    nv = len(iv)
    idx, d = gm.sparse(np.arange(nv), targets=np.array([3 * nv + 1, nv, 2 * nv + 4]), limit=0.65)
    # Greville x of rows 1, 2, 3 is 0.3, 0.6, 0.9: row 3 is past the limit
    assert idx.tolist() == [nv, 2 * nv + 4]
    np.testing.assert_allclose(d, [0.3, 0.6], atol=1e-9)
    d = gm.field(np.arange(nv), limit=0.35)
    assert np.isinf(d[2 * nv :]).all() and np.isfinite(d[: 2 * nv]).all()


def test_a_closed_tube_is_welded_so_fronts_cross_its_seam():
    mu, mv = 25, 5
    a, z = np.meshgrid(np.linspace(0, 2 * np.pi, mu), np.linspace(0, 0.4, mv), indexing="ij")
    pts = np.stack([np.cos(a), np.sin(a), z], axis=-1)  # rows 0 and 24 coincide: the seam
    iu, iv = np.arange(0, mu, 3), np.arange(mv)  # 9 control rows, the last on the seam
    gm = G.GrevilleMarcher(pts, iu, iv)
    assert gm.mesh.n_vertices == (mu - 1) * mv
    nv = len(iv)
    d = gm.field(np.arange(nv)).reshape(len(iu), nv)  # sources: the seam's row 0
    np.testing.assert_allclose(d[-1], 0.0, atol=1e-12)  # its twin across the seam
    # rows 1 and 7 (grid rows 3 and 21) are the same angle either way round
    np.testing.assert_allclose(d[1], d[7], rtol=1e-9)
    chord = 2 * np.sin(np.pi / 24)  # one grid step on the unit circle
    assert 3 * chord * 0.999 < d[1].mean() < 3 * (2 * np.pi / 24) * 1.001
