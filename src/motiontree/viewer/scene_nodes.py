"""The level as Panda3D nodes: floor, obstacle boxes by kind, moving boxes, goal marker, lights.

Glossary:
- Input is a core ``Scene`` (+Y up, metres; boxes ``(B, 6)`` ``[minx, miny, minz, maxx, maxy,
  maxz]``); every point goes through ``coords.to_panda`` once, here.
- The floor is the scene's bounds with a procedurally generated checker texture of
  ``floor_tile_m`` squares; the ground beyond the bounds is a plain darker surround.
- Boxes are drawn in the colour of their kind (``ViewerConfig.kind_colours``), all boxes of
  the level in one mesh.
- Moving boxes (``Scene.moving``) are one node each under ``moving``: a mesh of the box's size
  with its minimum corner at the node's origin, placed each frame where its path puts it at
  the simulation time (``SceneNodes.update``), in the colour of its kind.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from panda3d.core import (
    AmbientLight,
    DirectionalLight,
    NodePath,
    SamplerState,
    Texture,
)

from motiontree.scene.moving import moving_boxes_at
from motiontree.viewer.config import VIEWER_DEFAULTS, ViewerConfig
from motiontree.viewer.coords import to_panda
from motiontree.viewer.geometry import (
    box_arrays,
    cylinder_arrays,
    disc_arrays,
    facing,
    make_mesh,
    translucent,
)

_TEXTURE_PX = 256  # texels across the two-by-two-tile checker texture


def checker_image(config: ViewerConfig = VIEWER_DEFAULTS, size: int = _TEXTURE_PX) -> np.ndarray:
    """RGB texture ``(size, size, 3)`` float in [0, 1]: two by two floor tiles with a thin
    grout line around each tile."""
    half = size // 2
    y, x = np.mgrid[0:size, 0:size]
    checker = ((x // half) + (y // half)) % 2
    a = np.array(config.floor_colours[0][:3])
    b = np.array(config.floor_colours[1][:3])
    img = np.where(checker[..., None] == 0, a, b)
    line = max(1, size // 128)
    edge = ((x % half) < line) | ((y % half) < line)
    img[edge] = config.floor_line_colour[:3]
    return img


def _texture(img: np.ndarray, name: str, trilinear: bool = False, anisotropy: int = 1
             ) -> Texture:
    """An RGB texture from ``img (H, W, 3)`` float in [0, 1], repeating, mipmapped
    (``trilinear``: blend two mipmap levels; ``anisotropy``: the anisotropic degree)."""
    h, w = img.shape[:2]
    rgb = np.clip(np.round(img * 255.0), 0, 255).astype(np.uint8)
    tex = Texture(name)
    tex.setup2dTexture(w, h, Texture.T_unsigned_byte, Texture.F_rgb)
    # Panda keeps rows bottom first.
    tex.setRamImageAs(np.ascontiguousarray(rgb[::-1]).tobytes(), "RGB")
    tex.setWrapU(SamplerState.WM_repeat)
    tex.setWrapV(SamplerState.WM_repeat)
    tex.setMinfilter(SamplerState.FT_linear_mipmap_linear if trilinear
                     else SamplerState.FT_linear_mipmap_nearest)
    tex.setMagfilter(SamplerState.FT_linear)
    tex.setAnisotropicDegree(max(1, int(anisotropy)))
    return tex


def occluders(boxes: np.ndarray, eye: np.ndarray, points: np.ndarray) -> np.ndarray:
    """``(B,)`` bool: which boxes ``(B, 6)`` a segment from ``eye (3,)`` to one of ``points
    (P, 3)`` passes through (slab test; core axes, metres)."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 6)
    if len(boxes) == 0:
        return np.zeros(0, dtype=bool)
    e = np.asarray(eye, dtype=np.float64).reshape(1, 1, 3)
    d = np.asarray(points, dtype=np.float64).reshape(1, -1, 3) - e  # (1, P, 3)
    lo = boxes[:, None, :3]
    hi = boxes[:, None, 3:]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        inv = 1.0 / d
        t0 = (lo - e) * inv
        t1 = (hi - e) * inv
    # A segment parallel to a slab is inside it for every t, or for none.
    par = d == 0.0
    inside = (e >= lo) & (e <= hi)
    tmin = np.where(par, np.where(inside, -np.inf, np.inf), np.minimum(t0, t1))
    tmax = np.where(par, np.where(inside, np.inf, -np.inf), np.maximum(t0, t1))
    enter = tmin.max(axis=2)
    leave = tmax.min(axis=2)
    hit = (enter < leave) & (leave > 0.0) & (enter < 1.0)
    return hit.any(axis=1)


