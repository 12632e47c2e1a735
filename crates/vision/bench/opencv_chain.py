"""OpenCV's threshold-and-components chain on one frame, timed: the peer the detector is measured
against (`cargo run --release -p hephaestus-vision --example versus_opencv`, which runs this
beside the detector in one run).

The chain: BGR → HSV (`cvtColor`), one `inRange` per course colour (red's band wraps, so two),
`connectedComponentsWithStats` on each mask; with `--blur`, a 3×3 mean (`cv2.blur`) first, as a
noisy frame needs. Single-threaded (`cv2.setNumThreads(1)`), as the detector runs. Prints one JSON
line: the per-frame times (ms) of each repeat.
"""

import argparse
import json
import time

import cv2
import numpy as np

# The default classes' bands in OpenCV's hue units (degrees / 2) and 8-bit floors.
BANDS = {
    "red": [((0, 77, 31), (8, 255, 255)), ((173, 77, 31), (180, 255, 255))],
    "orange": [((8, 102, 31), (19, 255, 255))],
    "yellow": [((19, 102, 31), (30, 255, 255))],
    "green": [((30, 89, 31), (85, 255, 255))],
}


def chain(bgr: np.ndarray, blur: bool) -> int:
    if blur:
        bgr = cv2.blur(bgr, (3, 3))
    hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)
    regions = 0
    for bands in BANDS.values():
        mask = None
        for lo, hi in bands:
            m = cv2.inRange(hsv, np.array(lo, np.uint8), np.array(hi, np.uint8))
            mask = m if mask is None else cv2.bitwise_or(mask, m)
        n, _, _, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        regions += n - 1
    return regions


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("frame")
    ap.add_argument("--repeat", type=int, default=30)
    ap.add_argument("--blur", action="store_true")
    args = ap.parse_args()
    cv2.setNumThreads(1)
    bgr = cv2.imread(args.frame, cv2.IMREAD_COLOR)
    if bgr is None:
        raise SystemExit(f"cannot read {args.frame}")
    regions = chain(bgr, args.blur)  # warm-up
    times = []
    for _ in range(args.repeat):
        t = time.perf_counter()
        chain(bgr, args.blur)
        times.append((time.perf_counter() - t) * 1e3)
    print(json.dumps({"ms": times, "regions": regions, "opencv": cv2.__version__}))


if __name__ == "__main__":
    main()
