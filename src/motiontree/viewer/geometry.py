"""Panda3D meshes from numpy arrays, and the primitive shapes the viewer is built of.

Glossary:
- Every array here is already in Panda3D axes (+Z up; see ``coords``) unless a name says core.
- A mesh is ``vertices (N, 3)``, ``triangles (M, 3)`` indices into them (counter-clockwise seen
  from the front), and optional per-vertex ``normals (N, 3)``, ``colours (N, 4)`` RGBA in
  [0, 1] and ``uvs (N, 2)``. Arrays are float32 when stored; building is one bulk copy, never a
  Python loop per vertex, so meshes of thousands of vertices can be rebuilt every frame.
"""

from __future__ import annotations

import math

import numpy as np
from panda3d.core import (
    Geom,
    GeomEnums,
    GeomNode,
    GeomTriangles,
    GeomVertexArrayFormat,
    GeomVertexData,
    GeomVertexFormat,
    InternalName,
    NodePath,
    TransparencyAttrib,
)

_FORMATS: dict[tuple[bool, bool, bool], GeomVertexFormat] = {}


def _format(normals: bool, colours: bool, uvs: bool) -> GeomVertexFormat:
    key = (normals, colours, uvs)
    if key not in _FORMATS:
        arr = GeomVertexArrayFormat()
        arr.addColumn(InternalName.getVertex(), 3, GeomEnums.NT_float32, GeomEnums.C_point)
        if normals:
            arr.addColumn(InternalName.getNormal(), 3, GeomEnums.NT_float32, GeomEnums.C_normal)
        if colours:
            arr.addColumn(InternalName.getColor(), 4, GeomEnums.NT_float32, GeomEnums.C_color)
        if uvs:
            arr.addColumn(InternalName.getTexcoord(), 2, GeomEnums.NT_float32,
                          GeomEnums.C_texcoord)
        fmt = GeomVertexFormat()
        fmt.addArray(arr)
        _FORMATS[key] = GeomVertexFormat.registerFormat(fmt)
    return _FORMATS[key]


def make_mesh(
    name: str,
    vertices: np.ndarray,
    triangles: np.ndarray,
    normals: np.ndarray | None = None,
    colours: np.ndarray | None = None,
    uvs: np.ndarray | None = None,
    dynamic: bool = False,
) -> GeomNode:
    """A ``GeomNode`` holding one triangle mesh (see the module glossary)."""
    v = np.asarray(vertices, dtype=np.float32).reshape(-1, 3)
    cols = [v]
    if normals is not None:
        cols.append(np.asarray(normals, dtype=np.float32).reshape(-1, 3))
    if colours is not None:
        cols.append(np.asarray(colours, dtype=np.float32).reshape(-1, 4))
    if uvs is not None:
        cols.append(np.asarray(uvs, dtype=np.float32).reshape(-1, 2))
    rows = np.ascontiguousarray(np.concatenate(cols, axis=1), dtype=np.float32)
    usage = GeomEnums.UH_dynamic if dynamic else GeomEnums.UH_static
    vdata = GeomVertexData(name, _format(normals is not None, colours is not None,
                                         uvs is not None), usage)
    vdata.uncleanSetNumRows(len(rows))
    memoryview(vdata.modifyArray(0)).cast("B")[:] = rows.tobytes()
    tris = GeomTriangles(usage)
    tris.setIndexType(GeomEnums.NT_uint32)
    idx = np.ascontiguousarray(np.asarray(triangles, dtype=np.uint32).reshape(-1))
    handle = tris.modifyVertices()
    handle.uncleanSetNumRows(len(idx))
    memoryview(handle).cast("B")[:] = idx.tobytes()
    geom = Geom(vdata)
    geom.addPrimitive(tris)
    node = GeomNode(name)
    if len(idx):
        node.addGeom(geom)
    return node


def facing(vertices: np.ndarray, triangles: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """``triangles (M, 3)`` reordered so each winds counter-clockwise around its first vertex's
    normal (the front faces outward)."""
    t = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    a, b, c = vertices[t[:, 0]], vertices[t[:, 1]], vertices[t[:, 2]]
    n = np.cross(b - a, c - a)
    flip = np.einsum("ij,ij->i", n, normals[t[:, 0]]) < 0.0
    out = t.copy()
    out[flip, 1], out[flip, 2] = t[flip, 2], t[flip, 1]
    return out


# The six faces of the unit cube [0, 1]^3: outward normal, then four corners in order.
_CUBE_FACES = (
    ((1, 0, 0), ((1, 0, 0), (1, 1, 0), (1, 1, 1), (1, 0, 1))),
    ((-1, 0, 0), ((0, 0, 0), (0, 0, 1), (0, 1, 1), (0, 1, 0))),
    ((0, 1, 0), ((0, 1, 0), (0, 1, 1), (1, 1, 1), (1, 1, 0))),
    ((0, -1, 0), ((0, 0, 0), (1, 0, 0), (1, 0, 1), (0, 0, 1))),
    ((0, 0, 1), ((0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1))),
    ((0, 0, -1), ((0, 0, 0), (0, 1, 0), (1, 1, 0), (1, 0, 0))),
)
_CUBE_CORNERS = np.array([c for _, cs in _CUBE_FACES for c in cs], dtype=np.float64)  # (24, 3)
_CUBE_NORMALS = np.repeat(np.array([n for n, _ in _CUBE_FACES], dtype=np.float64), 4, axis=0)
_QUAD_TRIS = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64)


