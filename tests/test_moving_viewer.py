"""The viewer draws moving boxes where their paths put them at the shown time
(motiontree.viewer.scene_nodes), without opening a window."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("panda3d")

from panda3d.core import NodePath  # noqa: E402  (after the skip: panda3d is an optional extra)

from motiontree.scene import builtin_scene  # noqa: E402
from motiontree.scene.moving import moving_boxes_at  # noqa: E402
from motiontree.viewer.coords import to_panda  # noqa: E402
from motiontree.viewer.scene_nodes import SceneNodes  # noqa: E402


def _extent(node: NodePath, root: NodePath) -> np.ndarray:
    lo, hi = node.getTightBounds(root)
    return np.array([[lo[0], lo[1], lo[2]], [hi[0], hi[1], hi[2]]])


@pytest.mark.parametrize("t_s", [0.0, 3.0, 6.5, 9.9, 31.0])
def test_moving_boxes_are_drawn_where_they_are_at_the_shown_time(t_s):
    """After ``update(t)`` each moving box's mesh covers exactly its box at time t."""
    scene = builtin_scene("doors")
    root = NodePath("render")
    level = SceneNodes(scene, root)
    level.update(t_s)
    boxes = moving_boxes_at(scene.moving, t_s)
    parts = level.moving.getChildren()
    assert len(parts) == scene.moving.n_boxes == 2
    for part, box in zip(parts, boxes, strict=True):
        a, b = to_panda(box[:3]), to_panda(box[3:])
        want = np.stack((np.minimum(a, b), np.maximum(a, b)))
        np.testing.assert_allclose(_extent(part, root), want, atol=1e-5)


def test_static_scene_has_no_moving_nodes():
    """A scene without moving boxes draws none, and updating it moves nothing."""
    level = SceneNodes(builtin_scene("maze"), NodePath("render"))
    level.update(2.0)
    assert level.moving.getNumChildren() == 0
