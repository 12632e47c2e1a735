"""The Python package against the command line's JSON on the same input, batches against single
points, its exceptions, and a sort-like script against the in-process emulated workstation."""

from __future__ import annotations

import _thread
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import hephaestus as h

ROOT = Path(__file__).resolve().parents[3]
SHARED = ROOT.parent / "shared" / "data" / "real"


def real(relative: str) -> Path:
    """The real data beside the checkout: a test without it is skipped (pytest counts the
    skips), or fails under HEPHAESTUS_REAL_DATA=required (CI), as the Rust tests do."""
    path = SHARED / relative
    if not path.exists():
        why = f"needs ../shared/data/real/{relative}, which a clone of the repository alone does not have"
        if os.environ.get("HEPHAESTUS_REAL_DATA") == "required":
            pytest.fail(why)
        pytest.skip(why)
    return path


@pytest.fixture(scope="session")
def cli():
    """The command line, built in release as the README's main command builds it."""
    binary = Path(os.environ.get("HEPHAESTUS_BIN", ROOT / "target" / "release" / "hephaestus"))
    if not binary.exists():
        subprocess.run(["cargo", "build", "--release", "-p", "hephaestus-cli"], cwd=ROOT, check=True)

    def run(*args: str) -> dict:
        out = subprocess.run([str(binary), *args, "--json"], capture_output=True, text=True, timeout=300)
        assert out.returncode == 0, out.stderr
        return json.loads(out.stdout)

    return run


@pytest.fixture(scope="session")
def arm():
    return h.ArmModel()


def test_fk_jacobian_and_ik_say_what_the_cli_says(cli, arm):
    for q in ([0, 30, -20], [45.5, 10, 5], [-80, 60, -45]):
        want = cli("fk", *map(str, q))
        np.testing.assert_allclose(arm.fk(q), want["position_mm"], rtol=0, atol=1e-9)
        np.testing.assert_allclose(arm.jacobian(q), cli("jacobian", *map(str, q))["jacobian"], atol=1e-9)
    for target in ([100, 0, 140], [120, 40, 30], [60, -90, 80]):
        want = cli("ik", *map(str, target))
        np.testing.assert_allclose(arm.ik(target), want["q_deg"], atol=1e-9)
        numeric = cli("ik", *map(str, target), "--solver", "numeric")
        np.testing.assert_allclose(arm.ik(target, solver="numeric"), numeric["q_deg"], atol=1e-6)


def test_a_trajectory_is_the_one_traj_plans(cli):
    want = cli("traj", "--from", "0", "0", "0", "--to", "45", "30", "-20", "--kind", "cubic", "--samples", "20")
    got = h.trajectory([0, 0, 0], [45, 30, -20], kind="cubic", samples=20)
    assert got["kind"] == want["kind"] == "cubic"
    assert got["duration_s"] == pytest.approx(want["duration_s"], abs=1e-12)
    for key in ("t", "q_deg", "qd_deg_s", "qdd_deg_s2"):
        np.testing.assert_allclose(got[key], want[key], atol=1e-9, err_msg=key)
    fixed = h.trajectory([0, 0, 0], [10, 0, 0], duration_s=2.0, samples=3)
    np.testing.assert_allclose(fixed["t"], [0, 1, 2])
    np.testing.assert_allclose(fixed["q_deg"][1], [5, 0, 0], atol=1e-9)