def _quad(x0: float, y0: float, x1: float, y1: float, z: float) -> tuple[np.ndarray, np.ndarray]:
    """A ground rectangle in Panda axes facing +Z: vertices (4, 3), triangles (2, 3)."""
    v = np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]], dtype=np.float64)
    up = np.tile((0.0, 0.0, 1.0), (4, 1))
    return v, facing(v, np.array([[0, 1, 2], [0, 2, 3]]), up)


def box_colours(kinds: tuple[str, ...], config: ViewerConfig = VIEWER_DEFAULTS) -> np.ndarray:
    """RGBA ``(B, 4)`` per box from its kind (unknown kinds share one colour)."""
    cols = [config.kind_colours.get(k, config.other_kind_colour) for k in kinds]
    return np.array(cols, dtype=np.float64).reshape(-1, 4)


def lit(colours: np.ndarray, lit_gamma: float) -> np.ndarray:
    """RGBA ``(..., 4)`` to hand a renderer that raises lit colours to ``1 / lit_gamma``
    (p3tinydisplay multiplies the colour in twice: give it the square root, ``lit_gamma``
    0.5); alpha is left alone."""
    out = np.array(colours, dtype=np.float64)
    if lit_gamma != 1.0:
        out[..., :3] = np.power(np.clip(out[..., :3], 0.0, 1.0), lit_gamma)
    return out


