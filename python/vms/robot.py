"""The G1's kinematics (the project's URDF, 23 controlled joints, wrists locked)."""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _native


def info() -> dict[str, Any]:
    """Joint names (the VMS order), link names (the rows of :func:`fk`), keybody names and
    their link indices, joint limits and the default pose."""
    return _native.robot_info()


def fk(root_pos, root_quat_xyzw, dof_pos) -> tuple[np.ndarray, np.ndarray]:
    """World positions (L × 3) and orientations (L × 4, xyzw) of every link for one pose: root
    position (3), root orientation (4, xyzw) and the 23 joint angles. With T poses (T × 3,
    T × 4, T × 23) the results are T × L × 3 and T × L × 4."""
    p = np.asarray(root_pos, dtype=np.float64)
    q = np.asarray(root_quat_xyzw, dtype=np.float64)
    j = np.asarray(dof_pos, dtype=np.float64)
    if p.ndim == 1:
        return _native.fk(np.ascontiguousarray(p), np.ascontiguousarray(q), np.ascontiguousarray(j))
    if not (p.ndim == q.ndim == j.ndim == 2 and len(p) == len(q) == len(j)):
        raise ValueError(
            f"fk: expected T × 3, T × 4, T × 23 arrays, got {p.shape}, {q.shape}, {j.shape}"
        )
    out = [
        _native.fk(np.ascontiguousarray(a), np.ascontiguousarray(b), np.ascontiguousarray(c))
        for a, b, c in zip(p, q, j)
    ]
    return np.stack([o[0] for o in out]), np.stack([o[1] for o in out])