def test_a_batch_agrees_with_its_points_and_marks_the_unreachable(arm):
    rng = np.random.default_rng(7)
    limits = np.array(arm.joint_limits_deg)
    q = rng.uniform(limits[:, 0] * 0.9, limits[:, 1] * 0.9, size=(200, 3))
    p = arm.fk(q)
    assert p.shape == (200, 3)
    for k in range(0, 200, 37):
        np.testing.assert_allclose(p[k], arm.fk(q[k]), atol=1e-12)
    targets = np.vstack([p, [[900.0, 0, 0]]])
    solved = arm.ik(targets)
    assert solved.shape == (201, 3)
    reachable = ~np.isnan(solved).any(axis=1)
    assert not reachable[200] and np.isnan(solved[200]).all()
    # Every point that came from a pose within the limits is reached (on some branch)...
    assert reachable[:200].all()
    np.testing.assert_allclose(arm.fk(solved[:200]), p, atol=1e-6)
    # ...and each row is what the one-point call gives.
    for k in range(0, 200, 41):
        np.testing.assert_allclose(solved[k], arm.ik(p[k]), atol=1e-12)
    beyond = arm.fk(np.array([[0, 0, 0], [0, 150, 0]]))
    assert not np.isnan(beyond[0]).any() and np.isnan(beyond[1]).all()
    assert arm.jacobian(q[:5]).shape == (5, 3, 3)


def test_one_input_and_a_batch_keep_one_rule(arm):
    """Bad input raises ValueError for one point and for a batch alike; an input with no answer
    raises its exception alone and is a row of NaN in a batch."""
    for f in (arm.fk, arm.ik, arm.jacobian):
        with pytest.raises(ValueError, match="finite"):
            f([0, float("nan"), 0])
        with pytest.raises(ValueError, match="row 1"):
            f(np.array([[0, 10, 0], [0, np.inf, 0]]))
        with pytest.raises(ValueError, match="shape"):
            f(np.zeros((4, 2)))
    with pytest.raises(h.OutsideLimits):
        arm.fk([0, 150, 0])
    with pytest.raises(h.OutsideLimits):
        arm.jacobian([0, 150, 0])
    with pytest.raises(h.OutOfReach):
        arm.ik([900, 0, 0])
    assert np.isnan(arm.fk(np.array([[0, 150, 0]]))).all()
    assert np.isnan(arm.jacobian(np.array([[0, 150, 0]]))).all()
    assert np.isnan(arm.ik(np.array([[900, 0, 0]]))).all()
    assert arm.fk(np.zeros((0, 3))).shape == (0, 3)


def test_arrays_in_any_memory_layout_give_the_same_answers(arm):
    rng = np.random.default_rng(11)
    q = np.ascontiguousarray(rng.uniform(-30, 30, size=(64, 3)))
    want_p, want_j = arm.fk(q), arm.jacobian(q)
    want_q = arm.ik(want_p)
    read_only = q.copy()
    read_only.setflags(write=False)
    wide = np.zeros((64, 6))
    wide[:, ::2] = q
    layouts = {
        "Fortran order": np.asfortranarray(q),
        "reversed twice": q[::-1][::-1],
        "read-only": read_only,
        "a strided view": wide[:, ::2],
    }
    for name, a in layouts.items():
        np.testing.assert_array_equal(arm.fk(a), want_p, err_msg=name)
        np.testing.assert_array_equal(arm.jacobian(a), want_j, err_msg=name)
    reversed_rows = q[::-1]
    np.testing.assert_array_equal(arm.fk(reversed_rows), want_p[::-1])
    np.testing.assert_array_equal(arm.ik(np.asfortranarray(want_p)), want_q)
    # Images too: a Fortran-ordered, a flipped-back and a read-only frame detect alike.
    with h.Workstation(seed=3) as bench:
        bench.put_balls(3, seed=4)
        frame = bench.frame()
    want = h.detect(frame)
    assert len(want["balls"]) == 3
    frozen = frame.copy()
    frozen.setflags(write=False)
    for name, image in {
        "Fortran order": np.asfortranarray(frame),
        "flipped back": frame[::-1, ::-1][::-1, ::-1],
        "read-only": frozen,
        "from a larger array": np.pad(frame, ((0, 0), (0, 0), (0, 1)))[:, :, :3],
    }.items():
        got = h.detect(image)
        assert [b["pixel"] for b in got["balls"]] == [b["pixel"] for b in want["balls"]], name


