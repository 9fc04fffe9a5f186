"""Motion clips as numpy arrays, read by the same readers as ``vms motion inspect``."""

from __future__ import annotations

from os import PathLike
from typing import Any

from . import _native


def load(spec: str | PathLike, ground: bool = False) -> dict[str, Any]:
    """The first clip ``spec`` names: a motion file (LAFAN1-style CSV, PBHC/ASAP or GMT
    pickle, NPZ), a stored dataset clip (``.safetensors``) or ``"builtin:NAME"``, resampled
    to 50 Hz, as a dict of numpy arrays: ``root_pos`` (T × 3, m), ``root_quat_xyzw`` (T × 4),
    ``dof_pos`` (T × 23, rad, the VMS joint order of ``vms.robot.info()["joint_names"]``),
    ``root_lin_vel``, ``root_ang_vel``, ``dof_vel``, ``keybody_pos`` (T × K × 3, world),
    ``lowest_z`` (T), and ``name``, ``fps``, ``format``, ``source_fps``, ``source_frames``,
    ``warnings``. ``ground=True`` shifts the clip so that its stance soles rest on the floor
    (``vms motion import --ground``). A malformed file raises ``ValueError`` naming it."""
    return load_all(spec, ground)[0]


def load_all(spec: str | PathLike, ground: bool = False) -> list[dict[str, Any]]:
    """Every clip of ``spec`` (a PBHC pickle may hold several), as :func:`load` gives one."""
    return _native.load_motion(str(spec), ground)
