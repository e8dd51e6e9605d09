"""What a MuJoCo model looks like, independent of any server: its drawable geoms.

`model_visuals` reads every geom once (type, colour, pose in its body frame, and the triangle
arrays of meshes, capsules and ellipsoids, shared by both copies of the scene); nodes.py turns
them into viser nodes.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

# MuJoCo draws geom groups 0-2 by default; menagerie-style models put collision-only
# duplicates of the visual meshes in group 3, which would z-fight with the visuals.
VISIBLE_GROUPS = (0, 1, 2)

# MuJoCo's compiled default rgba: a geom that still has it takes its material's colour
# (MJCF docs: a geom rgba different from the default takes precedence over the material).
_DEFAULT_RGBA = np.array([0.5, 0.5, 0.5, 1.0], dtype=np.float32)

GT = mujoco.mjtGeom
SUPPORTED_TYPES = {
    int(GT.mjGEOM_PLANE): "plane",
    int(GT.mjGEOM_SPHERE): "sphere",
    int(GT.mjGEOM_CAPSULE): "capsule",
    int(GT.mjGEOM_ELLIPSOID): "ellipsoid",
    int(GT.mjGEOM_CYLINDER): "cylinder",
    int(GT.mjGEOM_BOX): "box",
    int(GT.mjGEOM_MESH): "mesh",
}


@dataclass(frozen=True)
class GeomVisual:
    """What one geom looks like, independent of any server.

    Attributes:
        geom: geom id in the model.
        body: id of the body the geom is attached to.
        name: node name (unique within its body).
        kind: a key of SUPPORTED_TYPES' values ("box", "sphere", ..., "mesh").
        rgb: (3,) uint8 colour.
        opacity: None when opaque, else alpha in (0, 1).
        position: (3,) geom_pos in the body frame.
        wxyz: (4,) geom_quat in the body frame.
        size: (3,) geom_size.
        vertices: (V, 3) float32 mesh vertices for kinds drawn as meshes (shared), else None.
        faces: (F, 3) uint32 triangles, with vertices.
    """

    geom: int
    body: int
    name: str
    kind: str
    rgb: tuple[int, int, int]
    opacity: float | None
    position: np.ndarray
    wxyz: np.ndarray
    size: np.ndarray
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None


@dataclass(frozen=True)
class ModelVisuals:
    """All drawable geoms of a model, grouped by body.

    Attributes:
        geoms: every drawable geom.
        bodies: ids of the bodies that carry at least one drawable geom or are traced.
        body_names: node name of each body id in `bodies` (same order).
        skipped: (geom id, reason) for geoms not drawn.
    """

    geoms: tuple[GeomVisual, ...]
    bodies: tuple[int, ...]
    body_names: tuple[str, ...]
    skipped: tuple[tuple[int, str], ...] = field(default=())


def node_name(raw: str | None, fallback: str) -> str:
    """A viser-safe node name: no slashes or spaces, never empty."""
    if not raw:
        return fallback
    return re.sub(r"[^A-Za-z0-9_.:\-]", "_", raw)


def geom_color(model: mujoco.MjModel, g: int) -> tuple[tuple[int, int, int], float | None]:
    """The colour MuJoCo would draw geom g with.

    Returns:
        (rgb as three 0-255 ints, opacity or None when fully opaque).
    """
    rgba = np.asarray(model.geom_rgba[g], dtype=np.float32)
    matid = int(model.geom_matid[g])
    if matid >= 0 and np.allclose(rgba, _DEFAULT_RGBA):
        rgba = np.asarray(model.mat_rgba[matid], dtype=np.float32)
    rgb = tuple(int(round(float(c) * 255)) for c in np.clip(rgba[:3], 0.0, 1.0))
    alpha = float(np.clip(rgba[3], 0.0, 1.0))
    return (rgb[0], rgb[1], rgb[2]), (None if alpha >= 0.999 else alpha)


def _capsule(radius: float, half_length: float) -> tuple[np.ndarray, np.ndarray]:
    # trimesh (with scipy.spatial) takes ~1.2 s to import: only when a scene has one, not
    # before `easyq run` can draw its first screen.
    import trimesh.creation

    # trimesh's capsule is along Z, like MuJoCo's; height is the cylinder part.
    mesh = trimesh.creation.capsule(height=2.0 * half_length, radius=radius, count=[16, 16])
    return mesh.vertices.astype(np.float32), mesh.faces.astype(np.uint32)


def _ellipsoid(radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    import trimesh.creation

    mesh = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    return (mesh.vertices * radii[None, :]).astype(np.float32), mesh.faces.astype(np.uint32)


def _mesh(model: mujoco.MjModel, mesh_id: int) -> tuple[np.ndarray, np.ndarray]:
    # MuJoCo has already re-centred mesh_vert on the mesh's inertial frame and moved the
    # offset into geom_pos / geom_quat, so the vertices are drawn as they are.
    va, vn = int(model.mesh_vertadr[mesh_id]), int(model.mesh_vertnum[mesh_id])
    fa, fn = int(model.mesh_faceadr[mesh_id]), int(model.mesh_facenum[mesh_id])
    vertices = np.ascontiguousarray(model.mesh_vert[va : va + vn], dtype=np.float32)
    faces = np.ascontiguousarray(model.mesh_face[fa : fa + fn], dtype=np.uint32)
    return vertices, faces


def model_visuals(
    model: mujoco.MjModel,
    *,
    extra_bodies: tuple[int, ...] = (),
    groups: tuple[int, ...] = VISIBLE_GROUPS,
    hidden: tuple[str, ...] = (),
) -> ModelVisuals:
    """Describe every drawable geom of a model once (mesh data shared by all copies).

    Args:
        model: the compiled scene.
        extra_bodies: body ids that get a frame even without geometry (traced bodies).
        groups: geom groups to draw.
        hidden: names of geoms not to draw (a scene's view replaces them, e.g. a floor).

    Returns:
        The model's visuals; unsupported types (hfield, sdf), invisible geoms (alpha 0)
        and geoms outside `groups` are listed in `skipped`.
    """
    geoms: list[GeomVisual] = []
    skipped: list[tuple[int, str]] = []
    mesh_cache: dict[Any, tuple[np.ndarray, np.ndarray]] = {}
    used_names: dict[int, set[str]] = {}
    for g in range(model.ngeom):
        gtype = int(model.geom_type[g])
        kind = SUPPORTED_TYPES.get(gtype)
        if kind is None:
            skipped.append((g, f"geom type {gtype} is not drawn"))
            continue
        if hidden and mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) in hidden:
            skipped.append((g, "hidden by the scene's view"))
            continue
        if int(model.geom_group[g]) not in groups:
            skipped.append((g, f"group {int(model.geom_group[g])} (collision only)"))
            continue
        rgb, opacity = geom_color(model, g)
        if opacity is not None and opacity <= 0.0:
            skipped.append((g, "fully transparent"))
            continue
        body = int(model.geom_bodyid[g])
        size = np.array(model.geom_size[g], dtype=np.float64)
        vertices = faces = None
        if kind == "capsule":
            key: tuple[object, ...] = ("capsule", float(size[0]), float(size[1]))
            if key not in mesh_cache:
                mesh_cache[key] = _capsule(float(size[0]), float(size[1]))
            vertices, faces = mesh_cache[key]
        elif kind == "ellipsoid":
            key = ("ellipsoid", *map(float, size))
            if key not in mesh_cache:
                mesh_cache[key] = _ellipsoid(size)
            vertices, faces = mesh_cache[key]
        elif kind == "mesh":
            key = ("mesh", int(model.geom_dataid[g]))
            if key not in mesh_cache:
                mesh_cache[key] = _mesh(model, int(model.geom_dataid[g]))
            vertices, faces = mesh_cache[key]
        names = used_names.setdefault(body, set())
        name = node_name(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g), f"geom{g}")
        if name in names:
            name = f"{name}_{g}"
        names.add(name)
        geoms.append(
            GeomVisual(
                geom=g,
                body=body,
                name=name,
                kind=kind,
                rgb=rgb,
                opacity=opacity,
                position=np.array(model.geom_pos[g], dtype=np.float64),
                wxyz=np.array(model.geom_quat[g], dtype=np.float64),
                size=size,
                vertices=vertices,
                faces=faces,
            )
        )
    bodies = sorted({v.body for v in geoms} | set(extra_bodies))
    body_names = []
    seen: set[str] = set()
    for b in bodies:
        name = node_name(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b), f"body{b}")
        if b == 0:
            name = "world"
        if name in seen:
            name = f"{name}_{b}"
        seen.add(name)
        body_names.append(name)
    return ModelVisuals(tuple(geoms), tuple(bodies), tuple(body_names), tuple(skipped))
