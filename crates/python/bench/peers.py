"""The Python package's figures, side by side in one run (docs/BENCHMARKS.md):

- ``fk`` one call (a list of three angles in, a numpy array out);
- batched ``ik`` on 10,000 reachable points, per point, against Robotics Toolbox for Python's
  ``ik_LM`` per point on the same arm (position only), when ``roboticstoolbox`` is installed;
- ``detect`` on a real 1353×839 photo against the command line's own time for the same frame.

Run: ``python crates/python/bench/peers.py`` in a venv with ``hephaestus`` (``maturin develop
--release``) and, for the comparison, ``roboticstoolbox-python``.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import time
import timeit
from pathlib import Path

import numpy as np

import hephaestus as h

ROOT = Path(__file__).resolve().parents[3]
PHOTO = ROOT.parent / "shared" / "data" / "real" / "workspace" / "undistorted-balls-and-bins.png"
CLI = ROOT / "target" / "release" / "hephaestus"


def best_of(f, number: int, repeat: int = 5) -> float:
    """The best per-call time of `f` (s) over `repeat` runs of `number` calls."""
    return min(timeit.repeat(f, number=number, repeat=repeat)) / number


def reachable_targets(arm: h.ArmModel, n: int, seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    limits = np.array(arm.joint_limits_deg)
    q = rng.uniform(limits[:, 0] * 0.95, limits[:, 1] * 0.95, size=(n, 3))
    return arm.fk(q)


def rtb_robot():
    import roboticstoolbox as rtb
    from spatialmath import SE3

    # The built-in arm's DH table (`hephaestus config`): base row d = 55 mm, then the joints.
    links = [
        rtb.RevoluteDH(d=40, a=0, alpha=-np.pi / 2),
        rtb.RevoluteDH(d=0, a=100, alpha=0, offset=-np.pi / 2),
        rtb.RevoluteDH(d=0, a=100, alpha=0, offset=np.pi / 2),
    ]
    return rtb.DHRobot(links, base=SE3(0, 0, 55), name="hephaestus"), SE3


def main() -> None:
    arm = h.ArmModel()
    rows = []
    q = [0.0, 30.0, -20.0]
    rows.append(("fk, one call (list in, array out)", f"{best_of(lambda: arm.fk(q), 100_000) * 1e9:.0f} ns"))

    targets = reachable_targets(arm, 10_000)
    t0 = time.perf_counter()
    solved, ok = arm.ik(targets)
    ik_batch = time.perf_counter() - t0
    ik_batch = min(ik_batch, min(timeit.repeat(lambda: arm.ik(targets), number=1, repeat=5)))
    per_point = ik_batch / len(targets)
    assert ok.all(), "every target came from a pose within the limits"
    rows.append(("ik, batch of 10,000 (per point)", f"{per_point * 1e6:.2f} µs"))

    try:
        robot, SE3 = rtb_robot()
    except ImportError:
        rows.append(("Robotics Toolbox ik_LM (per point)", "not installed"))
    else:
        p0 = arm.fk(q)
        np.testing.assert_allclose(robot.fkine(np.radians(q)).t, p0, atol=1e-6)
        mask = [1, 1, 1, 0, 0, 0]
        sample = targets[:500]
        t0 = time.perf_counter()
        solved_rtb = [robot.ik_LM(SE3(*p), mask=mask, q0=np.zeros(3)) for p in sample]
        rtb_per_point = (time.perf_counter() - t0) / len(sample)
        found = sum(bool(s.success) for s in solved_rtb)
        rows.append((f"Robotics Toolbox ik_LM (per point; {found}/{len(sample)} solved)", f"{rtb_per_point * 1e6:.1f} µs"))
        rows.append(("ik batch speed-up over ik_LM", f"{rtb_per_point / per_point:.0f}×"))

    image = h.load_image(PHOTO)
    h.detect(image)
    ours = [h.detect(image)["elapsed_ms"] for _ in range(15)]
    wall = best_of(lambda: h.detect(image), 1, repeat=15) * 1e3
    cli = [json.loads(subprocess.run([str(CLI), "detect", str(PHOTO), "--json"], capture_output=True, check=True).stdout)["elapsed_ms"] for _ in range(15)]
    rows.append(("detect, real 1353×839 photo: Python call (wall)", f"{wall:.2f} ms"))
    rows.append(("detect, same frame: in Rust from Python / CLI's own", f"{statistics.median(ours):.2f} / {statistics.median(cli):.2f} ms"))
    rows.append(("detect: Python call over CLI's own", f"{wall / statistics.median(cli):.3f}×"))

    width = max(len(r[0]) for r in rows)
    for name, value in rows:
        print(f"{name:<{width}}  {value}")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
