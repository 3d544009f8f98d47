"""Boolean union of watertight meshes in double precision (Manifold).

``trimesh.boolean.union(..., engine="manifold")`` (trimesh 5.2.4) hands Manifold float32
vertices, which moves a 1 m table's centre of mass by ~1e-7 m and its volume by ~3e-7; the
float64 ``Mesh64`` path keeps the union exact to rounding (~1e-15), so mass properties from the
union agree with the analytic ones.
"""

from __future__ import annotations

from collections.abc import Sequence

import manifold3d
import numpy as np
import trimesh


def union_mesh(meshes: Sequence[trimesh.Trimesh]) -> trimesh.Trimesh:
    """One watertight mesh of the union of watertight ``meshes`` (shared volume counted once)."""
    if not meshes:
        raise ValueError("union of no meshes")
    solids = [
        manifold3d.Manifold(mesh=manifold3d.Mesh64(vert_properties=np.asarray(m.vertices, dtype=np.float64),
                                                   tri_verts=np.asarray(m.faces, dtype=np.uint32)))
        for m in meshes
    ]
    result = manifold3d.Manifold.batch_boolean(solids, manifold3d.OpType.Add).to_mesh64()
    vertices = np.asarray(result.vert_properties, dtype=np.float64)[:, :3]
    return trimesh.Trimesh(vertices=vertices, faces=np.asarray(result.tri_verts, dtype=np.int64), process=False)
