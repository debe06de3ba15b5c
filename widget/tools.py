"""The editor's tools on a Rig: kept as an import name; the code is in :mod:`falloff.engine.paint`."""

from __future__ import annotations

from falloff.engine.paint import (
    OPS,
    TARGETS,
    apply_selection,
    clear,
    default_control,
    grow,
    invert,
    pose_control,
    region_mask,
    shrink,
)

__all__ = [
    "OPS",
    "TARGETS",
    "apply_selection",
    "clear",
    "default_control",
    "grow",
    "invert",
    "pose_control",
    "region_mask",
    "shrink",
]
