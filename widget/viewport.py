"""The 3D viewport: a lit, vertex-colored pythreejs mesh with an orbit camera and mouse pickers.

Besides the mesh, the camera carries an invisible *screen plane* that exactly covers the view;
pickers on it report where the mouse is in normalized device coordinates (its hit ``uv``) even
off the mesh, which is what the marquee and lasso need. Mouse-down / move / up / leave pickers on
the plane give the editor the button state (a pythreejs ``Picker`` only
reports hits, never button state); the editor ray casts the surface hit itself in Python
(:func:`falloff.engine.selection.pick`) through the synced camera.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import pythreejs as p3
from falloff.engine import selection
from falloff.engine.lod import level_of_detail, vertex_normals

if TYPE_CHECKING:
    from falloff.engine import Mesh

#: The screen plane is this many times larger than the view, so every mouse position hits it.
PLANE_OVERSIZE = 2.0
BACKGROUND = "#eef0f3"
#: Most triangles drawn by default. Without a GPU (WebGL on the CPU) a frame costs about its
#: triangle count (ogre's 124k: ~100 ms; a 655k-vertex sphere's 1.3M: 0.5-1 s), and at a few
#: hundred thousand most are below a pixel. Larger meshes are drawn with a level of detail.
DRAW_FACES = 250_000


def _quat_look(eye: np.ndarray, target: np.ndarray, up: np.ndarray) -> list[float]:
    """Quaternion (x, y, z, w) of a camera at ``eye`` looking at ``target`` (three.js lookAt)."""
    view = selection.look_at(eye, target, up)
    r = view[:3, :3].T  # camera -> world rotation: columns are the camera axes
    tr = np.trace(r)
    if tr > 0:
        s = 0.5 / math.sqrt(tr + 1.0)
        w, x, y, z = 0.25 / s, (r[2, 1] - r[1, 2]) * s, (r[0, 2] - r[2, 0]) * s, (r[1, 0] - r[0, 1]) * s
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        w, x, y, z = (r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        w, x, y, z = (r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        w, x, y, z = (r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s
    return [float(x), float(y), float(z), float(w)]


def _rotation_from_quat(q: Any) -> np.ndarray:
    x, y, z, w = (float(c) for c in q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


class Viewport:
    """pythreejs scene, camera, controls and pickers for one mesh.

    Parameters
    ----------
    mesh : Mesh
        The rest mesh (positions, faces, normals).
    width, height : int
        Canvas size in pixels.
    max_faces : int or None
        Draw at most about this many triangles (:func:`falloff.engine.lod.level_of_detail`: a
        subset of the mesh's own vertices); None draws every face. Picking, painting and the
        weights always use the whole mesh.
    """

    def __init__(
        self,
        mesh: Mesh,
        width: int = 660,
        height: int = 520,
        antialias: bool = False,
        view: Any = (0.0, 0.0, 1.0),
        max_faces: int | None = DRAW_FACES,
    ) -> None:
        self.mesh = mesh
        v = np.asarray(view, dtype=np.float64).reshape(3)
        if not np.isfinite(v).all() or np.linalg.norm(v) == 0:
            raise ValueError("view must be a non-zero direction (x, y, z) from the mesh towards the camera")
        self.view = v / np.linalg.norm(v)
        self.width, self.height = int(width), int(height)
        n = mesh.n_vertices
        #: what is drawn: the whole mesh, or a level of detail over a subset of its vertices
        self.lod = level_of_detail(mesh, max_faces)
        self._drawn = self.lod.vertices if self.lod.reduced else None
        self.position_attr = p3.BufferAttribute(array=self._take(mesh.vertices).astype(np.float32))
        self.normal_attr = p3.BufferAttribute(array=self._take(mesh.vertex_normals).astype(np.float32))
        # colors travel as normalized bytes: a quarter of float32's size on every recolor
        self.last_colors = np.full((n, 3), 0.8, dtype=np.float32)
        self.colors_sent = 0
        k = len(self.lod.vertices)
        self.color_attr = p3.BufferAttribute(array=np.full((k, 3), 204, dtype=np.uint8), normalized=True)
        index = p3.BufferAttribute(array=np.asarray(self.lod.faces, dtype=np.uint32).ravel())
        self.geometry = p3.BufferGeometry(
            attributes={
                "position": self.position_attr,
                "normal": self.normal_attr,
                "color": self.color_attr,
                "index": index,
            }
        )
        self.material = p3.MeshPhongMaterial(
            vertexColors="VertexColors",
            side="DoubleSide",
            shininess=18,
            specular="#1c1c1c",
            flatShading=False,
        )
        self.surface = p3.Mesh(geometry=self.geometry, material=self.material, name="surface")
        self.wire_material = p3.MeshBasicMaterial(
            wireframe=True, color="#1a1a1a", transparent=True, opacity=0.22, depthWrite=False
        )
        self.wireframe = p3.Mesh(geometry=self.geometry, material=self.wire_material, visible=False, name="wire")
        # a translucent marker for the sphere / box primitive
        self.marker_material = p3.MeshBasicMaterial(
            color="#202020", wireframe=True, transparent=True, opacity=0.22, depthWrite=False
        )
        self.marker = p3.Mesh(
            geometry=p3.SphereBufferGeometry(radius=1.0, widthSegments=16, heightSegments=8),
            material=self.marker_material,
            visible=False,
        )

        # the vertex under the mouse (the hover readout's), drawn on top of the mesh
        self.hover_marker = p3.Mesh(
            geometry=p3.SphereBufferGeometry(radius=1.0, widthSegments=10, heightSegments=6),
            material=p3.MeshBasicMaterial(color="#0b5cad", depthTest=False, transparent=True, opacity=0.9),
            visible=False,
            name="hover",
        )
        # the active deformer's control in the deformed display (drawn on top of the mesh)
        self.control_marker = p3.Mesh(
            geometry=p3.OctahedronGeometry(radius=1.0),
            material=p3.MeshBasicMaterial(color="#d62728", depthTest=False, transparent=True, opacity=0.85),
            visible=False,
            name="control",
        )
        scale = float(mesh.scale) if mesh.scale > 0 else 1.0
        self.scale = scale
        self.center = np.asarray(mesh.vertices.min(axis=0) + mesh.vertices.max(axis=0), dtype=np.float64) / 2
        self.fov = 35.0
        self.near, self.far = scale * 0.01, scale * 50.0
        self.camera = p3.PerspectiveCamera(
            fov=self.fov,
            aspect=self.width / self.height,
            near=self.near,
            far=self.far,
        )
        key = p3.DirectionalLight(color="white", intensity=0.55, position=[0.5, 1.0, 1.0])
        # the screen plane: camera child, just beyond the near plane, covering the view
        d = self.near * 2.0
        self.plane_distance = d
        self.screen_plane = p3.Mesh(
            geometry=self._plane_geometry(),
            material=p3.MeshBasicMaterial(visible=False, side="DoubleSide"),
            position=[0.0, 0.0, -d],
            name="screen",
        )
        # marquee / lasso outline, drawn on a plane just in front of the screen plane
        self.outline_attr = p3.BufferAttribute(array=np.zeros((2, 3), dtype=np.float32))
        self.outline = p3.Line(
            geometry=p3.BufferGeometry(attributes={"position": self.outline_attr}),
            material=p3.LineBasicMaterial(color="#1565c0", linewidth=2, depthTest=False),
            visible=False,
        )
        self.camera.children = [key, self.screen_plane, self.outline]
        # The mesh sits in a group moved by -center, so the orbit pivot is the world origin: in Voila the
        # orbit controls first aim the camera at their default target (the origin) and the mesh was drawn
        # off-centre; with the pivot at the origin that first aim already frames it.
        self.content = p3.Group(
            children=[self.surface, self.wireframe, self.marker, self.hover_marker, self.control_marker],
            position=(-self.center).tolist(),
        )
        self.scene = p3.Scene(
            children=[
                self.content,
                self.camera,
                p3.AmbientLight(color="#ffffff", intensity=0.45),
                p3.DirectionalLight(color="#ffffff", intensity=0.25, position=[-1.0, 0.5, -1.0]),
            ],
            background=BACKGROUND,
        )
        self.orbit = p3.OrbitControls(controlling=self.camera, target=[0.0, 0.0, 0.0])
        self.screen_down = p3.Picker(controlling=self.screen_plane, event="mousedown")
        self.screen_move = p3.Picker(controlling=self.screen_plane, event="mousemove")
        self.screen_up = p3.Picker(controlling=self.screen_plane, event="mouseup")
        self.screen_leave = p3.Picker(controlling=self.screen_plane, event="mouseleave")
        self.renderer = p3.Renderer(
            camera=self.camera,
            scene=self.scene,
            controls=[self.orbit, self.screen_down, self.screen_move, self.screen_up, self.screen_leave],
            width=self.width,
            height=self.height,
            # Off by default: where WebGL runs on the CPU (no GPU: cloud hubs, CI) multisampling
            # doubles every frame (ogre, SwiftShader: press -> recoloured frame 287 ms with it, 126 without).
            antialias=antialias,
        )
        self.renderer.add_class("falloff-viewport")
        self.renderer.layout.width = f"{self.width + 2}px"  # the canvas plus its border, no gutter
        self.renderer.layout.height = f"{self.height + 2}px"
        self.reset_view()

    def _plane_geometry(self) -> p3.PlaneBufferGeometry:
        h = 2.0 * self.plane_distance * math.tan(math.radians(self.fov) / 2.0) * PLANE_OVERSIZE
        return p3.PlaneBufferGeometry(width=h * self.width / self.height, height=h)

    def resize(self, width: int, height: int) -> None:
        """Resize the canvas (the camera's aspect and the screen plane follow)."""
        w, h = max(200, int(width)), max(160, int(height))
        if (w, h) == (self.width, self.height):
            return
        self.width, self.height = w, h
        self.camera.aspect = w / h
        self.screen_plane.geometry = self._plane_geometry()
        with self.renderer.hold_sync():
            self.renderer.width, self.renderer.height = w, h
        self.renderer.layout.width = f"{w + 2}px"
        self.renderer.layout.height = f"{h + 2}px"

    # ------------------------------------------------------------------ camera
    def reset_view(self) -> None:
        """Frame the whole mesh, seen from the ``view`` direction with +Y up (+Z up seen from above)."""
        back = self.view
        up = np.array([0.0, 1.0, 0.0]) if abs(back[1]) < 0.99 else np.array([0.0, 0.0, -1.0])
        self._look(back, up, self.mesh.vertices)

    def frame(self, points: Any) -> None:
        """Frame ``points`` ((k, 3), mesh coordinates) from the current view direction (the F key)."""
        eye = np.asarray(self.camera.position, dtype=np.float64)
        target = np.asarray(self.orbit.target, dtype=np.float64)
        back = eye - target
        if np.linalg.norm(back) == 0:
            back = self.view
        rot = _rotation_from_quat(self.camera.quaternion)
        self._look(back / np.linalg.norm(back), rot[:, 1], np.asarray(points, dtype=np.float64))

    def _look(self, back: np.ndarray, up: np.ndarray, points: np.ndarray) -> None:
        right = np.cross(up, back)
        right /= np.linalg.norm(right)
        up = np.cross(back, right)
        lo, hi = points.min(axis=0), points.max(axis=0)
        target = (lo + hi) / 2 - self.center  # world coordinates: the mesh's centre is the origin
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        rel = corners - (lo + hi) / 2
        t = math.tan(math.radians(self.fov) / 2.0)
        aspect = self.width / self.height
        # the distance at which every bounding-box corner is inside the frustum, with a margin
        depth = rel @ back
        need = np.maximum(np.abs(rel @ up) / t, np.abs(rel @ right) / (t * aspect)) * 1.12
        dist = max(float(np.max(depth + need)), self.near * 4)
        eye = target + back * dist
        with self.camera.hold_sync():
            self.camera.position = eye.tolist()
            self.camera.quaternion = _quat_look(eye, target, up)
            self.camera.up = up.tolist()
        self.orbit.target = target.tolist()

    def view_projection(self) -> np.ndarray:
        """The camera's projection @ view matrix for mesh coordinates (from the last synced camera pose)."""
        rot = _rotation_from_quat(self.camera.quaternion)
        eye = np.asarray(self.camera.position, dtype=np.float64)
        view = np.eye(4)
        view[:3, :3] = rot.T
        view[:3, 3] = -rot.T @ eye
        to_world = np.eye(4)  # mesh coordinates -> world (the content group's offset)
        to_world[:3, 3] = -self.center
        proj = selection.perspective(self.fov, self.width / self.height, self.near, self.far)
        return proj @ view @ to_world

    def uv_to_ndc(self, uv: Any) -> np.ndarray:
        """Screen-plane hit uv -> normalized device coordinates."""
        u, v = (float(c) for c in uv)
        return np.array([(2.0 * u - 1.0) * PLANE_OVERSIZE, (2.0 * v - 1.0) * PLANE_OVERSIZE])

    def ndc_to_pixels(self, ndc: Any) -> np.ndarray:
        """NDC -> canvas pixel coordinates (x right, y down)."""
        p = np.asarray(ndc, dtype=np.float64).reshape(-1, 2)
        return np.c_[(p[:, 0] + 1) * 0.5 * self.width, (1 - p[:, 1]) * 0.5 * self.height]

    # ------------------------------------------------------------------ drawing
    def _take(self, per_vertex: np.ndarray) -> np.ndarray:
        """The rows of a per-vertex (n, ...) array that are drawn."""
        a = np.asarray(per_vertex)
        return a if self._drawn is None else a[self._drawn]

    def set_colors(self, rgb: np.ndarray) -> bool:
        """Recolor the mesh with (n, 3) RGB in [0, 1] (a whole new array: in-place edits do not sync).

        Colours travel as bytes (3 per drawn vertex, a quarter of float32), and not at all when
        they did not change (a dab that changed nothing, a redraw after a hidden deformer's edit).
        Returns True when new colours were sent.
        """
        rgb = np.asarray(rgb, dtype=np.float32)
        self.last_colors = rgb
        data = np.ascontiguousarray(np.clip(np.rint(self._take(rgb) * 255.0), 0, 255).astype(np.uint8))
        if np.array_equal(data, self.color_attr.array):
            return False
        self.color_attr.array = data
        self.colors_sent += 1
        return True

    def set_positions(self, positions: np.ndarray | None) -> None:
        """Move the vertices to (n, 3) ``positions`` (the deformed display; None: the rest mesh).

        The normals are those of the drawn surface (:func:`falloff.engine.lod.vertex_normals`);
        positions and normals go in one message.
        """
        if positions is None:
            pos, normals = self._take(self.mesh.vertices), self._take(self.mesh.vertex_normals)
        else:
            pos = self._take(positions)
            normals = vertex_normals(pos, self.lod.faces)
        with self.geometry.hold_sync():
            self.position_attr.array = np.ascontiguousarray(pos, dtype=np.float32)
            self.normal_attr.array = np.ascontiguousarray(normals, dtype=np.float32)

    def set_outline(self, ndc_points: np.ndarray | None, closed: bool = True) -> None:
        """Draw a marquee / lasso outline given in NDC (None hides it)."""
        if ndc_points is None or len(ndc_points) < 2:
            self.outline.visible = False
            return
        pts = np.asarray(ndc_points, dtype=np.float64)
        if closed:
            pts = np.vstack([pts, pts[:1]])
        d = self.plane_distance * 0.999
        half_h = d * math.tan(math.radians(self.fov) / 2.0)
        half_w = half_h * self.width / self.height
        xyz = np.c_[pts[:, 0] * half_w, pts[:, 1] * half_h, np.full(len(pts), -d)]
        self.outline_attr.array = xyz.astype(np.float32)
        self.outline.visible = True

    def show_marker(self, kind: str | None, center: Any = None, size: float = 1.0, locked: bool = False) -> None:
        """Show the brush / primitive marker ("sphere" or "box") at ``center`` (None hides it).

        ``locked``: the deformer cannot be painted; the marker turns a solid red.
        """
        if kind is None:
            if self.marker.visible:
                self.marker.visible = False
            return
        self.set_marker_locked(locked)
        want = p3.BoxBufferGeometry if kind == "box" else p3.SphereBufferGeometry
        if type(self.marker.geometry) is not want:  # a new geometry widget only when the kind changes
            if kind == "box":
                self.marker.geometry = p3.BoxBufferGeometry(width=2.0, height=2.0, depth=2.0)
            else:
                self.marker.geometry = p3.SphereBufferGeometry(radius=1.0, widthSegments=16, heightSegments=8)
        with self.marker.hold_sync():
            self.marker.position = [float(c) for c in center]
            self.marker.scale = [float(size)] * 3
            self.marker.visible = True

    def set_marker_locked(self, locked: bool) -> None:
        """A solid red marker over a locked deformer, the usual faint wire sphere otherwise."""
        color, opacity = ("#d00000", 0.55) if locked else ("#202020", 0.22)
        if self.marker_material.color != color:
            with self.marker_material.hold_sync():
                self.marker_material.color = color
                self.marker_material.opacity = opacity
                self.marker_material.wireframe = not locked

    def show_hover(self, position: Any | None) -> None:
        """Highlight the hovered vertex (None hides the highlight)."""
        if position is None:
            if self.hover_marker.visible:
                self.hover_marker.visible = False
            return
        with self.hover_marker.hold_sync():
            self.hover_marker.position = [float(c) for c in position]
            self.hover_marker.scale = [self.scale * 0.006] * 3
            self.hover_marker.visible = True

    def show_control(self, position: Any | None) -> None:
        """Mark a control's current position (None hides the mark)."""
        if position is None:
            if self.control_marker.visible:
                self.control_marker.visible = False
            return
        with self.control_marker.hold_sync():
            self.control_marker.position = [float(c) for c in position]
            self.control_marker.scale = [self.scale * 0.012] * 3
            self.control_marker.visible = True

    def set_wireframe(self, on: bool) -> None:
        """Show (True) or hide the wireframe overlay."""
        self.wireframe.visible = bool(on)

    def set_orbit(self, enabled: bool) -> None:
        """Orbit mode (True) or paint mode (False: an orbit drag can never paint)."""
        self.orbit.enabled = bool(enabled)
