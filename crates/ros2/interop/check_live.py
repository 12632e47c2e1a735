"""Check the console live on ROS 2 as a ROS host sees it, with no ROS installed: a zenoh router
on loopback stands in for `rmw_zenohd`, a zenoh client for the ROS tools, rosbags for the types.

The console runs on the simulated workstation with `--ros2` (and, in a second run, without
`--ros2-commands`). Checked: every data key is `<domain>/<topic>/<pkg>::msg::dds_::<Name>_/`
followed by rosbags' RIHS01 hash; every sample carries the 33-byte attachment (its sequence
increasing by one from 1 per publisher, a wall-clock time, a 16-byte GID); every topic decodes
with rosbags (Jazzy and Kilted); the node's and entities' liveliness tokens are there; a
JointTrajectory moves the arm (checked in the emulated world's truth) only with
`--ros2-commands`, and an Empty on `hephaestus/stop` holds a long move short of its target;
the same console's `--foxglove` server, to a WebSocket client speaking the Foxglove protocol,
advertises every topic with its `ros2msg` schema and sends CDR that rosbags decodes;
`emulate --world --ros2` is its own node, publishing the world's arm and camera, commanded by
nothing; a simulated sort whose router goes away mid-sort says so once and sorts every ball.

    python crates/ros2/interop/check_live.py target/release/hephaestus

Run by `.ci/run`; exits non-zero on the first thing wrong. Every process it starts it ends by its
own id, and every wait is bounded.
"""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
import urllib.request
from collections import defaultdict

import numpy as np
import zenoh
from rosbags.typesys import Stores, get_typestore
from websockets.sync.client import connect as ws_connect

DOMAIN = 5
NAMESPACE = "ci/live"
TOPICS = {
    "joint_states": "sensor_msgs/msg/JointState",
    "tf": "tf2_msgs/msg/TFMessage",
    "camera/image_raw/compressed": "sensor_msgs/msg/CompressedImage",
    "camera/camera_info": "sensor_msgs/msg/CameraInfo",
    "hephaestus/balls": "visualization_msgs/msg/MarkerArray",
    "hephaestus/state": "std_msgs/msg/String",
    "robot_description": "std_msgs/msg/String",
}
JAZZY, KILTED = get_typestore(Stores.ROS2_JAZZY), get_typestore(Stores.ROS2_KILTED)
NO_PROXY = urllib.request.build_opener(urllib.request.ProxyHandler({}))


class Failed(Exception):
    """The first thing wrong."""


