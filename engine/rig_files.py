"""The Rig's files: its record, the project file, the exports and the weight import (a mixin of the Rig).

The readers and writers live in :mod:`falloff.engine.io` and take records, arrays and names, never
a Rig: these methods hand them :meth:`RigFiles.to_record`, the skin mesh and weights
(:mod:`falloff.engine.skinning`) and the joints, and :meth:`RigFiles.from_record` is the one way
back from a record to a rig (project files, bake, transfer). The Rig (:mod:`falloff.engine.rig`)
inherits them so that ``rig.save``, ``Rig.open`` and ``rig.export_*`` are where users look.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

import numpy as np

from .deformer import Deformer
from .errors import FalloffError, ProjectFileError, RigError, qclip
from .io.gltf import write_gltf
from .io.html import write_html
from .io.project import read_record, write_record
from .io.usd import write_usda
from .io.weightfiles import read_weights, weights_format, write_weights
from .mesh import Mesh
from .record import DeformerRecord, RigRecord
from .skinning import joint_matrices, joint_pivots, skin_mesh

if TYPE_CHECKING:
    from .rig import Rig

__all__ = ["RigFiles"]


class RigFiles:
    """A rig to and from records, project files and exports.

    A mixin: the Rig provides ``model``, ``mesh``, ``names``, ``deformers``, ``weights``,
    ``raw_weights``, ``transaction``, ``add`` and its entries.
    """

    # ------------------------------------------------------------------ files
    def to_record(self, *, weights: bool = True) -> RigRecord:
        """This rig as plain data (what the project file and bake staging write).

        Parameters
        ----------
        weights : bool
            Include each deformer's raw weights, (n_points,) with its fingerprint, and the
            blended (n_points, n_deformers) matrix. Without them nothing is computed.

        Returns
        -------
        RigRecord
            The deformers are this rig's own objects (not copies): write the record, or copy them
            before giving them to another rig.
        """
        raw = self.raw_weights() if weights else None
        records = tuple(
            DeformerRecord(
                e.deformer,
                e.color,
                e.hidden,
                e.locked,
                None if raw is None else raw[:, j],
                None if raw is None else e.deformer.fingerprint(),
            )
            for j, e in enumerate(self._entries)
        )
        blended = None if raw is None else self._blended(raw)
        return RigRecord(self.model, self._blend, records, blended)

    @classmethod
    def from_record(cls, record: RigRecord, *, source: str | None = None) -> Rig:
        """The one way to build a rig from stored parts (project files, bake, transfer).

        The deformers are added in one step with no undo history; weights that come with a
        fingerprint still equal to the deformer's, finite and within [0, 1], seed the cache so
        nothing is recomputed.

        Parameters
        ----------
        record : RigRecord
        source : str, optional
            The file the record came from: a deformer that cannot be added (say, a duplicate
            name) then raises :class:`ProjectFileError` naming it.

        Returns
        -------
        Rig
        """
        rig = cls(record.model, blend=record.blend)
        with rig._paused_history(), rig.transaction("open"):  # one step, not one capture of all per add
            for r in record.deformers:
                try:
                    rig.add(r.deformer, color=r.color, hidden=r.hidden, locked=r.locked)
                except FalloffError as exc:
                    if source is None:
                        raise
                    raise ProjectFileError(
                        f"{source}: deformer {qclip(r.deformer.name, 80)} cannot be added ({exc})"
                    ) from None
        n = rig.mesh.n_vertices
        for r in record.deformers:
            w = r.trusted_weights(n)
            if w is not None:
                rig.cache_weights(r.deformer, w, r.fingerprint)
        rig.clear_history()
        return rig

    def save(self, path: str | os.PathLike[str], *, overwrite: bool = False) -> None:
        """Save as an SQLite project file (atomic; see :mod:`falloff.engine.io.project`).

        Raises
        ------
        ProjectFileError
            See :func:`falloff.engine.io.project.write_record`.
        """
        write_record(self.to_record(), path, overwrite=overwrite)

    @classmethod
    def open(cls, path: str | os.PathLike[str]) -> Rig:
        """Open a project file written by :meth:`save` (any schema up to ``SCHEMA_VERSION``).

        Raises
        ------
        ProjectFileError
            See :func:`falloff.engine.io.project.read_record`.
        """
        return cls.from_record(read_record(path), source=os.fspath(path))

    def skin_mesh(self, resolution: int = 8) -> tuple[Mesh, np.ndarray]:
        """The triangle mesh and per-vertex blended weights that skinned exports (glTF, USD) write.

        A mesh rig: its mesh and :meth:`weights`. A NURBS surface: its tessellation
        (``resolution`` quads per knot span), each vertex weighted by the CV weights interpolated
        with the surface's rational basis, so the skin moves the tessellation as the posed CVs
        move the surface under translations. A spline curve: a thin tube around it
        (:meth:`SplineCurve.tube`), weighted the same way.

        Returns
        -------
        mesh : Mesh
        weights : (m, k) float64
        """
        return skin_mesh(self.model, self.weights(), resolution)

    def export_gltf(self, path: str | os.PathLike[str], *, posed: bool = False) -> None:
        """Write a skinned glTF 2.0 (.glb or .gltf): one joint per deformer, named after it.

        On a parametric model the file holds the tessellated surface (a curve: a thin tube around
        it), skinned by weights interpolated from the control points with the rational basis
        (:meth:`skin_mesh`); the per-CV weights themselves go to npz, JSON or Maya.
        See :func:`falloff.engine.export.write_gltf`.
        """
        mesh, W = self.skin_mesh()
        write_gltf(
            path,
            mesh,
            W,
            self.names,
            self.joint_positions(),
            joint_matrices([d.control for d in self.deformers]) if posed else None,
        )

    def export_html(self, path: str | os.PathLike[str], *, title: str | None = None) -> None:
        """Write one self-contained HTML page of this rig that opens offline (see :mod:`falloff.engine.io.html`)."""
        if self.is_parametric:
            raise RigError(
                f"the HTML page shows a mesh's regions per vertex; this rig holds a {type(self.model).__name__}: "
                "export_gltf writes its tessellated surface skinned by the CV weights, which any glTF viewer shows"
            )
        write_html(path, self.to_record(), title=title)

    def joint_positions(self) -> np.ndarray:
        """Where each deformer's joint sits in exports, (k, 3) float64.

        The deformer's control position (explicit ``position``, else ``control.position``); for a
        deformer with neither, the weight-weighted centroid of its vertices (the mesh centroid if
        it weighs nothing).
        """
        positions = [d.control_position for d in self.deformers]
        raw = self.raw_weights() if any(p is None for p in positions) else None
        return joint_pivots(positions, raw, self.mesh)

    def export_weights(self, path: str | os.PathLike[str], format: str | None = None, **kwargs: Any) -> None:
        """Write the blended weight matrix: ".npz", ".json" or Maya deformerWeights ".xml".

        One row per vertex, or per control point on a parametric model (C order: CV (i, j) of an
        (nu, nv) net is row ``i * nv + j``, as Maya indexes a NURBS surface's ``cv[i][j]``).

        ``format`` ("npz", "json", "maya") overrides the file extension. Maya options:
        ``shape`` (shape node name), ``deformer`` (skinCluster name).
        """
        if weights_format(path, format) == "maya":
            kwargs.setdefault("shape", f"{self.mesh.name}Shape")
        w = self.weights()
        write_weights(path, w, self.names, format, blend=self._blend, vertices=self.mesh.vertices, **kwargs)

    def export_usd(self, path: str | os.PathLike[str]) -> None:
        """Write a UsdSkel ``.usda``: the mesh, one joint per deformer, jointIndices/jointWeights
        primvars (see :func:`falloff.engine.io.usd.write_usda`; no USD library needed to write it)."""
        mesh, W = self.skin_mesh()
        write_usda(path, mesh, W, self.names, self.joint_positions())

    def import_weights(
        self, path: str | os.PathLike[str], format: str | None = None, *, create: bool = False
    ) -> list[str]:
        """Read a weight matrix (npz, JSON or Maya XML) and set it as explicit weights, one undo step.

        Each column whose name matches a deformer replaces that deformer's weights on every vertex
        (as overrides). Columns naming no deformer raise :class:`RigError` unless ``create=True``,
        which adds a deformer for each. Returns the names that were set.
        """
        w, names = read_weights(path, format, n_vertices=self.mesh.n_vertices)
        missing = [nm for nm in names if nm not in self.names]
        if missing and not create:
            raise RigError(
                f"{os.fspath(path)} has weights for {missing}, which this rig does not have; "
                "rename the deformers or pass create=True to add them"
            )
        locked = [nm for nm in names if nm in self.names and self.is_locked(nm)]
        if locked:
            raise RigError(f"deformers {locked} are locked; unlock them before importing weights")
        everything = np.arange(self.mesh.n_vertices)
        with self.transaction(f"import {os.path.basename(os.fspath(path))}"):
            for j, nm in enumerate(names):
                if nm not in self.names:
                    self.add(Deformer(nm, position=self.mesh.centroid))
                col = np.clip(w[:, j], 0.0, 1.0)
                d = self[nm]
                d.clear_offsets()
                d.clear_overrides()
                d.set_overrides(everything, col)
        return list(names)
