"""Type stubs of ``hephaestus._native``, the Rust core (re-exported by ``hephaestus``).

``stubtest`` holds them to the module as built (``.ci/run``): a parameter, default or name
that drifts fails CI.

The rule of one input and a batch (``fk``, ``ik``, ``jacobian``): bad input (a number that is
not finite, a wrong shape) raises ``ValueError`` for both; an input with no answer (out of
reach, outside the limits) raises ``OutOfReach``/``OutsideLimits`` alone, and is a row of NaN
in a batch. A batch too large for the memory free raises ``MemoryError``; Ctrl-C stops one.
"""

from os import PathLike
from typing import Any, Literal, Optional, Sequence, Tuple, TypedDict, Union, overload, type_check_only

import numpy as np
import numpy.typing as npt
from typing_extensions import disjoint_base, final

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

_Path = Union[str, PathLike[str]]
_Floats = npt.NDArray[np.float64]
_Point = Union[Sequence[float], npt.NDArray[np.floating[Any]]]
_Batch = npt.NDArray[np.floating[Any]]
_Image = npt.NDArray[np.uint8]
_Solver = Literal["analytic", "numeric", "stepping"]
_Kind = Literal["cubic", "quintic"]
_Model = Literal["fisheye", "pinhole", "auto"]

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

@type_check_only
class Trajectory(TypedDict):
    """A planned joint move, sampled."""

    t: _Floats
    q_deg: _Floats
    qd_deg_s: _Floats
    qdd_deg_s2: _Floats
    duration_s: float
    kind: _Kind

@type_check_only
class ColorScore(TypedDict):
    color: str
    score: float

@type_check_only
class Ball(TypedDict):
    """A ball found, as ``hephaestus detect --json`` reports it."""

    color: str
    # Index into the configured classes.
    # (``class`` is a keyword: read it as ``ball["class"]``.)
    pixel: list[float]
    radius_px: float
    area_px: float
    circularity: float
    bbox: list[int]
    major_axis_px: float
    minor_axis_px: float
    orientation: float
    eccentricity: float
    fill_ratio: float
    split: bool
    partial: bool
    hue_deg: float
    color_scores: list[ColorScore]
    color_from_frame: bool

@type_check_only
class Rejected(TypedDict):
    """A region of a class's colour that is no ball, with why."""

    color: str
    pixel: list[float]
    area_px: float
    bbox: list[int]
    reason: str
    why: dict[str, Any]

@type_check_only
class Detections(TypedDict):
    width: int
    height: int
    balls: list[Ball]
    rejected: list[Rejected]
    white_balance: list[float]
    elapsed_ms: float

@type_check_only
class Location(TypedDict):
    board_mm: list[float]
    robot_mm: list[float]

@type_check_only
class JointState(TypedDict):
    position_deg: _Floats
    velocity_deg_s: _Floats

@type_check_only
class Arrival(TypedDict):
    """Where a move ended, and how."""

    q_deg: list[float]
    position_mm: list[float]
    goal_deg: list[float]
    planned_s: float
    elapsed_s: float
    final_error_deg: float

@type_check_only
class CalibrationReport(TypedDict, total=False):
    """``calibrate intrinsics --json``: the camera's fields, its error and each view's part."""

    rms_px: float
    std_errors: list[float]
    views: list[dict[str, Any]]
    model_choice: dict[str, Any]

@final
class ArmModel:
    """The arm's kinematic model: the built-in Hephaestus arm, or a configuration's ``[arm]``."""

    def __new__(cls) -> ArmModel: ...
    @staticmethod
    def from_config(path: _Path) -> ArmModel:
        """The arm of the configuration file at ``path`` (its ``[arm]`` section)."""
    @property
    def joint_limits_deg(self) -> list[list[float]]:
        """Each joint's ``[min, max]`` (degrees)."""
    def fk(self, q_deg: _Point) -> _Floats:
        """Tool position (mm) at ``q_deg``: ``(3,)`` for one pose (``OutsideLimits`` beyond the
        limits), ``(N, 3)`` for an ``(N, 3)`` batch (NaN rows beyond the limits)."""
    def ik(self, tool_mm: _Point, seed_deg: Optional[Sequence[float]] = None, solver: _Solver = "analytic") -> _Floats:
        """Joint angles (degrees) putting the tool at ``tool_mm``. One point: ``(3,)`` or
        ``OutOfReach``/``OutsideLimits``. An ``(N, 3)`` batch: ``(N, 3)``, NaN rows where there
        is no solution."""
    def jacobian(self, q_deg: _Point) -> _Floats:
        """Position Jacobian (mm/rad): ``(3, 3)`` for one pose (``OutsideLimits`` beyond the
        limits), ``(N, 3, 3)`` for a batch (NaN beyond the limits)."""