def test_a_batch_too_large_for_memory_raises_memory_error(arm):
    huge = np.broadcast_to(np.array([0.0, 10.0, 0.0]), (10**11, 3))
    for f in (arm.fk, arm.ik, arm.jacobian):
        with pytest.raises(MemoryError, match="smaller batches"):
            f(huge)
    # The interpreter is fine after it.
    assert arm.fk([0, 10, 0]).shape == (3,)


def test_a_long_batch_answers_ctrl_c_within_half_a_second(arm):
    # A batch that takes a few seconds on this machine, however fast it is.
    rng = np.random.default_rng(3)
    targets = arm.fk(rng.uniform(-40, 40, size=(100_000, 3)))
    while True:
        started = time.monotonic()
        arm.ik(targets, solver="stepping")
        if time.monotonic() - started > 0.5 or len(targets) >= 8_000_000:
            break
        targets = np.tile(targets, (2, 1))
    targets = np.tile(targets, (6, 1))
    fired = []
    timer = threading.Timer(0.3, lambda: (fired.append(time.monotonic()), _thread.interrupt_main()))
    timer.start()
    started = time.monotonic()
    try:
        with pytest.raises(KeyboardInterrupt):
            arm.ik(targets, solver="stepping")
    finally:
        # A batch done before the timer must not leave a Ctrl-C to hit what runs next.
        timer.cancel()
    answered = time.monotonic()
    assert fired, "the batch ended before Ctrl-C"
    assert answered - fired[0] < 0.5, f"answered Ctrl-C {answered - fired[0]:.2f} s after it"
    assert answered - started < 5


def test_stop_from_another_thread_while_one_moves_the_arm():
    with h.Workstation() as bench:
        arm = h.connect(bench.link)
        raised = []

        def move():
            try:
                arm.move_jp([40, 40, 0], duration_s=6.0)
            except h.Error as e:
                raised.append((time.monotonic(), str(e)))

        mover = threading.Thread(target=move)
        mover.start()
        time.sleep(0.5)
        stopped = time.monotonic()
        arm.stop()  # the mover holds the arm: the stop goes through all the same
        mover.join(timeout=5)
        assert not mover.is_alive()
        assert raised, "the move was not stopped"
        at, said = raised[0]
        assert at - stopped < 1.0 and "interrupted" in said, said
        with pytest.raises(h.Error, match="stopped"):
            arm.move_to([100, 0, 140])


def test_a_closed_workstation_says_so_in_a_hephaestus_error():
    bench = h.Workstation()
    link = bench.link
    bench.close()
    assert bench.closed
    for ask in (lambda: bench.put_balls(1), bench.truth, bench.frame, lambda: bench.hold_board("table")):
        with pytest.raises(h.Error, match="closed"):
            ask()
    with pytest.raises(h.LinkError, match="no arm answers"):
        h.connect(link)


def test_connect_refuses_a_link_that_is_no_arm_at_once(tmp_path):
    with pytest.raises(h.LinkError, match="port 0"):
        h.connect("udp://127.0.0.1:0")
    with pytest.raises(h.LinkError, match="not a hidraw device"):
        h.connect("hid:/dev/null")
    config = tmp_path / "hephaestus.toml"
    config.write_text("# mine\n")
    with pytest.raises(h.LinkError, match="regular file"):
        h.connect(f"hid:{config}")
    assert config.read_text() == "# mine\n", "not a byte written to it"


def test_loopback_requests_ignore_the_environments_proxy(monkeypatch):
    # A proxy nobody runs: were it used, every request to the workstation would fail.
    monkeypatch.setenv("http_proxy", "http://127.0.0.1:9")
    monkeypatch.setenv("HTTP_PROXY", "http://127.0.0.1:9")
    with h.Workstation(seed=3) as bench:
        assert bench.put_balls(1, seed=2) == "1 balls put down"
        assert len(bench.truth()) == 1
        assert bench.frame().shape == (600, 800, 3)