def box_arrays(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices ``(24 B, 3)``, normals ``(24 B, 3)`` and triangles ``(12 B, 3)`` of ``B`` boxes
    with corners ``lo (B, 3)`` and ``hi (B, 3)`` (Panda axes, metres)."""
    lo = np.asarray(lo, dtype=np.float64).reshape(-1, 3)
    hi = np.asarray(hi, dtype=np.float64).reshape(-1, 3)
    b = len(lo)
    verts = lo[:, None, :] + _CUBE_CORNERS[None] * (hi - lo)[:, None, :]
    normals = np.broadcast_to(_CUBE_NORMALS, (b, 24, 3))
    quads = np.arange(6 * b)[:, None] * 4 + _QUAD_TRIS.reshape(1, 6)
    tris = quads.reshape(-1, 3)
    v = verts.reshape(-1, 3)
    n = np.ascontiguousarray(normals.reshape(-1, 3))
    return v, n, facing(v, tris, n)


def cylinder_arrays(segments: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An open unit cylinder along +Y from y = 0 to y = 1, radius 1: vertices, normals,
    triangles. Smooth normals; the ends are left open (spheres cap them)."""
    a = np.linspace(0.0, 2.0 * math.pi, segments, endpoint=False)
    ring = np.stack((np.cos(a), np.zeros_like(a), np.sin(a)), axis=1)
    verts = np.concatenate((ring, ring + (0.0, 1.0, 0.0)))
    normals = np.concatenate((ring, ring))
    i = np.arange(segments)
    j = (i + 1) % segments
    tris = np.concatenate((np.stack((i, j, j + segments), 1), np.stack((i, j + segments,
                                                                        i + segments), 1)))
    return verts, normals, facing(verts, tris, normals)


def sphere_arrays(segments: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A unit sphere (latitude-longitude grid): vertices, normals, triangles."""
    rings = max(3, segments // 2)
    lat = np.linspace(0.0, math.pi, rings + 1)
    lon = np.linspace(0.0, 2.0 * math.pi, segments, endpoint=False)
    la, lo = np.meshgrid(lat, lon, indexing="ij")
    verts = np.stack((np.sin(la) * np.cos(lo), np.sin(la) * np.sin(lo), np.cos(la)), axis=-1)
    verts = verts.reshape(-1, 3)
    r = np.arange(rings)[:, None]
    s = np.arange(segments)[None, :]
    a = r * segments + s
    b = r * segments + (s + 1) % segments
    c = (r + 1) * segments + (s + 1) % segments
    d = (r + 1) * segments + s
    tris = np.concatenate((np.stack((a, b, c), -1).reshape(-1, 3),
                           np.stack((a, c, d), -1).reshape(-1, 3)))
    # Drop the degenerate triangles at the poles.
    area = np.linalg.norm(np.cross(verts[tris[:, 1]] - verts[tris[:, 0]],
                                   verts[tris[:, 2]] - verts[tris[:, 0]]), axis=1)
    tris = tris[area > 1e-9]
    return verts, verts.copy(), facing(verts, tris, verts)


def disc_arrays(segments: int, inner: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """A flat unit disc (or a ring from radius ``inner`` to 1) in the Panda ground plane
    (z = 0): vertices ``(N, 3)`` and triangles facing +Z. For a disc vertex 0 is the centre."""
    a = np.linspace(0.0, 2.0 * math.pi, segments, endpoint=False)
    rim = np.stack((np.cos(a), np.sin(a), np.zeros_like(a)), axis=1)
    i = np.arange(segments)
    j = (i + 1) % segments
    if inner <= 0.0:
        verts = np.concatenate((np.zeros((1, 3)), rim))
        tris = np.stack((np.zeros_like(i), i + 1, j + 1), axis=1)
    else:
        verts = np.concatenate((rim * inner, rim))
        tris = np.concatenate((np.stack((i, j, j + segments), 1),
                               np.stack((i, j + segments, i + segments), 1)))
    up = np.broadcast_to((0.0, 0.0, 1.0), verts.shape)
    return verts, facing(verts, tris, np.ascontiguousarray(up))


def translucent(node: NodePath, sort: int) -> NodePath:
    """Blend ``node`` over what is drawn before it, in the ``fixed`` bin at ``sort``.

    It writes depth: a software rasteriser draws the pixels on an edge shared by two
    triangles twice, and blending them twice shows every edge as a darker line; with depth
    written, the second triangle at the same depth fails the depth test and each pixel
    blends once. Later translucent things behind it are hidden, so the sort orders the
    layers bottom up.
    """
    node.setTransparency(TransparencyAttrib.MAlpha)
    node.setDepthWrite(True)
    node.setBin("fixed", sort)
    return node
