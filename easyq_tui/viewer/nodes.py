"""MuJoCo geoms -> viser scene nodes, built once per scene and copy.

The node tree of one copy (the option A or B of a question) is

    /cand_a                     frame at -side_offset / 2 (B at +side_offset / 2)
    /cand_a/<body>              one frame per body that carries geometry, posed in the world
    /cand_a/<body>/<geom>       placed once at geom_pos / geom_quat in its body frame

so playing a trajectory only assigns body-frame `position` / `wxyz` (the rollout's
`xpos` / `xquat`, both wxyz like viser) and never touches geometry. The geometry arrays
(meshes, capsules, ellipsoids) are computed once per model and shared by both copies.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from typing import Any

import mujoco
import numpy as np
import trimesh

# MuJoCo draws geom groups 0-2 by default; menagerie-style models put collision-only
# duplicates of the visual meshes in group 3, which would z-fight with the visuals.
VISIBLE_GROUPS = (0, 1, 2)

# MuJoCo's compiled default rgba: a geom that still has it takes its material's colour
# (MJCF docs: a geom rgba different from the default takes precedence over the material).
_DEFAULT_RGBA = np.array([0.5, 0.5, 0.5, 1.0], dtype=np.float32)

# An infinite MuJoCo plane (size 0) is drawn as a finite grid of this half-size.
_INFINITE_PLANE_HALF = 5.0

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
    # trimesh's capsule is along Z, like MuJoCo's; height is the cylinder part.
    mesh = trimesh.creation.capsule(height=2.0 * half_length, radius=radius, count=[16, 16])
    return mesh.vertices.astype(np.float32), mesh.faces.astype(np.uint32)


def _ellipsoid(radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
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
    groups=VISIBLE_GROUPS,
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
            key = ("capsule", float(size[0]), float(size[1]))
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


def add_geom(scene: Any, name: str, v: GeomVisual) -> Any:
    """Add one geom's node under an existing body frame.

    Args:
        scene: a viser SceneApi (`server.scene`).
        name: full node name, e.g. "/cand_a/link1/upper".
        v: the geom.

    Returns:
        The viser handle.
    """
    pose = dict(position=v.position, wxyz=v.wxyz)
    if v.kind == "box":
        return scene.add_box(name, color=v.rgb, dimensions=2.0 * v.size, opacity=v.opacity, **pose)
    if v.kind == "sphere":
        return scene.add_icosphere(
            name, radius=float(v.size[0]), color=v.rgb, subdivisions=3, opacity=v.opacity, **pose
        )
    if v.kind == "cylinder":
        # viser's cylinder axis is local Z (the client rotates three.js's Y), like MuJoCo's.
        return scene.add_cylinder(
            name,
            radius=float(v.size[0]),
            height=2.0 * float(v.size[1]),
            color=v.rgb,
            opacity=v.opacity,
            **pose,
        )
    if v.kind == "plane":
        half_x = float(v.size[0]) or _INFINITE_PLANE_HALF
        half_y = float(v.size[1]) or _INFINITE_PLANE_HALF
        return scene.add_grid(
            name,
            width=2.0 * half_x,
            height=2.0 * half_y,
            plane="xy",
            cell_size=max(min(half_x, half_y) / 5.0, 0.05),
            section_size=max(min(half_x, half_y), 0.1),
            plane_color=v.rgb,
            plane_opacity=0.35 if v.opacity is None else 0.35 * v.opacity,
            shadow_opacity=0.0,
            **pose,
        )
    # capsule, ellipsoid, mesh: shared triangle data
    return scene.add_mesh_simple(name, v.vertices, v.faces, color=v.rgb, opacity=v.opacity, **pose)


@dataclass
class CopyNodes:
    """The nodes of one copy (A or B) of the scene.

    Attributes:
        root: the copy's root frame handle (its position is the copy's offset).
        bodies: body id -> body frame handle.
        geoms: geom id -> geom handle.
        label: the floating "A" / "B" label.
        traces: one trace handle per traced body (spline), in scene.trace_bodies order.
        marker: trace body id -> small tinted sphere riding on that body.
        texts: (label handle, (3,) position in the copy frame) of every world-placed label
            (the A / B label and the marks' texts), moved together by place_copy.
        marks: the marks' line-segment handles (under the root frame).
    """

    root: Any
    bodies: dict[int, Any]
    geoms: dict[int, Any]
    label: Any
    traces: list[Any]
    markers: dict[int, Any]
    texts: list[tuple[Any, np.ndarray]] = field(default_factory=list)
    marks: list[Any] = field(default_factory=list)


def place_copy(copy: CopyNodes, position: np.ndarray) -> None:
    """Move a copy's root frame and its world-placed labels to `position` (3,)."""
    position = np.asarray(position, dtype=float)
    copy.root.position = position
    for handle, local in copy.texts:
        handle.position = position + local


def build_copy(
    scene: Any,
    prefix: str,
    visuals: ModelVisuals,
    *,
    offset: np.ndarray,
    label: str,
    label_position: np.ndarray,
    tint: tuple[int, int, int],
    trace_bodies: tuple[int, ...],
    marker_radius: dict[int, float],
    trace_thickness: float,
    colors: dict[int, tuple[int, int, int]] | None = None,
    trace_colors: dict[int, tuple[int, int, int]] | None = None,
    marks: tuple[Any, ...] = (),
) -> CopyNodes:
    """Build one copy's node tree once; later only poses and trace points change.

    Args:
        scene: `server.scene`.
        prefix: "/cand_a" or "/cand_b".
        visuals: from model_visuals (shared between copies).
        offset: (3,) world position of the copy's root frame.
        label: the text floating above the copy.
        label_position: (3,) label position in the copy frame.
        tint: RGB of this copy's traces and markers (unless trace_colors says otherwise).
        trace_bodies: body ids whose paths are traced.
        marker_radius: traced body id -> radius of the tinted sphere riding on it, metres.
        trace_thickness: trace width in screen pixels.
        colors: geom id -> RGB drawn instead of the model's colour in this copy (the
            option's tint on its moving body, neutral colours for parts that would look
            like the other option).
        trace_colors: traced body id -> RGB of its trace and marker (default: tint).
        marks: scene marks (easyq_tui.scenes.marks.ViewMark) drawn in this copy.
    """
    colors = colors or {}
    trace_colors = trace_colors or {}
    root = scene.add_frame(prefix, show_axes=False, position=offset)
    bodies: dict[int, Any] = {}
    for b, bname in zip(visuals.bodies, visuals.body_names, strict=True):
        bodies[b] = scene.add_frame(f"{prefix}/{bname}", show_axes=False)
    names = dict(zip(visuals.bodies, visuals.body_names, strict=True))
    geoms = {
        v.geom: add_geom(
            scene,
            f"{prefix}/{names[v.body]}/{v.name}",
            replace(v, rgb=colors[v.geom]) if v.geom in colors else v,
        )
        for v in visuals.geoms
    }
    offset = np.asarray(offset, dtype=float)
    # Labels go in world coordinates: viser 1.1 draws a label under an offset frame at the
    # frame-less position (both copies' labels landed on one spot in headless chromium).
    local = np.asarray(label_position, dtype=float)
    label_handle = scene.add_label(
        f"{prefix}_label",
        label,
        position=offset + local,
        font_screen_scale=2.0,
        anchor="bottom-center",
    )
    texts: list[tuple[Any, np.ndarray]] = [(label_handle, local)]
    traces = []
    markers = {}
    for k, b in enumerate(trace_bodies):
        color = trace_colors.get(b, tint)
        traces.append(
            scene.add_spline_catmull_rom(
                f"{prefix}/trace{k}",
                points=np.zeros((2, 3)),
                color=color,
                thickness=trace_thickness,
                thickness_units="screen",
                visible=False,
            )
        )
        markers[b] = scene.add_icosphere(
            f"{prefix}/{names[b]}/marker", radius=marker_radius[b], color=color, subdivisions=2
        )
    mark_handles = []
    for k, mark in enumerate(marks):
        if len(mark.segments):
            mark_handles.append(
                scene.add_line_segments(
                    f"{prefix}/mark{k}",
                    np.asarray(mark.segments, dtype=np.float32),
                    mark.color,
                    thickness=mark.thickness,
                    thickness_units="screen",
                )
            )
        for j, (text, where) in enumerate(mark.texts):
            where = np.asarray(where, dtype=float)
            handle = scene.add_label(
                f"{prefix}_mark{k}_{j}",
                text,
                position=offset + where,
                font_screen_scale=mark.text_scale,
                anchor=mark.anchor,
            )
            texts.append((handle, where))
    return CopyNodes(root, bodies, geoms, label_handle, traces, markers, texts, mark_handles)


class PoseWriter:
    """Assigns the poses of many body frames per animation frame, cheaply.

    viser's `handle.position = ...` runs `np.allclose` and a cast per assignment (about
    25 us each); Fetch needs 2 copies x 14 bodies x 2 properties per frame. This does the
    unchanged-value check for all bodies at once with numpy and then queues exactly the
    messages the setters would (SetPositionMessage / SetOrientationMessage), keeping the
    handles' server-side state in sync. It relies on viser 1.1 internals (pinned to the
    minor version); when they are missing it falls back to the public setters.

    Args:
        scene: `server.scene`.
        handles: the body-frame handles, in the order of the pose rows passed to write().
        tolerance: changes below this (metres, quaternion components) since the last sent
            value are not sent: invisible (Fetch's torso sags 0.1 mm per frame) and they
            cost a message each. Drift cannot accumulate: the comparison is with what
            the client has.
    """

    def __init__(self, scene: Any, handles: list[Any], tolerance: float = 5e-5) -> None:
        self._tol = float(tolerance)
        self._handles = handles
        self._names = [h.name for h in handles]
        self._pos = np.array([h.position for h in handles], dtype=np.float64).reshape(-1, 3)
        self._quat = np.array([h.wxyz for h in handles], dtype=np.float64).reshape(-1, 4)
        try:
            from viser import _messages

            self._queue = scene._queue_scene_message
            self._set_pos = _messages.SetPositionMessage
            self._set_quat = _messages.SetOrientationMessage
            _ = [h._impl.position for h in handles], [h._impl.wxyz for h in handles]
            self.fast = True
        except (AttributeError, ImportError):
            self.fast = False

    def write(self, position: np.ndarray, wxyz: np.ndarray) -> int:
        """Pose every handle; only changed values are sent.

        Args:
            position: (m, 3) positions, one row per handle.
            wxyz: (m, 4) orientations.

        Returns:
            The number of messages queued.
        """
        if not self.fast:
            for h, p, q in zip(self._handles, position, wxyz, strict=True):
                h.position = p
                h.wxyz = q
            return 2 * len(self._handles)
        # Someone (show_pair, a test) may have moved a handle through its setter.
        for i, h in enumerate(self._handles):
            self._pos[i] = h._impl.position
            self._quat[i] = h._impl.wxyz
        dp = np.abs(position - self._pos).max(axis=1) > self._tol if len(position) else []
        dq = np.abs(wxyz - self._quat).max(axis=1) > self._tol if len(wxyz) else []
        pos_list, quat_list = position.tolist(), wxyz.tolist()
        sent = 0
        for i in np.flatnonzero(dp):
            h = self._handles[i]
            h._impl.position[:] = position[i]
            self._queue(self._set_pos(self._names[i], tuple(pos_list[i])))
            sent += 1
        for i in np.flatnonzero(dq):
            h = self._handles[i]
            h._impl.wxyz[:] = wxyz[i]
            self._queue(self._set_quat(self._names[i], tuple(quat_list[i])))
            sent += 1
        return sent
