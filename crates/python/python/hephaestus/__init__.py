"""The Hephaestus ball-sorting arm from Python: the stack's Rust core with numpy arrays in and out.

Angles are degrees, lengths millimetres, as on the command line. Every error is a
``hephaestus.Error`` (``OutOfReach``, ``OutsideLimits``, ``ConfigError``, ``LinkError``,
``CameraError``) carrying the message the command line prints.

One input gives one answer, a batch a batch, by one rule (``fk``, ``ik``, ``jacobian``): bad
input (a number that is not finite, a wrong shape) raises ``ValueError`` in both; an input with
no answer (out of reach, outside the limits) raises its exception alone, and is a row of NaN in
a batch. Arrays may be in any memory layout (Fortran order, reversed, read-only); a batch too
large for the memory free raises ``MemoryError``; Ctrl-C stops a long batch.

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

# The workstation is on loopback: its requests never go through a proxy the environment names
# (`http_proxy`), which would not reach it.
_LOCAL = urllib.request.build_opener(urllib.request.ProxyHandler({}))


class Workstation(_native.Workstation):
    """The emulated workstation in this process (firmware on UDP, world, camera on HTTP).

    >>> with hephaestus.Workstation() as bench:
    ...     arm = hephaestus.connect(bench.link)
    ...     bench.put_balls(2)
    """

    def _get(self, url: str, data: bytes | None = None) -> bytes:
        self.check_open()
        method = "GET" if data is None else "POST"
        request = urllib.request.Request(url, method=method, data=data)
        try:
            with _LOCAL.open(request, timeout=10) as answer:
                return answer.read()
        except OSError as e:
            raise Error(f"the workstation at {self.url} did not answer: {e}") from e

    def put_balls(self, n: int = 4, seed: int = 0) -> str:
        """Put ``n`` more balls (1–12) on the board, placed by ``seed``."""
        return self._get(f"{self.url}/balls?n={int(n)}&seed={int(seed)}", b"").decode().strip()

    def hold_board(self, pose: str = "random") -> str:
        """Hold the board up in a new random pose (``random``), or lay it down (``table``)."""
        return self._get(f"{self.url}/board?pose={pose}", b"").decode().strip()

    def truth(self) -> list[dict]:
        """Every ball as the world knows it: ``color``, ``position_mm``, ``in_bin``."""
        return json.loads(self._get(f"{self.url}/truth"))["balls"]

    def frame(self):
        """The mounted camera's current view as an ``(H, W, 3)`` uint8 RGB array."""
        return decode_image(self._get(self.camera_url))
