"""The viewport frames the mesh however the page's orbit controls aim the camera first.

In Voila the orbit controls first point the camera at their default target, the world origin, and
a mesh far from the origin was drawn off-centre (homer cut off at the top right). The viewport puts
the mesh's centre at the origin, so both the synced camera pose and a camera aimed at the origin
frame it; the Python-side picking (``view_projection``) must agree with what is drawn.
"""

from __future__ import annotations

import numpy as np
from falloff.engine import Mesh
from falloff.engine import selection as S
from falloff.widget.viewport import Viewport

from .geometry import MESHES
from .mouse import project


def shifted_homer(offset=(10.0, 5.0, -3.0)) -> Mesh:
    m = Mesh.load(MESHES / "homer.obj")
    return Mesh(m.vertices + np.asarray(offset), m.faces, name="homer far away")


def test_camera_aimed_at_the_origin_frames_the_mesh():
    mesh = shifted_homer()
    vp = Viewport(mesh, width=640, height=480)
    assert tuple(vp.orbit.target) == (0.0, 0.0, 0.0)
    np.testing.assert_allclose(vp.content.position, -(mesh.vertices.min(0) + mesh.vertices.max(0)) / 2)
    # what the browser draws if the orbit controls aim at their default target: look-at the origin
    eye = np.asarray(vp.camera.position, dtype=np.float64)
    view = S.look_at(eye, np.zeros(3), np.asarray(vp.camera.up, dtype=np.float64))
    proj = S.perspective(vp.fov, 640 / 480, vp.near, vp.far)
    world = mesh.vertices + np.asarray(vp.content.position)
    ndc = project(world, proj @ view)
    lo, hi = ndc.min(axis=0), ndc.max(axis=0)
    assert np.all(lo > -1) and np.all(hi < 1), (lo, hi)  # all of it in view
    np.testing.assert_allclose((lo + hi) / 2, 0.0, atol=0.08)  # and centred
    assert (hi - lo).max() > 1.2  # filling most of the view, not a speck


def test_picking_matches_the_drawn_camera():
    mesh = shifted_homer()
    vp = Viewport(mesh, width=640, height=480)
    eye = np.asarray(vp.camera.position, dtype=np.float64)
    drawn = S.perspective(vp.fov, 640 / 480, vp.near, vp.far) @ S.look_at(
        eye, np.zeros(3), np.asarray(vp.camera.up, dtype=np.float64)
    )
    world = mesh.vertices + np.asarray(vp.content.position)
    np.testing.assert_allclose(project(mesh.vertices, vp.view_projection()), project(world, drawn), atol=1e-9)
