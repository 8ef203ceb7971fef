"""Avatars as solid figures: one capsule per bone, posed from the joint positions.

Glossary:
- Input each frame: world joint positions ``(J, 3)`` float64, metres, core axes (+Y up), as
  ``FrameState.joints``; the skeleton's ``parents (J,)`` and joint names decide the bones.
- A bone joins a joint to its parent. Its body part (torso, thigh, forearm, ...) is read from
  the child joint's name (the usual BVH names: ``Spine``, ``LeftUpLeg``, ``RightForeArm``, ...),
  and sets the capsule's radii and colour. The torso is an elliptic capsule, wider across the
  shoulders (or hips) than front to back; limbs are round.
- Capsule: a unit cylinder along its local +Y and two spheres capping its ends, each piece
  placed by a scale along its local axes, a rotation and an origin (Panda's row-vector
  convention: a point times the matrix). Every figure of a ``Figures`` lives in one mesh whose
  vertices are rewritten each frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from panda3d.core import NodePath, OmniBoundingVolume

from motiontree.viewer.config import RGBA, VIEWER_DEFAULTS, ViewerConfig
from motiontree.viewer.coords import to_panda
from motiontree.viewer.geometry import (
    cylinder_arrays,
    disc_arrays,
    make_mesh,
    sphere_arrays,
    translucent,
)
from motiontree.viewer.scene_nodes import lit

_SHOE: RGBA = (0.14, 0.13, 0.15, 1.0)


@dataclass(frozen=True)
class BonePart:
    """How one bone is drawn: radii across (side) and front to back (metres), colour."""

    part: str
    side_m: float
    front_m: float
    colour: RGBA


def body_part(child_name: str) -> str:
    """The body part of the bone ending at the joint named ``child_name``."""
    n = child_name.lower().replace("_", "").replace(" ", "")
    # Joint names say where a bone starts (BVH names a joint after the bone leaving it), so
    # the bone ending at "LeftForeArm" is the upper arm, the one ending at "ltibia" the thigh.
    rules = (
        (("headend", "headtop", "headsite"), "head"),
        (("forearm", "lowerarm", "elbow", "radius", "ulna"), "upper_arm"),
        (("handend", "finger", "thumb", "index", "handsite"), "hand"),
        (("hand", "wrist"), "forearm"),
        (("toe", "ball"), "foot"),
        (("foot", "ankle"), "shin"),
        (("upleg", "hipjoint", "thigh", "hip", "femur"), "hip"),
        (("leg", "knee", "shin", "tibia"), "thigh"),
        (("shoulder", "clavicle", "collar"), "collar"),
        (("arm", "humerus"), "shoulder"),
        (("head",), "neck"),
        (("spine", "back", "chest", "neck", "torso", "abdomen", "thorax"), "torso"),
    )
    for keys, part in rules:
        if any(k in n for k in keys):
            return part
    return "limb"


def part_table(config: ViewerConfig = VIEWER_DEFAULTS) -> dict[str, BonePart]:
    """How each body part is drawn."""
    c = config
    shirt, trousers, skin = c.avatar_colour, c.trouser_colour, c.skin_colour
    return {
        "torso": BonePart("torso", c.radius_torso_m * 1.15, c.radius_torso_m * 0.8, shirt),
        "collar": BonePart("collar", c.radius_upper_arm_m * 1.2, c.radius_upper_arm_m * 1.2,
                           shirt),
        "shoulder": BonePart("shoulder", c.radius_upper_arm_m * 1.15,
                             c.radius_upper_arm_m * 1.15, shirt),
        "upper_arm": BonePart("upper_arm", c.radius_upper_arm_m, c.radius_upper_arm_m, shirt),
        "forearm": BonePart("forearm", c.radius_forearm_m, c.radius_forearm_m, skin),
        "hand": BonePart("hand", c.radius_forearm_m * 0.9, c.radius_forearm_m * 0.7, skin),
        "hip": BonePart("hip", c.radius_hip_m, c.radius_hip_m, trousers),
        "thigh": BonePart("thigh", c.radius_thigh_m, c.radius_thigh_m, trousers),
        "shin": BonePart("shin", c.radius_shin_m, c.radius_shin_m, trousers),
        "foot": BonePart("foot", c.radius_foot_m, c.radius_foot_m * 0.8, _SHOE),
        "neck": BonePart("neck", c.radius_neck_m, c.radius_neck_m, skin),
        "head": BonePart("head", c.radius_head_m * 0.88, c.radius_head_m, skin),
        "limb": BonePart("limb", c.radius_forearm_m, c.radius_forearm_m, shirt),
    }


def bone_parts(joint_names: Sequence[str], config: ViewerConfig = VIEWER_DEFAULTS
               ) -> list[BonePart]:
    """The drawing of each bone, indexed by its child joint (index 0, the root, is unused)."""
    table = part_table(config)
    return [table[body_part(n)] for n in joint_names]


def bone_segments(parents: np.ndarray, joint_names: Sequence[str],
                  rest: np.ndarray | None = None, config: ViewerConfig = VIEWER_DEFAULTS
                  ) -> list[tuple[int, float, float, BonePart]]:
    """The pieces to draw: ``(child joint, t0, t1, part)``, the stretch ``t0..t1`` of the bone
    from the joint's parent to it. A neck longer than ``neck_max_m`` in the ``rest (J, 3)``
    pose (skeletons with no neck joint, whose chest joint links straight to the head) is
    drawn as upper chest for most of its length and neck for the rest."""
    parts = bone_parts(joint_names, config)
    torso = part_table(config)["torso"]
    out: list[tuple[int, float, float, BonePart]] = []
    for j in range(len(parents)):
        p = int(parents[j])
        if p < 0:
            continue
        part = parts[j]
        long_neck = (part.part == "neck" and rest is not None
                     and float(np.linalg.norm(rest[j] - rest[p])) > config.neck_max_m)
        if long_neck:
            out.append((j, 0.0, 0.65, torso))
            out.append((j, 0.55, 1.0, part))
        else:
            out.append((j, 0.0, 1.0, part))
    return out


def _side_joints(joint_names: Sequence[str], words: Sequence[str]) -> tuple[int, int] | None:
    """Indices of the left and right joints named side + one of ``words`` (``LeftArm``,
    ``lhumerus``, ...), trying the words in order."""
    low = [n.lower().replace("_", "") for n in joint_names]
    for word in words:
        left = [i for i, n in enumerate(low) if n in (f"left{word}", f"l{word}")]
        right = [i for i, n in enumerate(low) if n in (f"right{word}", f"r{word}")]
        if left and right:
            return left[0], right[0]
    return None


class Figures:
    """``n`` capsule figures of one skeleton drawn as one mesh under ``root``, and their
    shadows as another; ``update(joints)`` poses them all (see the module glossary).

    Each frame the vertices and normals of every piece are computed in one numpy pass and
    written into the meshes' vertex arrays in place: two draw calls for the whole crowd, and
    no node per bone. ``clothes``: ``(shirt, trousers)`` RGBA per figure (default the
    config's for every one). ``segments``: sides of each capsule (the config's by default).
    ``lit_gamma``: see ``scene_nodes.lit``.
    """

    def __init__(
        self,
        parent: NodePath,
        parents: np.ndarray,
        joint_names: Sequence[str],
        n: int = 1,
        config: ViewerConfig = VIEWER_DEFAULTS,
        lit_gamma: float = 1.0,
        rest: np.ndarray | None = None,
        clothes: Sequence[tuple[RGBA, RGBA]] | None = None,
        segments: int | None = None,
        name: str = "figures",
    ) -> None:
        self.config = config
        self.n = int(n)
        self.parents = np.asarray(parents, dtype=np.int64)
        segs = bone_segments(self.parents, joint_names, rest, config)
        self.bones = np.array([s[0] for s in segs], dtype=np.int64)
        self._t = np.array([(s[1], s[2]) for s in segs], dtype=np.float64).reshape(-1, 2)
        self.parts = [s[3] for s in segs]
        self.is_head = np.array([p.part == "head" for p in self.parts])
        self._radii = np.array([(p.side_m, p.front_m) for p in self.parts]).reshape(-1, 2)
        self._shoulders = _side_joints(joint_names, ("arm", "humerus", "upperarm"))
        self._hips = _side_joints(joint_names, ("upleg", "hipjoint", "femur", "thigh"))
        seg = int(segments if segments is not None else config.capsule_segments)
        cv, cn, ct = cylinder_arrays(seg)
        sv, sn, st = sphere_arrays(seg)
        # Posing works in float32, the precision of the vertex arrays it fills.
        self._cyl = (cv.astype(np.float32), cn.astype(np.float32))
        self._sph = (sv.astype(np.float32), sn.astype(np.float32))
        k = len(self.parts)
        # Vertex layout of one figure: the K bone cylinders, then the K first caps, then the K
        # second caps (a head's caps are the head and its hair).
        self._nc, self._ns = len(cv), len(sv)
        per = k * (self._nc + 2 * self._ns)
        self.vertices_per_figure = per
        tris_one = np.concatenate(
            [ct + i * self._nc for i in range(k)]
            + [st + k * self._nc + i * self._ns for i in range(2 * k)])
        tris = (tris_one[None] + per * np.arange(self.n)[:, None, None]).reshape(-1, 3)
        cols = self._colours(clothes, lit_gamma)  # (n, per, 4)
        verts = np.zeros((self.n * per, 3))
        normals = np.tile((0.0, 0.0, 1.0), (self.n * per, 1))
        self._buf = np.zeros((self.n * per, 10), dtype=np.float32)
        self._buf[:, 6:] = cols.reshape(-1, 4)
        self.root = parent.attachNewNode(make_mesh(name, verts, tris, normals,
                                                   cols.reshape(-1, 4), dynamic=True))
        _unbounded(self.root)
        self.shadow = self._make_shadow(parent, name)

    def _colours(self, clothes: Sequence[tuple[RGBA, RGBA]] | None, lit_gamma: float
                 ) -> np.ndarray:
        """RGBA ``(n, vertices_per_figure, 4)``: each piece in its part's colour, the shirt
        and trousers swapped for the figure's own."""
        cfg = self.config
        k = len(self.parts)
        out = np.empty((self.n, self.vertices_per_figure, 4))
        for f in range(self.n):
            shirt, trousers = clothes[f] if clothes is not None else (cfg.avatar_colour,
                                                                      cfg.trouser_colour)
            piece = []
            for p in self.parts:
                c = p.colour
                c = shirt if c == cfg.avatar_colour else trousers if c == cfg.trouser_colour \
                    else c
                piece.append(c)
            piece_c = np.array(piece, dtype=np.float64).reshape(k, 4)
            cap_b = piece_c.copy()
            cap_b[self.is_head] = cfg.hair_colour
            out[f] = np.concatenate((np.repeat(piece_c, self._nc, axis=0),
                                     np.repeat(piece_c, self._ns, axis=0),
                                     np.repeat(cap_b, self._ns, axis=0)))
        return lit(out, lit_gamma)

    def _make_shadow(self, parent: NodePath, name: str) -> NodePath:
        v, t = disc_arrays(32)
        self._disc = v
        cols = np.zeros((len(v), 4))
        cols[0, 3] = self.config.shadow_alpha
        cols[1:, 3] = 0.0
        nv = len(v)
        tris = (t[None] + nv * np.arange(self.n)[:, None, None]).reshape(-1, 3)
        allc = np.tile(cols, (self.n, 1))
        self._shadow_buf = np.zeros((self.n * nv, 7), dtype=np.float32)
        self._shadow_buf[:, 3:] = allc
        node = parent.attachNewNode(make_mesh(f"{name}_shadows", np.zeros((self.n * nv, 3)),
                                              tris, colours=allc, dynamic=True))
        node.setLightOff()
        _unbounded(node)
        return translucent(node, 0)

    def update(self, joints_core: np.ndarray, shown: np.ndarray | None = None) -> None:
        """Pose the figures from world joint positions ``(n, J, 3)`` (or ``(J, 3)`` for one)
        float64 metres, core axes. ``shown (n,)`` bool: the figures to draw (the others
        shrink to a point, their joints unread); default all."""
        p = to_panda(np.asarray(joints_core, dtype=np.float64).reshape(self.n, -1, 3))
        start = p[:, self.parents[self.bones]]  # (n, K, 3)
        bone = p[:, self.bones] - start
        a = start + self._t[None, :, :1] * bone
        b = start + self._t[None, :, 1:] * bone
        axis = b - a
        length = np.linalg.norm(axis, axis=2)  # (n, K)
        unit = axis / np.maximum(length, 1e-9)[..., None]
        side = self._side_vectors(p, unit)
        front = np.cross(side, unit)
        rot = np.stack((side, unit, front), axis=2).astype(np.float32)  # (n, K, 3 rows, 3)
        sx = np.broadcast_to(self._radii[:, 0], length.shape)
        sz = np.broadcast_to(self._radii[:, 1], length.shape)
        r_cap = np.minimum(sx, sz)
        head = np.broadcast_to(self.is_head, length.shape)
        # The head is one sphere around the middle of its bone, not a capsule; the second
        # sphere is the hair, shifted back and up so the face shows which way the figure looks.
        r_up = np.maximum(sz, 0.5 * length + 0.04)
        centre = 0.5 * (a + b)
        hair = centre - front * (0.22 * sz)[..., None] + unit * (0.16 * r_up)[..., None]
        body_s = np.stack((sx, np.where(head, 0.0, length), sz), axis=-1)
        cap_a_s = np.stack((sx, np.where(head, r_up, r_cap), sz), axis=-1)
        cap_b_s = np.where(head[..., None],
                           np.stack((sx * 1.02, r_up * 0.9, sz * 0.95), axis=-1),
                           np.stack((sx, r_cap, sz), axis=-1))
        cap_a_o = np.where(head[..., None], centre, a)
        cap_b_o = np.where(head[..., None], hair, b)
        # A bone of no length is not drawn: every piece of it shrinks to a point.
        gone = (length < 1e-6)[..., None]
        if shown is not None:
            gone = gone | ~np.asarray(shown, dtype=bool)[:, None, None]
        body_s = np.where(gone, 0.0, body_s)
        cap_a_s = np.where(gone, 0.0, cap_a_s)
        cap_b_s = np.where(gone, 0.0, cap_b_s)
        out_v = []
        out_n = []
        for (lv, ln), scale, origin in ((self._cyl, body_s, a), (self._sph, cap_a_s, cap_a_o),
                                        (self._sph, cap_b_s, cap_b_o)):
            v, nrm = _place(lv, ln, scale, rot, origin)
            out_v.append(v)
            out_n.append(nrm)
        buf = self._buf.reshape(self.n, -1, 10)
        buf[:, :, :3] = np.concatenate(out_v, axis=1)
        buf[:, :, 3:6] = np.concatenate(out_n, axis=1)
        _write_rows(self.root, self._buf)
        root = p[:, 0]  # (n, 3)
        spread = np.max(np.hypot(p[:, :, 0] - root[:, :1], p[:, :, 1] - root[:, 1:2]), axis=1)
        r = np.maximum(self.config.shadow_radius_m, 0.8 * spread)
        if shown is not None:
            r = np.where(shown, r, 0.0)
        sh = self._shadow_buf.reshape(self.n, -1, 7)
        sh[:, :, 0] = root[:, None, 0] + r[:, None] * self._disc[None, :, 0]
        sh[:, :, 1] = root[:, None, 1] + r[:, None] * self._disc[None, :, 1]
        sh[:, :, 2] = self.config.shadow_lift_m
        _write_rows(self.shadow, self._shadow_buf)

    def _side_vectors(self, p: np.ndarray, unit: np.ndarray) -> np.ndarray:
        """Unit vectors ``(n, K, 3)`` across each bone: the shoulder (or hip) line for the
        torso, any stable perpendicular for round limbs."""
        if self._shoulders is not None:
            across = p[:, self._shoulders[0]] - p[:, self._shoulders[1]]
        elif self._hips is not None:
            across = p[:, self._hips[0]] - p[:, self._hips[1]]
        else:
            across = np.tile((1.0, 0.0, 0.0), (len(p), 1))
        ref = np.broadcast_to(across[:, None, :], unit.shape).copy()
        # Where a bone runs along the reference line use the world vertical instead.
        dot = np.einsum("nkj,nkj->nk", ref, unit)
        weak = np.abs(dot) > 0.9 * np.linalg.norm(ref, axis=2)
        ref[weak] = (0.0, 0.0, 1.0)
        side = ref - np.einsum("nkj,nkj->nk", ref, unit)[..., None] * unit
        n = np.linalg.norm(side, axis=2)
        bad = n < 1e-6
        side[bad] = np.cross(unit[bad], (0.0, 1.0, 0.0))
        return side / np.maximum(np.linalg.norm(side, axis=2), 1e-9)[..., None]