def test_errors_are_hephaestus_errors_with_the_clis_words(cli, tmp_path):
    arm = h.ArmModel()
    with pytest.raises(h.OutOfReach, match="out of reach") as e:
        arm.ik([900, 0, 0])
    assert isinstance(e.value, h.Error)
    with pytest.raises(h.OutsideLimits, match="outside its limits"):
        arm.fk([0, 150, 0])
    with pytest.raises(ValueError, match="solver"):
        arm.ik([100, 0, 140], solver="magic")
    bad = tmp_path / "bad.toml"
    bad.write_text("[sorter]\nmatch_mm = 0.0\n")
    with pytest.raises(h.ConfigError, match="line"):
        h.ArmModel.from_config(bad)
    with pytest.raises(h.LinkError, match="unknown link"):
        h.connect("carrier-pigeon")
    with pytest.raises(h.CameraError):
        h.load_image(tmp_path / "none.png")
    with pytest.raises(h.OutsideLimits):
        h.trajectory([0, 0, 0], [0, 150, 0])


def test_detect_finds_what_the_cli_finds_on_a_real_photo(cli):
    photo = real("workspace/undistorted-balls-and-bins.png")
    want = cli("detect", str(photo))
    got = h.detect(h.load_image(photo))
    assert [b["color"] for b in got["balls"]] == [b["color"] for b in want["balls"]]
    assert len(got["balls"]) >= 4
    for g, w in zip(got["balls"], want["balls"]):
        np.testing.assert_allclose(g["pixel"], w["pixel"], atol=1e-9)
        assert g["radius_px"] == pytest.approx(w["radius_px"])
    assert [r["why"] for r in got["rejected"]] == [r["why"] for r in want["rejected"]]
    with pytest.raises(ValueError, match=r"\(H, W, 3\)"):
        h.detect(np.zeros((10, 10, 4), dtype=np.uint8))


def test_a_camera_calibrates_undistorts_and_locates_as_the_cli_does(cli, tmp_path):
    photos = sorted(real("calib-hephaestus-a").glob("Image*.png"))[:12]
    cam, report = h.calibrate_intrinsics(photos, square_mm=25, model="pinhole")
    want = cli("calibrate", "intrinsics", *map(str, photos), "--square", "25", "--model", "pinhole")
    assert report["rms_px"] == pytest.approx(want["rms_px"], rel=1e-9)
    assert cam.intrinsics == pytest.approx((want["fx"], want["fy"], want["cx"], want["cy"]), rel=1e-9)
    assert [v["used"] for v in report["views"]] == [v["used"] for v in want["views"]]
    cam.save(tmp_path / "camera.toml")
    loaded = h.Camera.load(tmp_path / "camera.toml")
    assert loaded.intrinsics == cam.intrinsics and loaded.model == "pinhole"
    image = h.load_image(photos[0])
    flat = loaded.undistort(image)
    assert flat.shape == image.shape and flat.dtype == np.uint8
    cli("undistort", str(photos[0]), "--camera", str(tmp_path / "camera.toml"), "--out", str(tmp_path / "flat.png"))
    np.testing.assert_array_equal(flat, h.load_image(tmp_path / "flat.png"))
    with pytest.raises(h.CameraError, match="the camera"):
        loaded.undistort(np.zeros((10, 10, 3), dtype=np.uint8))
    # The board's pose from the first photo, then a pixel located both ways.
    cli("calibrate", "extrinsics", str(photos[0]), "--camera", str(tmp_path / "camera.toml"),
        "--square", "25", "--out", str(tmp_path / "extrinsics.toml"))
    w, hgt = loaded.image_size
    at = loaded.locate([w / 2, hgt / 2], tmp_path / "extrinsics.toml", height_mm=12)
    want = cli("locate", str(w / 2), str(hgt / 2), "--camera", str(tmp_path / "camera.toml"),
               "--extrinsics", str(tmp_path / "extrinsics.toml"), "--height", "12")
    np.testing.assert_allclose(at["board_mm"], want["board_mm"], atol=1e-9)
    np.testing.assert_allclose(at["robot_mm"], want["robot_mm"], atol=1e-9)
    # Detected knowing a ball's size at each pixel, as `detect --camera --extrinsics` does.
    photo = photos[0]
    sized = h.detect(h.load_image(photo), camera=loaded, extrinsics=tmp_path / "extrinsics.toml")
    want = cli("detect", str(photo), "--camera", str(tmp_path / "camera.toml"),
               "--extrinsics", str(tmp_path / "extrinsics.toml"))
    assert [b["pixel"] for b in sized["balls"]] == [b["pixel"] for b in want["balls"]]
    assert [r["why"] for r in sized["rejected"]] == [r["why"] for r in want["rejected"]]
    with pytest.raises(ValueError, match="go together"):
        h.detect(h.load_image(photo), camera=loaded)
    with pytest.raises(h.CameraError, match="calibrated at"):
        h.detect(np.zeros((10, 10, 3), dtype=np.uint8), camera=loaded, extrinsics=tmp_path / "extrinsics.toml")


