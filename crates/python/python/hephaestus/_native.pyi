"""Type stubs of ``hephaestus._native``, the Rust core (re-exported by ``hephaestus``)."""

from os import PathLike
from typing import Any, Optional, Sequence, Tuple, Union, overload

import numpy as np
import numpy.typing as npt

_Path = Union[str, PathLike[str]]
_Point = Union[Sequence[float], npt.NDArray[np.floating[Any]]]
_Image = npt.NDArray[np.uint8]

class Error(Exception):
    """Every error the Hephaestus stack raises; the message is the command line's."""

class OutOfReach(Error):
    """A tool position the arm cannot reach."""

class OutsideLimits(Error):
    """Joint angles outside the joints' limits (or a move that would pass them)."""

class ConfigError(Error):
    """A configuration, camera or extrinsics file that is unreadable or wrong (key and line named)."""

class LinkError(Error):
    """The arm's link would not open, or stopped answering."""

class CameraError(Error):
    """A camera, a photo or a calibration that cannot be used."""

class ArmModel:
    """The arm's kinematic model: the built-in Hephaestus arm, or a configuration's ``[arm]``."""

    def __init__(self) -> None: ...
    @staticmethod
    def from_config(path: _Path) -> ArmModel:
        """The arm of the configuration file at ``path`` (its ``[arm]`` section)."""
    @property
    def joint_limits_deg(self) -> list[list[float]]:
        """Each joint's ``[min, max]`` (degrees)."""
    def fk(self, q_deg: _Point) -> npt.NDArray[np.float64]:
        """Tool position (mm) at ``q_deg``: ``(3,)`` for one pose (``OutsideLimits`` beyond the
        limits), ``(N, 3)`` for an ``(N, 3)`` batch (NaN rows beyond the limits)."""
    @overload
    def ik(
        self, tool_mm: Sequence[float], seed_deg: Optional[Sequence[float]] = None, solver: str = "analytic"
    ) -> npt.NDArray[np.float64]: ...
    @overload
    def ik(
        self, tool_mm: npt.NDArray[np.floating[Any]], seed_deg: Optional[Sequence[float]] = None, solver: str = "analytic"
    ) -> Union[npt.NDArray[np.float64], Tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_]]]: ...
    def ik(self, tool_mm: _Point, seed_deg: Optional[Sequence[float]] = None, solver: str = "analytic") -> Any:
        """Joint angles (degrees) putting the tool at ``tool_mm`` (``analytic``, ``numeric`` or
        ``stepping``). One point: ``(3,)`` or ``OutOfReach``/``OutsideLimits``. An ``(N, 3)``
        batch: ``(q_deg, reachable)``, NaN rows where there is no solution."""
    def jacobian(self, q_deg: _Point) -> npt.NDArray[np.float64]:
        """Position Jacobian (mm/rad): ``(3, 3)`` for one pose, ``(N, 3, 3)`` for a batch."""

def trajectory(
    from_deg: Sequence[float],
    to_deg: Sequence[float],
    duration_s: Optional[float] = None,
    kind: str = "quintic",
    samples: int = 50,
    model: Optional[ArmModel] = None,
) -> dict[str, Any]:
    """A cubic or quintic joint move as ``traj`` plans it: ``t``, ``q_deg``, ``qd_deg_s``,
    ``qdd_deg_s2`` arrays, ``duration_s`` and ``kind``."""

def detect(
    image: _Image,
    config: Optional[_Path] = None,
    camera: Optional["Camera"] = None,
    extrinsics: Optional[_Path] = None,
) -> dict[str, Any]:
    """The balls in an ``(H, W, 3)`` uint8 RGB image, as ``hephaestus detect --json`` reports
    them (``balls``, ``rejected`` with why, ``white_balance``, ``elapsed_ms``); with ``camera``
    and ``extrinsics`` a ball's size at each pixel is known, as with ``detect --camera
    --extrinsics``, and a region far from it is rejected ``wrong_size``."""

def load_image(path: _Path) -> _Image:
    """A PNG or JPEG file as an ``(H, W, 3)`` uint8 RGB array (read within bounds)."""

def decode_image(data: bytes) -> _Image:
    """PNG or JPEG bytes as an ``(H, W, 3)`` uint8 RGB array."""

class Camera:
    """A calibrated camera (``camera.toml``)."""

    @staticmethod
    def load(path: _Path) -> Camera:
        """The camera file at ``path``, checked."""
    def save(self, path: _Path) -> None:
        """Write it as ``camera.toml``, whole or not at all."""
    @property
    def image_size(self) -> list[int]: ...
    @property
    def intrinsics(self) -> Tuple[float, float, float, float]:
        """``(fx, fy, cx, cy)`` in pixels."""
    @property
    def model(self) -> str:
        """``pinhole`` or ``fisheye``."""
    @property
    def distortion(self) -> list[float]: ...
    def to_dict(self) -> dict[str, Any]: ...
    def undistort(self, image: _Image) -> _Image:
        """``image`` (the camera's size) with the lens distortion removed."""
    def locate(
        self, pixel: Sequence[float], extrinsics: _Path, height_mm: float = 0.0, config: Optional[_Path] = None
    ) -> dict[str, list[float]]:
        """``board_mm`` and ``robot_mm`` of the point seen at ``pixel``, ``height_mm`` above the
        board (``CameraError`` when its ray misses the board)."""

def calibrate_intrinsics(
    paths: Sequence[_Path], square_mm: Optional[float] = None, model: str = "fisheye", config: Optional[_Path] = None
) -> Tuple[Camera, dict[str, Any]]:
    """A camera from checkerboard photos (files or folders) and the calibration's report.

    ``model`` is ``"fisheye"``, ``"pinhole"`` or ``"auto"`` (the one with the lower error on
    views left out of the fit; the report's ``model_choice`` says both)."""

class Arm:
    """The arm behind a link (``connect``). Ctrl-C during a move stops it and raises
    ``KeyboardInterrupt``; a stopped arm refuses every move (connect again)."""

    def measured_js(self) -> dict[str, npt.NDArray[np.float64]]:
        """``position_deg`` and ``velocity_deg_s`` of the joints."""
    def setpoint_js(self) -> dict[str, npt.NDArray[np.float64]]:
        """The controller's current setpoint."""
    def measured_cp(self) -> npt.NDArray[np.float64]:
        """The tool's position (mm)."""
    def move_jp(self, q_deg: Sequence[float], duration_s: Optional[float] = None) -> dict[str, Any]:
        """Move to joint angles (degrees) and wait: where it arrived and how."""
    def move_to(self, tool_mm: Sequence[float]) -> dict[str, Any]:
        """Move the tool to ``tool_mm`` and wait."""
    def gripper(self, opening: Union[bool, int]) -> None:
        """Open (``True``), close (``False``), or an opening 0–180."""
    def stop(self) -> None:
        """Hold where it is and refuse every move from now on."""

def connect(link: str, config: Optional[_Path] = None) -> Arm:
    """The arm behind ``link``: ``udp:HOST:PORT``, ``hid``, ``hid:/dev/hidrawN``, ``lx224:/dev/ttyUSB0``."""

class Workstation:
    """The emulated workstation in-process; a context manager."""

    link: str
    camera_url: str
    url: str
    def __init__(self, seed: int = 1, config: Optional[_Path] = None) -> None: ...
    def close(self) -> None: ...
    def __enter__(self) -> Workstation: ...
    def __exit__(self, *args: object) -> bool: ...
