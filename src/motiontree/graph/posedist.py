"""Pose distance between frames of takes: joint point clouds over a short window, compared
after the best rigid motion on the ground (after Kovar, Gleicher and Pighin, "Motion Graphs",
SIGGRAPH 2002).

Glossary:
- Axes: +Y up, ground y = 0, metres. A rigid motion on the ground is a rotation about +Y by
  ``theta`` (radians, positive turns +Z toward +X, as headings do) followed by a translation
  ``(tx, tz)``: ``x' = x cos theta + z sin theta + tx``, ``z' = -x sin theta + z cos theta + tz``.
- Window of frame ``i``: ``K`` frames of the same take, ``step`` frames apart, the ``half =
  K // 2``-th of them at ``i`` (frames ``i + step * (k - half)``, ``k = 0 .. K - 1``), all
  ``J`` joints: ``M = K * J`` points. A step above 1 keeps the window as long in time at high
  frame rates without comparing four times as many nearly equal frames. Point weights
  ``w (M,)`` are non-negative and sum to 1.
- Window distance of frames ``i`` and ``j``: the weighted root-mean-square distance (metres)
  between window ``i``'s points and window ``j``'s points moved by the rigid ground motion
  that brings them closest. Zero for identical windows; unchanged when either take is moved
  or turned on the ground.
- Closed form used for all pairs at once: write a window's points as the complex numbers
  ``q = x + i z`` (centred on their weighted mean) and heights ``y``. For windows ``a`` and
  ``b`` the best rotation brings ``sum w conj(q_a) q_b`` onto the real axis, so the squared
  distance is ``S_a + S_b - 2 |sum w conj(q_a) q_b| - 2 sum w y_a y_b`` with
  ``S = sum w (|q|^2 + y^2)``: one complex and one real matrix product over all pairs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class WindowFeatures:
    """Every valid frame's window, centred on the ground, ready for all-pairs distances.

    ``frame`` lists the take frame each row belongs to; rows are the frames whose whole window
    lies inside the take (and after its first usable frame).
    """

    frame: np.ndarray  # (N,) int64 take frame at the window's centre
    q: np.ndarray  # (N, M) complex128 centred ground points x + i z, metres
    y: np.ndarray  # (N, M) float64 heights, metres
    s: np.ndarray  # (N,) float64 sum w (|q|^2 + y^2), square metres
    weights: np.ndarray  # (M,) float64, sum 1


def window_weights(n_window: int, joint_weights: np.ndarray) -> np.ndarray:
    """Point weights ``(K * J,)`` float64 for a window of ``n_window`` frames: each frame counts
    alike, joints by ``joint_weights (J,)`` (non-negative, not all zero)."""
    jw = np.asarray(joint_weights, dtype=np.float64).reshape(-1)
    if n_window < 1 or not np.all(jw >= 0.0) or not jw.sum() > 0.0:
        raise ValueError("need at least one window frame and non-negative joint weights")
    w = np.tile(jw, n_window)
    return w / w.sum()


def window_features(
    positions: np.ndarray, n_window: int, weights: np.ndarray, first: int = 0, step: int = 1
) -> WindowFeatures:
    """The windows of one take.

    ``positions (F, J, 3)`` float world joint positions, metres, +Y up; ``n_window`` frames per
    window, ``step`` frames apart; ``weights (n_window * J,)`` from ``window_weights``;
    ``first``: frames before it (e.g. a converter's T-pose) belong to no window. Frames too
    close to either end of the take for a whole window get no row.
    """
    pos = np.asarray(positions, dtype=np.float64)
    n_frames, n_joints = pos.shape[:2]
    half = n_window // 2
    if step < 1:
        raise ValueError(f"step must be at least 1, got {step}")
    centres = np.arange(
        first + step * half, n_frames - step * (n_window - 1 - half), dtype=np.int64
    )
    w = np.asarray(weights, dtype=np.float64)
    if w.shape != (n_window * n_joints,):
        raise ValueError(f"weights must have shape ({n_window * n_joints},), got {w.shape}")
    if len(centres) == 0:
        m = n_window * n_joints
        empty = np.zeros((0, m))
        return WindowFeatures(centres, empty.astype(np.complex128), empty, np.zeros(0), w)
    # (N, K, J, 3) windows as strided views, then flattened to (N, M) points.
    idx = centres[:, None] + step * (np.arange(n_window)[None, :] - half)
    win = pos[idx].reshape(len(centres), n_window * n_joints, 3)
    q = win[..., 0] + 1j * win[..., 2]
    q = q - (q @ w)[:, None]  # centre each window on its weighted mean on the ground
    y = win[..., 1]
    s = (np.abs(q) ** 2 + y**2) @ w
    return WindowFeatures(centres, q, y, s, w)


def distance_rows(a: WindowFeatures, lo: int, hi: int, b: WindowFeatures) -> np.ndarray:
    """Window distances ``(hi - lo, Nb)`` float64, metres, from windows ``lo .. hi - 1`` of ``a``
    to every window of ``b`` (see the module glossary): one complex and one real matrix
    product. Both must use the same weights."""
    if a.weights.shape != b.weights.shape or not np.allclose(a.weights, b.weights):
        raise ValueError("both window sets must use the same window length and weights")
    w = a.weights
    qa = np.conj(a.q[lo:hi]) * w
    d2 = np.abs(qa @ b.q.T)
    d2 += (a.y[lo:hi] * w) @ b.y.T
    d2 *= -2.0
    d2 += a.s[lo:hi, None]
    d2 += b.s[None, :]
    np.maximum(d2, 0.0, out=d2)
    return np.sqrt(d2, out=d2)


def distance_matrix(a: WindowFeatures, b: WindowFeatures | None = None) -> np.ndarray:
    """All window distances ``(Na, Nb)`` float64, metres, between ``a`` and ``b`` (default
    ``a``). Holds the whole matrix: for long takes use ``local_minima``, which works in row
    blocks."""
    b = a if b is None else b
    return distance_rows(a, 0, len(a.frame), b)


def pair_distances(
    a: WindowFeatures, rows_a: np.ndarray, b: WindowFeatures, rows_b: np.ndarray
) -> np.ndarray:
    """Window distances ``(n,)`` float64, metres, of the row pairs ``(rows_a[k], rows_b[k])``."""
    ia = np.asarray(rows_a, dtype=np.int64)
    ib = np.asarray(rows_b, dtype=np.int64)
    w = a.weights
    g = np.abs(np.sum(np.conj(a.q[ia]) * b.q[ib] * w, axis=1))
    c = np.sum(a.y[ia] * b.y[ib] * w, axis=1)
    d2 = a.s[ia] + b.s[ib] - 2.0 * (g + c)
    return np.sqrt(np.maximum(d2, 0.0))


def local_minima(
    a: WindowFeatures,
    b: WindowFeatures,
    threshold_m: float,
    radius: int = 2,
    min_gap: int | None = None,
    block_rows: int = 512,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local minima of the distance matrix of ``a`` and ``b`` below ``threshold_m`` (metres).

    A cell is a local minimum when no cell within ``radius`` rows and columns (a square
    neighbourhood) is smaller. ``min_gap``: for ``a`` and ``b`` from the same take, pairs of
    frames fewer than ``min_gap`` frames apart are left out (near the diagonal every frame
    matches its neighbours trivially). Returns row indices into ``a`` and ``b`` and the
    distances, each ``(n,)``, ordered by row then column.

    The matrix is computed ``block_rows`` rows at a time, with ``radius`` extra rows on each
    side so that minima at block edges see all their neighbours; memory stays proportional to
    ``block_rows * Nb`` however long the takes are.
    """
    # scipy.ndimage takes about 0.4 s to import; only graph building needs it.
    from scipy.ndimage import minimum_filter

    na = len(a.frame)
    found_a: list[np.ndarray] = []
    found_b: list[np.ndarray] = []
    found_d: list[np.ndarray] = []
    size = 2 * radius + 1
    for r0 in range(0, na, block_rows):
        r1 = min(na, r0 + block_rows)
        lo, hi = max(0, r0 - radius), min(na, r1 + radius)
        d = distance_rows(a, lo, hi, b)
        if min_gap is not None:
            gap = np.abs(a.frame[lo:hi, None] - b.frame[None, :])
            d[gap < min_gap] = np.inf
        low = minimum_filter(d, size=size, mode="constant", cval=np.inf)
        inner = slice(r0 - lo, r1 - lo)
        hit = (d[inner] <= low[inner]) & (d[inner] < threshold_m)
        i, j = np.nonzero(hit)
        found_a.append(i + r0)
        found_b.append(j)
        found_d.append(d[inner][i, j])
    if not found_a:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros(0)
    return (
        np.concatenate(found_a).astype(np.int64),
        np.concatenate(found_b).astype(np.int64),
        np.concatenate(found_d),
    )


def align_windows(
    pa: np.ndarray, pb: np.ndarray, weights: np.ndarray
) -> tuple[float, float, float]:
    """The rigid ground motion ``(theta, tx, tz)`` (radians, metres) that brings points
    ``pb (M, 3)`` closest to ``pa (M, 3)`` in the weighted least-squares sense (the module
    glossary's convention)."""
    w = np.asarray(weights, dtype=np.float64)
    qa = pa[:, 0] + 1j * pa[:, 2]
    qb = pb[:, 0] + 1j * pb[:, 2]
    ma, mb = qa @ w, qb @ w
    g = (np.conj(qa - ma) * w) @ (qb - mb)
    # x + iz turned by theta (+Z toward +X) is multiplied by exp(-i theta); the best turn makes
    # sum w conj(qa) exp(-i theta) qb real and positive.
    theta = float(np.angle(g))
    t = ma - np.exp(-1j * theta) * mb
    return theta, float(t.real), float(t.imag)


def apply_ground_motion(points: np.ndarray, theta: float, tx: float, tz: float) -> np.ndarray:
    """Points ``(..., 3)`` turned by ``theta`` about +Y, then moved by ``(tx, tz)``."""
    c, s = np.cos(theta), np.sin(theta)
    out = np.array(points, dtype=np.float64)
    x, z = out[..., 0].copy(), out[..., 2].copy()
    out[..., 0] = x * c + z * s + tx
    out[..., 2] = -x * s + z * c + tz
    return out


def window_distance_pair(pa: np.ndarray, pb: np.ndarray, weights: np.ndarray) -> float:
    """Oracle for ``distance_matrix``: one pair of windows ``(M, 3)``, aligned explicitly by
    ``align_windows`` and compared point by point (weighted RMS, metres)."""
    theta, tx, tz = align_windows(pa, pb, weights)
    moved = apply_ground_motion(pb, theta, tx, tz)
    d2 = np.sum((pa - moved) ** 2, axis=-1) @ np.asarray(weights, dtype=np.float64)
    return float(np.sqrt(max(d2, 0.0)))