def test_a_sort_like_script_moves_a_ball_into_its_bin_on_the_emulated_workstation(cli):
    bins = {b["color"]: b["drop_mm"] for b in cli("config")["sorter"]["bins"]}
    with h.Workstation(seed=3) as bench:
        arm = h.connect(bench.link)
        assert bench.put_balls(1, seed=2) == "1 balls put down"
        frame = bench.frame()
        assert frame.shape == (600, 800, 3)
        assert [b["color"] for b in h.detect(frame)["balls"]] == [bench.truth()[0]["color"]]
        ball = bench.truth()[0]
        x, y, z = ball["position_mm"]
        arm.gripper(True)
        arm.move_to([x, y, z + 40])
        arrived = arm.move_to([x, y, z])
        np.testing.assert_allclose(arrived["position_mm"], [x, y, z], atol=1.5)
        arm.gripper(False)
        arm.move_to([x, y, z + 60])
        assert bench.truth()[0]["position_mm"][2] > z + 30, "the ball is held"
        arm.move_to(bins[ball["color"]])
        arm.gripper(True)
        deadline = time.monotonic() + 5
        while bench.truth()[0]["in_bin"] is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert bench.truth()[0]["in_bin"] == ball["color"]
        js = arm.measured_js()
        # Two readings a moment apart: the servos' noise (0.03°) between them.
        np.testing.assert_allclose(h.ArmModel().fk(js["position_deg"]), arm.measured_cp(), atol=0.5)
        with pytest.raises(h.OutOfReach):
            arm.move_to([900, 0, 0])
    with pytest.raises(h.LinkError):
        arm.measured_js()  # the workstation is gone: the link answers no more


def test_ctrl_c_during_a_move_stops_the_arm_and_raises_keyboard_interrupt():
    with h.Workstation() as bench:
        arm = h.connect(bench.link)
        with pytest.raises(h.Error, match="faster than the joints' limits allow"):
            arm.move_jp([40, 40, 0], duration_s=0.05)
        # The Ctrl-C timed from the long move's start: on a loaded machine the refused move
        # above may itself take longer than the timer, and a Ctrl-C it sees is not this test's.
        threading.Timer(0.4, _thread.interrupt_main).start()
        started = time.monotonic()
        with pytest.raises(KeyboardInterrupt):
            arm.move_jp([40, 40, 0], duration_s=6.0)
        assert time.monotonic() - started < 3, "stopped well before the move's end"
        with pytest.raises(h.Error, match="stopped"):
            arm.move_to([100, 0, 140])


def test_the_trajectory_example_runs_and_draws(tmp_path):
    out = subprocess.run([sys.executable, str(ROOT / "examples" / "trajectory.py")], cwd=tmp_path,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "trajectory.png").stat().st_size > 10_000
