"""``ClaeAppModel``: a ``HoverModel`` that also does what the CLAE firmware app shows a
ground station, so ``clae hw deploy`` / ``fly`` work against ``clae hw sim``:

* obstacle and camera lists uploaded over the app channel are parsed as
  ``firmware/app/src/clae_app_obstacles.c`` does (staged rows, applied when the last packet
  of a list arrives, ``[2]`` / ``[4]`` clear) and their counts logged as
  ``claeCtl.obstacles`` / ``claeCtl.cameras``;
* ``claeCtl.mode`` follows ``clae.enable`` (1 flying, 0 off); nothing of the core runs, so
  the edit params and latents stay as ``set_log`` leaves them.

``with_weights_hash(tocs, value)`` gives the read-only uint32 param ``clae.wHash`` (the
weights' source hash, which the firmware computes from its compiled header) the value
``value``, appending it for an app source that does not declare it.
"""

from __future__ import annotations

import struct
from collections.abc import Mapping
from typing import Any

from clae_hw.appsource import FirmwareTocs
from clae_hw.sitl.hover import HoverModel
from clae_hw.toc import PARAM_RONLY, PARAM_TYPE_NAMES, Toc, TocEntry

MAX_OBSTACLES, MAX_CAMERAS = 32, 8
LOG_PARAMS = 32  # CLAE_APP_LOG_PARAMS: the claeEdit.p log variables
# the core's edit_form ids (CLAE_EDIT_* in firmware/core/clae_config.h) -> the edit forms
EDIT_FORM_IDS = {1: "affine", 2: "multiplicative"}
WEIGHTS_HASH = ("clae", "wHash")


class ClaeAppModel(HoverModel):
    """A ``HoverModel`` with the app's obstacle / camera uploads and mode."""

    def __init__(self, params: Mapping[str, float] | None = None,
                 start: tuple[float, float, float] = (0.0, 0.0, 0.0), **kwargs: Any) -> None:
        super().__init__(params=params, start=start, **kwargs)
        self._staged_obstacles: list[tuple[float, float]] = [(0.0, 0.0)] * MAX_OBSTACLES
        self._staged_cameras: list[tuple[float, ...]] = [(0.0,) * 4] * MAX_CAMERAS
        self.obstacles: list[tuple[float, float]] = []
        self.cameras: list[tuple[float, ...]] = []

    def set_param(self, name: str, value: float) -> None:
        """Store it; ``clae.enable`` also sets ``claeCtl.mode``."""
        super().set_param(name, value)
        if name == "clae.enable":
            self.set_log("claeCtl.mode", 1 if value else 0)

    def on_appchannel(self, data: bytes) -> None:
        """Record it and apply obstacle / camera uploads as the app does."""
        super().on_appchannel(data)
        with self._lock:
            self._apply(bytes(data))
            self.logs["claeCtl.obstacles"] = len(self.obstacles)
            self.logs["claeCtl.cameras"] = len(self.cameras)

    def _apply(self, p: bytes) -> None:
        if not p:
            return
        if p[0] == 2:
            self.obstacles = []
        elif p[0] == 4:
            self.cameras = []
        elif len(p) >= 4 and p[0] in (1, 3):
            first, total, n = p[1], p[2], p[3]
            row = 8 if p[0] == 1 else 16
            if n > (3 if p[0] == 1 else 1) or len(p) != 4 + row * n:
                return
            staged = self._staged_obstacles if p[0] == 1 else self._staged_cameras
            for i in range(n):
                if first + i < len(staged):
                    staged[first + i] = struct.unpack("<" + "f" * (row // 4),
                                                      p[4 + row * i:4 + row * (i + 1)])
            if first + n == total:
                rows = list(staged[:min(total, len(staged))])
                if p[0] == 1:
                    self.obstacles = rows  # type: ignore[assignment]
                else:
                    self.cameras = rows


def with_weights_hash(tocs: FirmwareTocs, value: int) -> FirmwareTocs:
    """``tocs`` with ``clae.wHash`` (read-only uint32, default ``value``) appended, unless
    the app source already declares it (then only its default changes)."""
    name = ".".join(WEIGHTS_HASH)
    entries = [TocEntry(e.group, e.name, e.type, value) if e.full_name == name else e
               for e in tocs.params]
    if name not in tocs.params:
        entries.append(TocEntry(*WEIGHTS_HASH, PARAM_TYPE_NAMES["PARAM_UINT32"] | PARAM_RONLY,
                                value))
    return FirmwareTocs(params=Toc(entries, "param"), logs=tocs.logs, warnings=tocs.warnings)