class Avatar(Figures):
    """The player's figure: one ``Figures`` in the config's clothes; ``update(joints (J, 3))``."""

    def __init__(
        self,
        parent: NodePath,
        parents: np.ndarray,
        joint_names: Sequence[str],
        config: ViewerConfig = VIEWER_DEFAULTS,
        lit_gamma: float = 1.0,
        rest: np.ndarray | None = None,
    ) -> None:
        super().__init__(parent, parents, joint_names, 1, config, lit_gamma, rest,
                         name="avatar")


def _place(local_v: np.ndarray, local_n: np.ndarray, scale: np.ndarray, rot: np.ndarray,
           origin: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and unit normals ``(n, K * V, 3)`` of a unit mesh ``local_v, local_n (V, 3)``
    placed once per piece: scaled by ``scale (n, K, 3)`` along the rows of ``rot (n, K, 3, 3)``
    (orthonormal: side, along, front) and moved to ``origin (n, K, 3)``. Normals take the
    inverse scale (the inverse transpose of a scaled rotation)."""
    n, k = scale.shape[:2]
    scale = scale.astype(np.float32)
    v = np.matmul(local_v, scale[..., :, None] * rot)
    v += origin[:, :, None, :].astype(np.float32)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = np.where(scale > 0.0, np.float32(1.0) / scale, np.float32(0.0))
    nrm = np.matmul(local_n, inv[..., :, None] * rot)
    length = np.sqrt(np.einsum("...j,...j->...", nrm, nrm))
    nrm /= np.maximum(length, 1e-12)[..., None]
    return v.reshape(n, -1, 3), nrm.reshape(n, -1, 3)


def _write_rows(node: NodePath, rows: np.ndarray) -> None:
    """Copy ``rows (V, C)`` float32 over the vertex array of the one mesh under ``node``."""
    geom = node.node().modifyGeom(0)
    vdata = geom.modifyVertexData()
    handle = vdata.modifyArray(0)
    memoryview(handle).cast("B")[:] = np.ascontiguousarray(rows).data.cast("B")


def _unbounded(node: NodePath) -> None:
    """Never cull ``node``: its vertices move every frame and its bounds would go stale."""
    node.node().setBounds(OmniBoundingVolume())
    node.node().setFinal(True)