class SceneNodes:
    """The level under one node: ``root`` holds the floor, the boxes and the goal marker."""

    def __init__(self, scene: Any, parent: NodePath, config: ViewerConfig = VIEWER_DEFAULTS,
                 lit_gamma: float = 1.0):
        self.scene = scene
        self.config = config
        self.lit_gamma = lit_gamma
        self.root = parent.attachNewNode("level")
        self.floor = self._make_floor()
        self.boxes = self._make_boxes()
        self.moving = self._make_moving()
        self.goal = self._make_goal()
        self._goal_gem: NodePath | None = self.goal.find("gem")

    def _make_floor(self) -> NodePath:
        cfg = self.config
        bx0, bz0, bx1, bz1 = (float(v) for v in self.scene.bounds)
        # Core (x, z) -> Panda (x, -z): the floor spans y from -bz1 to -bz0.
        v, t = _quad(bx0, -bz1, bx1, -bz0, 0.0)
        core_z = -v[:, 1]
        uv = np.stack((v[:, 0], core_z), axis=1) / (2.0 * cfg.floor_tile_m)
        up = np.tile((0.0, 0.0, 1.0), (4, 1))
        node = self.root.attachNewNode(make_mesh("floor", v, t, normals=up, uvs=uv))
        node.setTexture(_texture(checker_image(cfg), "floor", cfg.floor_trilinear,
                                 cfg.floor_anisotropy))
        node.setColor(1.0, 1.0, 1.0, 1.0)
        # The surround is the eight outer cells of a 4 x 4 vertex grid whose middle cell is
        # the floor: shared edges and no T-junctions, so no seam shows the sky through.
        m = cfg.surround_margin_m
        xs = (bx0 - m, bx0, bx1, bx1 + m)
        ys = (-bz1 - m, -bz1, -bz0, -bz0 + m)
        parts_v: list[np.ndarray] = []
        parts_t: list[np.ndarray] = []
        for i in range(3):
            for j in range(3):
                if i == 1 and j == 1:
                    continue
                qv, qt = _quad(xs[i], ys[j], xs[i + 1], ys[j + 1], 0.0)
                parts_t.append(qt + 4 * len(parts_v))
                parts_v.append(qv)
        sv = np.concatenate(parts_v)
        sn = np.tile((0.0, 0.0, 1.0), (len(sv), 1))
        sc = lit(np.tile(cfg.surround_colour, (len(sv), 1)), self.lit_gamma)
        self.root.attachNewNode(make_mesh("surround", sv, np.concatenate(parts_t), sn, sc))
        return node

    def _make_boxes(self) -> NodePath:
        node = self.root.attachNewNode("boxes")
        self._box_parts: list[NodePath] = []
        self.faded = np.zeros(self.scene.n_boxes, dtype=bool)
        self._draw_boxes(node)
        return node

    def _draw_boxes(self, node: NodePath) -> None:
        """(Re)build the box meshes: solid boxes, see-through ones (duck-under boxes and the
        boxes now faded because they hide the avatar)."""
        for p in self._box_parts:
            p.removeNode()
        self._box_parts = []
        boxes = np.asarray(self.scene.boxes, dtype=np.float64).reshape(-1, 6)
        if len(boxes) == 0:
            return
        cfg = self.config
        colours = box_colours(self.scene.kinds, cfg)
        duck = np.asarray(self.scene.duck_under, dtype=bool)
        parts = (
            ("solid", ~duck & ~self.faded, 1.0),
            ("duck_under", duck & ~self.faded, cfg.duck_under_alpha),
            ("faded", self.faded, cfg.occluder_alpha),
        )
        for name, sel, alpha in parts:
            if not sel.any():
                continue
            a = to_panda(boxes[sel, :3])
            b = to_panda(boxes[sel, 3:])
            v, n, t = box_arrays(np.minimum(a, b), np.maximum(a, b))
            cols = np.repeat(colours[sel], 24, axis=0)
            top = n[:, 2] > 0.5
            cols[top, :3] *= cfg.box_top_shade
            child = node.attachNewNode(make_mesh(name, v, t, n, lit(cols, self.lit_gamma)))
            if alpha < 1.0:
                child.setAlphaScale(alpha)
                translucent(child, 20)
            self._box_parts.append(child)

    def fade_occluders(self, eye: np.ndarray, points: np.ndarray) -> bool:
        """See-through for the boxes that cut a sight line from ``eye (3,)`` to any of
        ``points (P, 3)`` (core axes, metres); returns True when the set changed."""
        hide = occluders(self.scene.boxes, eye, points) & ~np.asarray(self.scene.duck_under)
        if np.array_equal(hide, self.faded):
            return False
        self.faded = hide
        self._draw_boxes(self.boxes)
        return True

    def _make_moving(self) -> NodePath:
        """One node per moving box, placed at time 0."""
        node = self.root.attachNewNode("moving")
        mv = self.scene.moving
        self._moving_parts: list[NodePath] = []
        colours = box_colours(mv.kinds, self.config)
        for m in range(mv.n_boxes):
            a = to_panda(np.zeros(3))
            b = to_panda(mv.size[m])
            v, n, t = box_arrays(np.minimum(a, b), np.maximum(a, b))
            cols = np.repeat(colours[m : m + 1], 24, axis=0)
            cols[n[:, 2] > 0.5, :3] *= self.config.box_top_shade
            part = node.attachNewNode(make_mesh(f"moving_{m}", v, t, n,
                                                lit(cols, self.lit_gamma)))
            self._moving_parts.append(part)
        self.place_moving(0.0)
        return node

    def place_moving(self, t_s: float) -> None:
        """Put every moving box where its path has it at simulation time ``t_s`` (seconds)."""
        if not self._moving_parts:
            return
        corners = to_panda(moving_boxes_at(self.scene.moving, t_s)[:, :3])
        for part, p in zip(self._moving_parts, corners, strict=True):
            part.setPos(float(p[0]), float(p[1]), float(p[2]))

    def _make_goal(self) -> NodePath:
        cfg = self.config
        gx, gz, radius = (float(v) for v in self.scene.goal)
        goal = self.root.attachNewNode("goal")
        self._goal_xz = np.array([gx, gz])
        goal.setPos(*to_panda(np.array([gx, 0.0, gz])))
        col = np.array(cfg.goal_colour)
        lift = cfg.shadow_lift_m
        rv, rt = disc_arrays(48, inner=0.86)
        rv = rv * radius + (0.0, 0.0, lift)
        ring = goal.attachNewNode(make_mesh("ring", rv, rt, colours=np.tile(col, (len(rv), 1))))
        dv, dt = disc_arrays(48)
        dc = np.tile(col * (1.0, 1.0, 1.0, 0.0), (len(dv), 1))
        dc[0, 3] = 0.05
        dc[1:, 3] = 0.30
        disc = goal.attachNewNode(make_mesh("disc", dv * radius * 0.86 + (0, 0, lift), dt,
                                            colours=dc))
        cv, _, ct = cylinder_arrays(32)
        # The cylinder runs along +Y; stand it up along +Z and fade it out toward the top.
        cv = np.stack((cv[:, 0] * radius * 0.86, cv[:, 2] * radius * 0.86, cv[:, 1] * 2.2), 1)
        cc = np.tile(col, (len(cv), 1))
        cc[:, 3] = np.where(cv[:, 2] > 1.0, 0.0, 0.22)
        # Both sides of the light column show; seen from inside it is the same glow.
        column = goal.attachNewNode(make_mesh("column", cv, np.concatenate((ct, ct[:, ::-1])),
                                              colours=cc))
        gem = goal.attachNewNode(self._gem_node())
        gem.setPos(0.0, 0.0, 2.0)
        gem.setName("gem")
        for n in (ring, disc, column):
            n.setLightOff()
        translucent(disc, 5)
        # The light column goes last: it stands up, and whatever it wrote into the depth
        # buffer first would hide the floor's overlay inside it.
        translucent(column, 30)
        return goal

    def _gem_node(self) -> Any:
        """A small lit octahedron that floats and spins over the goal."""
        r, h = 0.16, 0.26
        tips = np.array([[0, 0, h], [0, 0, -h]], dtype=np.float64)
        rim = np.array([[r, 0, 0], [0, r, 0], [-r, 0, 0], [0, -r, 0]], dtype=np.float64)
        verts, normals = [], []
        for tip in tips:
            for k in range(4):
                tri = np.array([tip, rim[k], rim[(k + 1) % 4]])
                nrm = np.cross(tri[1] - tri[0], tri[2] - tri[0])
                nrm /= np.linalg.norm(nrm)
                if nrm @ (tri.mean(axis=0)) < 0:
                    nrm = -nrm
                verts.append(tri)
                normals.append(np.tile(nrm, (3, 1)))
        v = np.concatenate(verts)
        n = np.concatenate(normals)
        t = facing(v, np.arange(len(v)).reshape(-1, 3), n)
        cols = lit(np.tile(self.config.goal_colour, (len(v), 1)), self.lit_gamma)
        return make_mesh("gem", v, t, n, cols)

    def place_goal(self, goal: np.ndarray) -> None:
        """Move the goal marker to ``goal (3,)`` (x, z, radius; metres, core axes) when it
        moved; the marker keeps the size it was built with."""
        g = np.asarray(goal, dtype=np.float64)
        if np.array_equal(g[:2], self._goal_xz):
            return
        self._goal_xz = g[:2].copy()
        self.goal.setPos(*to_panda(np.array([g[0], 0.0, g[1]])))

    def update(self, t_s: float) -> None:
        """Animate the goal marker and move the moving boxes to simulation time ``t_s``
        (seconds)."""
        self.place_moving(t_s)
        if self._goal_gem is not None and not self._goal_gem.isEmpty():
            self._goal_gem.setH(math.degrees(t_s * 1.6))
            self._goal_gem.setZ(2.0 + 0.12 * math.sin(t_s * 2.4))


def add_lights(render: NodePath, config: ViewerConfig = VIEWER_DEFAULTS) -> list[NodePath]:
    """Soft light on ``render``: ambient, a warm key light from above and a cool fill."""
    out = []
    amb = AmbientLight("ambient")
    amb.setColor(config.ambient)
    out.append(render.attachNewNode(amb))
    sun = DirectionalLight("sun")
    sun.setColor(config.sun)
    s = render.attachNewNode(sun)
    s.setHpr(*config.sun_hpr_deg)
    out.append(s)
    fill = DirectionalLight("fill")
    fill.setColor(config.fill)
    f = render.attachNewNode(fill)
    f.setHpr(*config.fill_hpr_deg)
    out.append(f)
    for n in out:
        render.setLight(n)
    return out