def trajectory(
    from_deg: Sequence[float],
    to_deg: Sequence[float],
    duration_s: Optional[float] = None,
    kind: _Kind = "quintic",
    samples: int = 50,
    model: Optional[ArmModel] = None,
) -> Trajectory:
    """A cubic or quintic joint move as ``traj`` plans it."""

def detect(
    image: _Image,
    config: Optional[_Path] = None,
    camera: Optional[Camera] = None,
    extrinsics: Optional[_Path] = None,
) -> Detections:
    """The balls in an ``(H, W, 3)`` uint8 RGB image (any memory layout), as
    ``hephaestus detect --json`` reports them; with ``camera`` and ``extrinsics`` a ball's
    size at each pixel is known, as with ``detect --camera --extrinsics``."""

def load_image(path: _Path) -> _Image:
    """A PNG or JPEG file as an ``(H, W, 3)`` uint8 RGB array (read within bounds)."""

def decode_image(data: bytes) -> _Image:
    """PNG or JPEG bytes as an ``(H, W, 3)`` uint8 RGB array."""

@final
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
    def model(self) -> Literal["pinhole", "fisheye"]: ...
    @property
    def distortion(self) -> list[float]: ...
    def to_dict(self) -> dict[str, Any]: ...
    def undistort(self, image: _Image) -> _Image:
        """``image`` (the camera's size) with the lens distortion removed."""
    def locate(
        self, pixel: Sequence[float], extrinsics: _Path, height_mm: float = 0.0, config: Optional[_Path] = None
    ) -> Location:
        """``board_mm`` and ``robot_mm`` of the point seen at ``pixel``, ``height_mm`` above the
        board (``CameraError`` when its ray misses the board)."""

def calibrate_intrinsics(
    paths: Sequence[_Path], square_mm: Optional[float] = None, model: _Model = "fisheye", config: Optional[_Path] = None
) -> Tuple[Camera, CalibrationReport]:
    """A camera from checkerboard photos (files or folders) and the calibration's report."""

@final
class Arm:
    """The arm behind a link (``connect``). Ctrl-C during a move stops it and raises
    ``KeyboardInterrupt``; a stopped arm refuses every move (connect again)."""

    def measured_js(self) -> JointState: ...
    def setpoint_js(self) -> JointState: ...
    def measured_cp(self) -> _Floats:
        """The tool's position (mm)."""
    def move_jp(self, q_deg: Sequence[float], duration_s: Optional[float] = None) -> Arrival: ...
    def move_to(self, tool_mm: Sequence[float]) -> Arrival: ...
    def gripper(self, opening: Union[bool, int]) -> None:
        """Open (``True``), close (``False``), or an opening 0–180."""
    def stop(self) -> None:
        """Hold where it is and refuse every move from now on; from any thread."""

def connect(link: str, config: Optional[_Path] = None) -> Arm:
    """The arm behind ``link``: ``udp://HOST:PORT``, ``hid``, ``hid:/dev/hidrawN``,
    ``lx224:/dev/ttyUSB0``; ``LinkError`` here when nothing answers there."""

@disjoint_base
class Workstation:
    """The emulated workstation in-process; a context manager."""

    @property
    def link(self) -> str: ...
    @property
    def camera_url(self) -> str: ...
    @property
    def url(self) -> str: ...
    @property
    def closed(self) -> bool: ...
    def __new__(cls, seed: int = 1, config: Optional[_Path] = None) -> Workstation: ...
    def close(self) -> None: ...
    def check_open(self) -> None:
        """``hephaestus.Error`` once it is closed."""
    def __enter__(self) -> Workstation: ...
    def __exit__(self, *_args: object) -> bool: ...
