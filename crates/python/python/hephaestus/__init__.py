"""The Hephaestus ball-sorting arm from Python: the stack's Rust core with numpy arrays in and out.

Angles are degrees, lengths millimetres, as on the command line. Every error is a
``hephaestus.Error`` (``OutOfReach``, ``OutsideLimits``, ``ConfigError``, ``LinkError``,
``CameraError``) carrying the message the command line prints.

>>> import hephaestus
>>> arm = hephaestus.ArmModel()
>>> p = arm.fk([0, 30, -20])
>>> q = arm.ik(p)
"""

from __future__ import annotations

import json
import urllib.request

from . import _native
from ._native import (
    ArmModel,
    Arm,
    Camera,
    CameraError,
    ConfigError,
    Error,
    LinkError,
    OutOfReach,
    OutsideLimits,
    calibrate_intrinsics,
    connect,
    decode_image,
    detect,
    load_image,
    trajectory,
)

__all__ = [
    "Arm",
    "ArmModel",
    "Camera",
    "CameraError",
    "ConfigError",
    "Error",
    "LinkError",
    "OutOfReach",
    "OutsideLimits",
    "Workstation",
    "calibrate_intrinsics",
    "connect",
    "decode_image",
    "detect",
    "load_image",
    "trajectory",
]


class Workstation(_native.Workstation):
    """The emulated workstation in this process (firmware on UDP, world, camera on HTTP).

    >>> with hephaestus.Workstation() as bench:
    ...     arm = hephaestus.connect(bench.link)
    ...     bench.put_balls(2)
    """

    def _post(self, path: str) -> str:
        request = urllib.request.Request(self.url + path, method="POST", data=b"")
        with urllib.request.urlopen(request, timeout=10) as answer:
            return answer.read().decode().strip()

    def put_balls(self, n: int = 4, seed: int = 0) -> str:
        """Put ``n`` more balls (1–12) on the board, placed by ``seed``."""
        return self._post(f"/balls?n={int(n)}&seed={int(seed)}")

    def hold_board(self, pose: str = "random") -> str:
        """Hold the board up in a new random pose (``random``), or lay it down (``table``)."""
        return self._post(f"/board?pose={pose}")

    def truth(self) -> list[dict]:
        """Every ball as the world knows it: ``color``, ``position_mm``, ``in_bin``."""
        with urllib.request.urlopen(self.url + "/truth", timeout=10) as answer:
            return json.loads(answer.read())["balls"]

    def frame(self):
        """The mounted camera's current view as an ``(H, W, 3)`` uint8 RGB array."""
        with urllib.request.urlopen(self.camera_url, timeout=10) as answer:
            return decode_image(answer.read())
