"""The avatar as a solid figure: one capsule per bone, posed from the joint positions.

Glossary:
- Input each frame: world joint positions ``(J, 3)`` float64, metres, core axes (+Y up), as
  ``FrameState.joints``; the skeleton's ``parents (J,)`` and joint names decide the bones.
- A bone joins a joint to its parent. Its body part (torso, thigh, forearm, ...) is read from
  the child joint's name (the usual BVH names: ``Spine``, ``LeftUpLeg``, ``RightForeArm``, ...),
  and sets the capsule's radii and colour. The torso is an elliptic capsule, wider across the
  shoulders (or hips) than front to back; limbs are round.
- Capsule: a unit cylinder along its local +Y and two spheres capping its ends, all placed by
  one matrix per piece (Panda's row-vector convention: a point times the matrix).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from panda3d.core import LMatrix4f, NodePath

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


class Avatar:
    """Capsule figure under ``root``; ``update(joints)`` poses it (see the module glossary).

    ``lit_gamma``: see ``scene_nodes.lit``.
    """

    def __init__(
        self,
        parent: NodePath,
        parents: np.ndarray,
        joint_names: Sequence[str],
        config: ViewerConfig = VIEWER_DEFAULTS,
        lit_gamma: float = 1.0,
        rest: np.ndarray | None = None,
    ) -> None:
        self.config = config
        self.parents = np.asarray(parents, dtype=np.int64)
        self.root = parent.attachNewNode("avatar")
        segs = bone_segments(self.parents, joint_names, rest, config)
        self.bones = np.array([s[0] for s in segs], dtype=np.int64)
        self._t = np.array([(s[1], s[2]) for s in segs], dtype=np.float64).reshape(-1, 2)
        self.parts = [s[3] for s in segs]
        self.is_head = np.array([p.part == "head" for p in self.parts])
        self._shoulders = _side_joints(joint_names, ("arm", "humerus", "upperarm"))
        self._hips = _side_joints(joint_names, ("upleg", "hipjoint", "femur", "thigh"))
        seg = config.capsule_segments
        cyl = make_mesh("bone", *_with_normals(cylinder_arrays(seg)))
        sph = make_mesh("joint", *_with_normals(sphere_arrays(seg)))
        self._pieces: list[tuple[NodePath, NodePath, NodePath]] = []
        for k, part in enumerate(self.parts):
            holder = self.root.attachNewNode(f"bone_{self.bones[k]}_{k}")
            holder.setColor(*lit(np.array(part.colour), lit_gamma))
            body = holder.attachNewNode(cyl.makeCopy())
            cap_a = holder.attachNewNode(sph.makeCopy())
            cap_b = holder.attachNewNode(sph.makeCopy())
            if part.part == "head":
                cap_b.setColor(*lit(np.array(config.hair_colour), lit_gamma))
            self._pieces.append((body, cap_a, cap_b))
        self.shadow = self._make_shadow(parent)

    def _make_shadow(self, parent: NodePath) -> NodePath:
        v, t = disc_arrays(32)
        cols = np.zeros((len(v), 4))
        cols[0, 3] = self.config.shadow_alpha
        cols[1:, 3] = 0.0
        node = parent.attachNewNode(make_mesh("shadow", v, t, colours=cols))
        node.setLightOff()
        return translucent(node, 0)

    def update(self, joints_core: np.ndarray) -> None:
        """Pose the figure from world joint positions ``(J, 3)`` float64 metres, core axes."""
        p = to_panda(np.asarray(joints_core, dtype=np.float64))
        start = p[self.parents[self.bones]]
        bone = p[self.bones] - start
        a = start + self._t[:, :1] * bone
        b = start + self._t[:, 1:] * bone
        axis = b - a
        length = np.linalg.norm(axis, axis=1)
        unit = axis / np.maximum(length, 1e-9)[:, None]
        side = self._side_vectors(p, unit)
        front = np.cross(side, unit)
        for k in range(len(self.bones)):
            part = self.parts[k]
            body, cap_a, cap_b = self._pieces[k]
            if length[k] < 1e-6:
                body.hide()
                cap_a.hide()
                cap_b.hide()
                continue
            body.show()
            cap_a.show()
            cap_b.show()
            sx, sz = part.side_m, part.front_m
            if self.is_head[k]:
                # The head is one sphere around the middle of its bone, not a capsule; the
                # second sphere is the hair, shifted back and up so the face shows which way
                # the figure looks.
                body.hide()
                r_up = max(sz, 0.5 * length[k] + 0.04)
                centre = 0.5 * (a[k] + b[k])
                cap_a.setMat(_frame(side[k] * sx, unit[k] * r_up, front[k] * sz, centre))
                hair = centre - front[k] * (0.22 * sz) + unit[k] * (0.16 * r_up)
                cap_b.setMat(_frame(side[k] * sx * 1.02, unit[k] * r_up * 0.9,
                                    front[k] * sz * 0.95, hair))
                continue
            body.setMat(_frame(side[k] * sx, axis[k], front[k] * sz, a[k]))
            r_cap = min(sx, sz)
            cap_a.setMat(_frame(side[k] * sx, unit[k] * r_cap, front[k] * sz, a[k]))
            cap_b.setMat(_frame(side[k] * sx, unit[k] * r_cap, front[k] * sz, b[k]))
        root = p[0]
        spread = float(np.max(np.hypot(p[:, 0] - root[0], p[:, 1] - root[1])))
        r = max(self.config.shadow_radius_m, 0.8 * spread)
        self.shadow.setPos(float(root[0]), float(root[1]), self.config.shadow_lift_m)
        self.shadow.setScale(r, r, 1.0)

    def _side_vectors(self, p: np.ndarray, unit: np.ndarray) -> np.ndarray:
        """Unit vectors ``(n, 3)`` across each bone: the shoulder (or hip) line for the torso,
        any stable perpendicular for round limbs."""
        across = np.array([1.0, 0.0, 0.0])
        if self._shoulders is not None:
            across = p[self._shoulders[0]] - p[self._shoulders[1]]
        elif self._hips is not None:
            across = p[self._hips[0]] - p[self._hips[1]]
        ref = np.broadcast_to(across, unit.shape).copy()
        # Where a bone runs along the reference line use the world vertical instead.
        weak = np.abs(np.einsum("ij,ij->i", ref, unit)) > 0.9 * np.linalg.norm(ref, axis=1)
        ref[weak] = (0.0, 0.0, 1.0)
        side = ref - np.einsum("ij,ij->i", ref, unit)[:, None] * unit
        n = np.linalg.norm(side, axis=1)
        bad = n < 1e-6
        side[bad] = np.cross(unit[bad], (0.0, 1.0, 0.0))
        return side / np.maximum(np.linalg.norm(side, axis=1), 1e-9)[:, None]


def _with_normals(arrays: tuple[np.ndarray, np.ndarray, np.ndarray]
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    v, n, t = arrays
    return v, t, n


def _frame(x_axis: np.ndarray, y_axis: np.ndarray, z_axis: np.ndarray, origin: np.ndarray
           ) -> LMatrix4f:
    """Matrix taking local x, y, z (scaled unit vectors) and the origin to these world vectors."""
    return LMatrix4f(
        float(x_axis[0]), float(x_axis[1]), float(x_axis[2]), 0.0,
        float(y_axis[0]), float(y_axis[1]), float(y_axis[2]), 0.0,
        float(z_axis[0]), float(z_axis[1]), float(z_axis[2]), 0.0,
        float(origin[0]), float(origin[1]), float(origin[2]), 1.0,
    )
