"""HandrailCrawl's per-period geometry, one compiled call each: the anchors nearest the
grippers, and the observation's numbers.

A control period's Python (monitors, observation) is what the environment adds to the
1 kHz loop's MuJoCo steps; done with numpy it is some forty small array operations. These
two functions are plain Python loops over a few dozen numbers, compiled with numba where
the trial's compiled loop loads (:func:`microgait.execution.kernel.available`); elsewhere
they run as they are (slower, and the same numbers: the same IEEE operations in the same
order).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

import numpy as np

from microgait.execution import kernel

log = logging.getLogger(__name__)


def nearest_anchors(centres: np.ndarray, anchor_xyz: np.ndarray, out: np.ndarray) -> None:
    """Per gripper, the indices of its ``out.shape[1]`` nearest anchors, nearest first
    (ties: the lower index first), written to ``out``.

    Args:
        centres: (L, 3) gripper centres, world [m].
        anchor_xyz: (A, 3) anchor positions, world [m]; A >= out.shape[1].
        out: (L, K) integer array.
    """
    n_near = out.shape[1]
    dist = np.empty(n_near)
    for g in range(centres.shape[0]):
        dist[:] = np.inf
        for a in range(anchor_xyz.shape[0]):
            dx = anchor_xyz[a, 0] - centres[g, 0]
            dy = anchor_xyz[a, 1] - centres[g, 1]
            dz = anchor_xyz[a, 2] - centres[g, 2]
            d = dx * dx + dy * dy + dz * dz
            if d < dist[n_near - 1]:
                j = n_near - 1
                while j > 0 and d < dist[j - 1]:
                    dist[j] = dist[j - 1]
                    out[g, j] = out[g, j - 1]
                    j -= 1
                dist[j] = d
                out[g, j] = a


def fill_observation(
    out: np.ndarray,
    state: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    sensors: tuple[np.ndarray, np.ndarray, np.ndarray],
    grippers: tuple[np.ndarray, np.ndarray, np.ndarray],
    base: tuple[np.ndarray, np.ndarray, float],
    anchors: tuple[np.ndarray, np.ndarray, np.ndarray],
    margin: tuple[float, float],
) -> None:
    """Write HandrailCrawl's observation numbers to ``out`` (float32), in the order
    joint positions, joint velocities, base state (13), touch (L), range (L), gripper
    poses (L x 9), anchor poses (L x K x 9), margin.

    Args (tuples, unpacked in this order):
        state: ``q, qd`` (J,) the limb joints, ``qpos7`` (7,) and ``qvel6`` (6,) the base.
        sensors: ``sensordata``, ``adr`` (2L,) addresses of the touch then range sensors,
            ``low`` (2L,) their lower clips (0 N; -1 m: nothing in range).
        grippers: ``site_xpos`` (nsite, 3), ``site_xmat`` (nsite, 9), ``sites`` (L,).
        base: ``xpos`` (3,), ``xmat`` (3, 3) of the base body, ``x_start`` [m].
        anchors: ``positions`` (A, 3), ``rotations`` (A, 3, 3), ``nearest`` (L, K).
        margin: the smallest wrench margin so far and its clip [N].
    """
    q, qd, qpos7, qvel6 = state
    sensordata, adr, low = sensors
    site_xpos, site_xmat, sites = grippers
    bp, bR, x_start = base
    anchor_p, anchor_R, nearest = anchors
    margin_n, cap = margin
    i = 0
    for j in range(q.shape[0]):
        out[i] = q[j]
        i += 1
    for j in range(qd.shape[0]):
        out[i] = qd[j]
        i += 1
    for j in range(7):
        out[i] = qpos7[j] - x_start if j == 0 else qpos7[j]
        i += 1
    for j in range(6):
        out[i] = qvel6[j]
        i += 1
    for j in range(adr.shape[0]):
        out[i] = max(sensordata[adr[j]], low[j])
        i += 1
    # the world poses: the grippers', then their nearest anchors'
    n_poses = sites.shape[0] + nearest.size
    P = np.empty((n_poses, 3))
    Rs = np.empty((n_poses, 3, 3))
    m = 0
    for k in range(sites.shape[0]):
        s = sites[k]
        for r in range(3):
            P[m, r] = site_xpos[s, r]
            for c in range(3):
                Rs[m, r, c] = site_xmat[s, 3 * r + c]
        m += 1
    for k in range(nearest.shape[0]):
        for n in range(nearest.shape[1]):
            P[m] = anchor_p[nearest[k, n]]
            Rs[m] = anchor_R[nearest[k, n]]
            m += 1
    # in the base frame: position, rotation columns 0 and 1; sum_j bR[j, r] * v[j]
    for m in range(n_poses):
        for r in range(3):
            out[i + r] = (
                bR[0, r] * (P[m, 0] - bp[0])
                + bR[1, r] * (P[m, 1] - bp[1])
                + bR[2, r] * (P[m, 2] - bp[2])
            )
            for c in range(2):
                out[i + 3 * (c + 1) + r] = (
                    bR[0, r] * Rs[m, 0, c] + bR[1, r] * Rs[m, 1, c] + bR[2, r] * Rs[m, 2, c]
                )
        i += 9
    out[i] = min(max(margin_n, -cap), cap)


def _compiled() -> tuple[Callable[..., None], Callable[..., None]]:
    """The two functions compiled (numba caches the machine code on disk), or as they are
    where the compiled 1 kHz loop does not load."""
    plain = (nearest_anchors, fill_observation)
    if not kernel.available():
        return plain
    import numba

    for cache in (True, False):
        try:
            nearest = numba.njit(cache=cache, nogil=True)(nearest_anchors)
            fill = numba.njit(cache=cache, nogil=True)(fill_observation)
            _warm(nearest, fill)
            return nearest, fill
        except Exception as exc:  # noqa: BLE001 - e.g. no writable cache: try without
            log.debug("compiling the observation (cache=%s) failed: %s", cache, exc)
    return plain


def _warm(nearest: Any, fill: Any) -> None:
    """Compile (or load) both for the argument types an episode uses."""
    v3, m3, i = np.zeros(3), np.eye(3), np.zeros(1, dtype=np.int64)
    out = np.zeros((1, 1), dtype=np.int64)
    nearest(np.zeros((1, 3)), np.zeros((1, 3)), out)
    fill(
        np.zeros(64, dtype=np.float32),
        (np.zeros(1), np.zeros(1), np.zeros(7), np.zeros(6)),
        (np.zeros(2), np.zeros(2, dtype=np.int64), np.zeros(2)),
        (np.zeros((1, 3)), np.zeros((1, 9)), i),
        (v3, m3, 0.0),
        (np.zeros((1, 3)), np.zeros((1, 3, 3)), out),
        (0.0, 1.0),
    )


_FUNCTIONS: tuple[Callable[..., None], Callable[..., None]] | None = None


def functions() -> tuple[Callable[..., None], Callable[..., None]]:
    """``(nearest_anchors, fill_observation)``, compiled where numba loads (once per
    process)."""
    global _FUNCTIONS
    if _FUNCTIONS is None:
        _FUNCTIONS = _compiled()
    return _FUNCTIONS