def fail(why: str) -> None:
    raise Failed(why)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def until(what: str, ok, timeout: float = 60.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        got = ok()
        if got:
            return got
        time.sleep(0.1)
    fail(f"waited {timeout:.0f} s for {what}")


def data_key(topic: str, typename: str) -> str:
    pkg, _, name = typename.split("/")
    return f"{DOMAIN}/{NAMESPACE}/{topic}/{pkg}::msg::dds_::{name}_/{JAZZY.hash_rihs01(typename)}"


def zenoh_session(mode: str, endpoint: str) -> zenoh.Session:
    c = zenoh.Config()
    c.insert_json5("mode", json.dumps(mode))
    c.insert_json5("listen/endpoints" if mode == "router" else "connect/endpoints", json.dumps([endpoint]))
    c.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(c)


class Console:
    """`hephaestus console` on the simulated workstation, its stderr read as it comes."""

    def __init__(self, exe: str, endpoint: str, commands: bool, foxglove: str | None = None) -> None:
        args = [exe, "console", "--listen", "127.0.0.1:0", "--balls", "1", "--seed", "3",
                "--ros2", endpoint, "--ros-domain", str(DOMAIN), "--ros-namespace", f"/{NAMESPACE}"]
        if commands:
            args.append("--ros2-commands")
        if foxglove:
            args += ["--foxglove", foxglove]
        self.proc = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.PIPE, text=True)
        self.lines: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()
        self.url = until("the console's address", lambda: self._find(r"the bench console: (http://\S+?)/?\s"))
        self.truth_url = until("the workstation's address",
                               lambda: self._find(r"its truth at (http://\S+?) ")) + "/truth"

    def _read(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            self.lines.append(line.rstrip("\n"))

    def _find(self, pattern: str) -> str | None:
        for line in list(self.lines):
            m = re.search(pattern, line + " ")
            if m:
                return m.group(1)
        return None

    def said(self, text: str) -> bool:
        return any(text in line for line in list(self.lines))

    def api(self, method: str, path: str, body: dict | None = None, secret: str | None = None) -> dict:
        data = json.dumps(body or {}).encode() if method != "GET" else None
        req = urllib.request.Request(self.url + path, data=data, method=method)
        req.add_header("Content-Type", "application/json")
        if secret:
            req.add_header("X-Control", secret)
        with NO_PROXY.open(req, timeout=30) as r:
            return json.loads(r.read())

    def base_deg(self) -> float:
        with NO_PROXY.open(self.truth_url, timeout=10) as r:
            return json.loads(r.read())["arm"]["joints_deg"][0]

    def end(self) -> None:
        if self.proc.poll() is None:
            os.kill(self.proc.pid, signal.SIGINT)
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.kill(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=10)


class Ros:
    """What a ROS host's tools would see: every sample under the domain, and the graph."""

    def __init__(self, endpoint: str) -> None:
        self.session = zenoh_session("client", endpoint)
        self.samples: dict[str, list[tuple[bytes, bytes | None]]] = defaultdict(list)
        self.lock = threading.Lock()
        self.sub = self.session.declare_subscriber(f"{DOMAIN}/**", self._got)

    def _got(self, sample: zenoh.Sample) -> None:
        attachment = sample.attachment.to_bytes() if sample.attachment is not None else None
        with self.lock:
            self.samples[str(sample.key_expr)].append((sample.payload.to_bytes(), attachment))

    def seen(self, topic: str) -> list[tuple[bytes, bytes | None]]:
        with self.lock:
            return list(self.samples.get(data_key(topic, TOPICS[topic]), []))

    def tokens(self) -> list[str]:
        return [str(r.ok.key_expr) for r in self.session.liveliness().get(f"@ros2_lv/{DOMAIN}/**") if r.ok]

    def publish(self, topic: str, typename: str, msg: object) -> None:
        cdr = bytes(JAZZY.serialize_cdr(msg, typename))
        attachment = struct.pack("<qq", 1, time.time_ns()) + bytes([16]) + bytes(range(16))
        self.session.put(data_key(topic, typename), cdr, attachment=attachment)


class Foxglove:
    """The Foxglove app's side: every channel subscribed as it is advertised, every message kept."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.channels: dict[int, dict] = {}
        self.messages: dict[str, list[tuple[int, bytes]]] = defaultdict(list)
        self.lock = threading.Lock()
        self.closing = False
        self.error: str | None = None
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        try:
            with ws_connect(self.url, subprotocols=["foxglove.sdk.v1"], open_timeout=10, max_size=None) as ws:
                self._read(ws)
        except Exception as e:  # the check reports it, whatever it was
            self.error = f"{type(e).__name__}: {e}"

    def _read(self, ws) -> None:
        subscribed: dict[int, int] = {}
        while not self.closing:
            try:
                m = ws.recv(timeout=0.2)
            except TimeoutError:
                continue
            if isinstance(m, str):
                doc = json.loads(m)
                if doc.get("op") == "advertise":
                    subs = []
                    for c in doc["channels"]:
                        with self.lock:
                            self.channels[c["id"]] = c
                        subscribed[len(subscribed) + 1] = c["id"]
                        subs.append({"id": len(subscribed), "channelId": c["id"]})
                    ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            elif m[0] == 1:
                sub, ts = struct.unpack("<IQ", m[1:13])
                with self.lock:
                    topic = self.channels[subscribed[sub]]["topic"]
                    self.messages[topic].append((ts, bytes(m[13:])))

    def has_every_topic(self) -> bool:
        with self.lock:
            return all(self.messages.get(f"/{NAMESPACE}/{topic}") for topic in TOPICS)

    def check(self) -> None:
        self.closing = True
        self.thread.join(timeout=5)
        if self.error:
            fail(f"the Foxglove client: {self.error}")
        with self.lock:
            by_topic = {c["topic"]: c for c in self.channels.values()}
            for topic, typename in TOPICS.items():
                name = f"/{NAMESPACE}/{topic}"
                c = by_topic.get(name)
                if c is None:
                    fail(f"Foxglove: {name} not advertised among {sorted(by_topic)}")
                if (c["encoding"], c["schemaName"], c["schemaEncoding"]) != ("cdr", typename, "ros2msg"):
                    fail(f"Foxglove: {name} advertised as {c}")
                got = self.messages.get(name, [])
                if not got:
                    fail(f"Foxglove: nothing on {name}")
                for ts, payload in got:
                    JAZZY.deserialize_cdr(payload, typename)
                    if abs(ts - time.time_ns()) > 600e9:
                        fail(f"Foxglove: {name}: a log time {ts} that is not the wall clock")
                print(f"  Foxglove {name}: {len(got)} messages decode as {typename}")


def trajectory(base_deg: float, seconds: float) -> object:
    m = JAZZY.types
    dur = m["builtin_interfaces/msg/Duration"]
    point = m["trajectory_msgs/msg/JointTrajectoryPoint"](
        positions=np.radians([base_deg, 20.0, -10.0]),
        velocities=np.array([], dtype=np.float64),
        accelerations=np.array([], dtype=np.float64),
        effort=np.array([], dtype=np.float64),
        time_from_start=dur(sec=int(seconds), nanosec=int((seconds % 1) * 1e9)))
    header = m["std_msgs/msg/Header"](stamp=m["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id="")
    return m["trajectory_msgs/msg/JointTrajectory"](
        header=header, joint_names=["base_yaw", "shoulder", "elbow"], points=[point])


def check_samples(ros: Ros) -> None:
    for topic, typename in TOPICS.items():
        seen = ros.seen(topic)
        if not seen:
            with ros.lock:
                keys = sorted(ros.samples)
            fail(f"nothing on {data_key(topic, typename)}; keys seen: {keys}")
        if JAZZY.hash_rihs01(typename) != KILTED.hash_rihs01(typename):
            fail(f"{typename}: Jazzy and Kilted disagree on its hash")
        sequences = []
        for payload, attachment in seen:
            JAZZY.deserialize_cdr(payload, typename)
            if attachment is None or len(attachment) != 33 or attachment[16] != 16:
                fail(f"{topic}: an attachment that is not rmw_zenoh's 33 bytes: {attachment!r}")
            sequence, source_ns = struct.unpack("<qq", attachment[:16])
            if abs(source_ns - time.time_ns()) > 600e9:
                fail(f"{topic}: a source time {source_ns} that is not the wall clock")
            sequences.append(sequence)
        # Each publisher counts by one from 1 (the latched URDF's repeats too). A sample dropped
        # on the way (zenoh's congestion control drops, it never blocks) is a gap, not a repeat.
        if sequences[0] < 1 or any(b <= a for a, b in zip(sequences, sequences[1:])):
            fail(f"{topic}: sequences {sequences[:20]}… do not increase from 1 or more")
        # Under load (CI's two cores build and test beside it) zenoh drops rather than block: a
        # tenth may go; what must hold is that samples keep coming, in order.
        lost = sequences[-1] - sequences[0] + 1 - len(sequences)
        if lost > max(3, len(sequences) // 10):
            fail(f"{topic}: {lost} of {sequences[-1] - sequences[0] + 1} samples lost on loopback")
        print(f"  {topic}: {len(seen)} samples decode as {typename} (sequences {sequences[0]}–{sequences[-1]}, "
              f"{lost} lost)")


def check_tokens(ros: Ros, commands: bool) -> None:
    tokens = ros.tokens()
    ns = "%" + NAMESPACE.replace("/", "%")
    node = [t for t in tokens if t.endswith(f"/NN/%/{ns}/hephaestus")]
    if len(node) != 1:
        fail(f"no one node token for hephaestus among {tokens}")
    for topic, typename in TOPICS.items():
        pkg, _, name = typename.split("/")
        entity = f"/MP/%/{ns}/hephaestus/{ns}%{topic.replace('/', '%')}/{pkg}::msg::dds_::{name}_/{JAZZY.hash_rihs01(typename)}/"
        if not any(entity in t for t in tokens):
            fail(f"no publisher token {entity} among {tokens}")
    stop = f"/MS/%/{ns}/hephaestus/{ns}%hephaestus%stop/std_msgs::msg::dds_::Empty_/"
    if not any(stop in t for t in tokens):
        fail(f"no subscription token for hephaestus/stop among {tokens}")
    has_traj = any("%hephaestus%joint_trajectory/" in t and "/MS/" in t for t in tokens)
    if has_traj != commands:
        fail(f"a joint_trajectory subscription {'missing' if commands else 'without --ros2-commands'}")
    print(f"  {len(tokens)} liveliness tokens: the node, {len(TOPICS)} publishers, "
          f"{'2 subscriptions' if commands else '1 subscription'}")


def with_commands(exe: str, endpoint: str, ros: Ros) -> None:
    foxglove_addr = f"127.0.0.1:{free_port()}"
    console = Console(exe, endpoint, commands=True, foxglove=foxglove_addr)
    try:
        until("the Foxglove server", lambda: console.said(f"ws://{foxglove_addr}"), 30)
        foxglove = Foxglove(f"ws://{foxglove_addr}")
        until("the calibration", lambda: console.said("the camera is calibrated") or console.said("calibrated from"), 180)
        until("a camera_info", lambda: ros.seen("camera/camera_info"), 30)
        # A sort of the one ball, for its balls and transitions; control renewed as a script must.
        secret = console.api("POST", "/api/control", {"name": "ci"})["secret"]
        console.api("POST", "/api/sort/start", secret=secret)
        end = time.monotonic() + 180
        while time.monotonic() < end:
            state = console.api("GET", "/api/state")
            if not state["sort"]["running"] and state["sort"]["decided"] >= 1:
                break
            console.api("POST", "/api/control", secret=secret)
            time.sleep(1)
        else:
            fail("the sort did not end within 180 s")
        until("the balls", lambda: ros.seen("hephaestus/balls"), 10)
        print(f"  a sort of one ball: {state['sort']['summary']}", flush=True)
        console.api("POST", "/api/control/release", secret=secret)
        check_tokens(ros, commands=True)
        # A long move from ROS, stopped from ROS: held short of its target, and still.
        start = console.base_deg()
        target = start + 60.0 if start < 40.0 else start - 60.0
        ros.publish("hephaestus/joint_trajectory", "trajectory_msgs/msg/JointTrajectory", trajectory(target, 8.0))
        until("the arm moving", lambda: abs(console.base_deg() - start) > 3.0, 20)
        ros.publish("hephaestus/stop", "std_msgs/msg/Empty", JAZZY.types["std_msgs/msg/Empty"]())
        until("the stop said", lambda: console.said("STOP (from ROS"), 10)
        time.sleep(0.5)
        held = console.base_deg()
        time.sleep(1.0)
        later = console.base_deg()
        if abs(later - held) > 0.5:
            fail(f"the arm went on after the stop: {held:.1f}° then {later:.1f}°")
        if abs(held - target) < 5.0:
            fail(f"the arm reached its target {target:.1f}° despite the stop ({held:.1f}°)")
        print(f"  a JointTrajectory to {target:.0f}° moved the base from {start:.1f}°; "
              f"the stop held it at {held:.1f}°")
        state_said = [JAZZY.deserialize_cdr(p, "std_msgs/msg/String").data for p, _ in ros.seen("hephaestus/state")]
        if not any("joint_trajectory from ROS" in s for s in state_said):
            fail("the trajectory was not said on hephaestus/state")
        check_samples(ros)
        # A channel is advertised as it first comes (the camera's calibration, after the
        # person's photos) and subscribed a while after: the server sends each its last message
        # as it is subscribed, so even the balls, sent only as they change, reach the client.
        end = time.monotonic() + 30
        while not foxglove.has_every_topic() and time.monotonic() < end:
            time.sleep(0.1)
        # What is still missing then is named by the check (a topic, or the client's error).
        foxglove.check()
    finally:
        console.end()


def without_commands(exe: str, endpoint: str, ros: Ros) -> None:
    console = Console(exe, endpoint, commands=False)
    try:
        ns = "%" + NAMESPACE.replace("/", "%")
        until("the node in the graph", lambda: any(t.endswith(f"/NN/%/{ns}/hephaestus") for t in ros.tokens()), 60)
        check_tokens(ros, commands=False)
        start = console.base_deg()
        ros.publish("hephaestus/joint_trajectory", "trajectory_msgs/msg/JointTrajectory", trajectory(start + 40.0, 3.0))
        time.sleep(4.0)
        if abs(console.base_deg() - start) > 0.5:
            fail("a JointTrajectory moved the arm without --ros2-commands")
        print("  without --ros2-commands a JointTrajectory moves nothing")
    finally:
        console.end()


def world_on_ros(exe: str, endpoint: str, ros: Ros) -> None:
    """`emulate --world --ros2`: the world's own account, its own node, nothing to command."""
    proc = subprocess.Popen([exe, "emulate", "--world", "--udp", "127.0.0.1:0", "--camera-http", "127.0.0.1:0",
                             "--ros2", endpoint, "--ros-domain", str(DOMAIN), "--ros-namespace", f"/{NAMESPACE}"],
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        ns = "%" + f"{NAMESPACE}/world".replace("/", "%")
        until("the world's node", lambda: any(t.endswith(f"/NN/%/{ns}/hephaestus_world") for t in ros.tokens()), 60)
        tokens = ros.tokens()
        if any("/MS/" in t for t in tokens if "hephaestus_world" in t):
            fail(f"the emulated world subscribes to something: {tokens}")
        key = data_key("world/joint_states", "sensor_msgs/msg/JointState")
        until("the world's joint states", lambda: len(ros.samples.get(key, [])) >= 10, 30)
        for payload, _ in list(ros.samples[key])[:10]:
            js = JAZZY.deserialize_cdr(payload, "sensor_msgs/msg/JointState")
            if list(js.name) != ["base_yaw", "shoulder", "elbow", "gripper"]:
                fail(f"the world's joint names: {list(js.name)}")
        image = data_key("world/camera/image_raw/compressed", "sensor_msgs/msg/CompressedImage")
        until("the world's camera", lambda: ros.samples.get(image), 30)
        print(f"  emulate --world --ros2: node hephaestus_world under /{NAMESPACE}/world, its arm and camera, "
              "no subscriptions")
    finally:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGINT)
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.kill(proc.pid, signal.SIGKILL)
                proc.wait(timeout=10)


def router_gone_mid_sort(exe: str) -> None:
    """A simulated sort live on ROS 2 whose router goes away: said once, and the sort goes on."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    router = zenoh_session("router", endpoint)
    proc = subprocess.Popen([exe, "sort", "--balls", "2", "--seed", "4", "--ros2", endpoint,
                             "--ros-domain", str(DOMAIN), "--ros-namespace", f"/{NAMESPACE}"],
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    lines: list[str] = []

    def read() -> None:
        assert proc.stderr is not None
        for line in proc.stderr:
            lines.append(line.rstrip("\n"))

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        until("the sort connected", lambda: any("connected to the zenoh router" in x for x in list(lines)), 30)
        time.sleep(1.5)
        router.close()
        try:
            code = proc.wait(timeout=120)
        except subprocess.TimeoutExpired:
            fail("the sort did not end within 120 s of its router going")
        reader.join(timeout=10)
        absent = sum("no zenoh router answers" in x for x in lines)
        if code != 0 or absent != 1:
            fail(f"sort exit {code}, the router's going said {absent} times:\n" + "\n".join(lines))
        print("  a sort whose router went away mid-sort: said once, every ball sorted (exit 0)")
    finally:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)


def main() -> int:
    exe = sys.argv[1] if len(sys.argv) > 1 else "target/release/hephaestus"
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    router = zenoh_session("router", endpoint)
    ros = Ros(endpoint)
    print(f"check_live: {exe} console --ros2 {endpoint} (domain {DOMAIN}, /{NAMESPACE})", flush=True)
    try:
        with_commands(exe, endpoint, ros)
        # The graph forgets the first console before the second joins.
        until("the first console gone from the graph", lambda: not ros.tokens(), 20)
        without_commands(exe, endpoint, ros)
        world_on_ros(exe, endpoint, ros)
        router_gone_mid_sort(exe)
        print("check_live: keys, attachments, tokens, decoding, stop and commands as a ROS host sees them")
        return 0
    except Failed as e:
        print(f"check_live: {e}", file=sys.stderr)
        return 1
    finally:
        ros.session.close()
        router.close()


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    # zenoh's own threads must not hold the interpreter open once the check has its answer.
    os._exit(code)
