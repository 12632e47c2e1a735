"""Check a recording as the ROS world reads it, with no ROS installed: the Python `mcap` reader
(profile, summary with statistics, a `ros2msg` schema and `offered_qos_profiles` on every
channel), `mcap-ros2-support` (every message decoded), rosbags' `AnyReader` (every connection
and message) and rosbags' own RIHS01 hashes of each type (ROS 2 Jazzy and Kilted) against the
`topic_type_hash` each channel carries.

    python crates/ros2/interop/check_mcap.py sort.mcap [--namespace /lab/bench3]

Run by `.ci/run` on a simulated sort's recording; exits non-zero on the first thing wrong.
"""

from __future__ import annotations

import argparse
import collections
import sys
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

TOPICS = [
    "joint_states",
    "tf",
    "camera/image_raw/compressed",
    "camera/camera_info",
    "hephaestus/balls",
    "hephaestus/state",
    "robot_description",
]


def fail(why: str) -> None:
    print(f"check_mcap: {why}", file=sys.stderr)
    sys.exit(1)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("mcap", type=Path)
    parser.add_argument("--namespace", default="")
    args = parser.parse_args()
    prefix = args.namespace.rstrip("/")
    jazzy, kilted = get_typestore(Stores.ROS2_JAZZY), get_typestore(Stores.ROS2_KILTED)

    with args.mcap.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        if reader.get_header().profile != "ros2":
            fail("the profile is not ros2")
        summary = reader.get_summary()
        if summary is None or summary.statistics is None:
            fail("no summary with statistics (ros2 bag info needs it)")
        topics = {c.topic for c in summary.channels.values()}
        for t in TOPICS:
            if f"{prefix}/{t}" not in topics:
                fail(f"no {prefix}/{t} among {sorted(topics)}")
        for c in summary.channels.values():
            schema = summary.schemas.get(c.schema_id)
            if schema is None or schema.encoding != "ros2msg" or c.message_encoding != "cdr":
                fail(f"{c.topic}: not a ros2msg schema with cdr messages")
            for key in ("offered_qos_profiles", "topic_type_hash"):
                if key not in c.metadata:
                    fail(f"{c.topic}: no {key}")
            for store in (jazzy, kilted):
                want = store.hash_rihs01(schema.name)
                if c.metadata["topic_type_hash"] != want:
                    fail(f"{c.topic}: hash {c.metadata['topic_type_hash']}, rosbags says {want}")
        decoded = collections.Counter()
        for _, channel, _, _ in reader.iter_decoded_messages():
            decoded[channel.topic] += 1
        if sum(decoded.values()) != summary.statistics.message_count:
            fail(f"decoded {sum(decoded.values())} of {summary.statistics.message_count} messages")

    with AnyReader([args.mcap]) as bag:
        counts = {c.topic: c.msgcount for c in bag.connections}
        read = 0
        for connection, _, raw in bag.messages():
            bag.deserialize(raw, connection.msgtype)
            read += 1
        if read != sum(decoded.values()):
            fail(f"rosbags read {read} messages, mcap-ros2-support {sum(decoded.values())}")
    print(f"check_mcap: {args.mcap}: {read} messages on {len(counts)} topics decode with mcap-ros2-support and rosbags; "
          f"every hash is rosbags' (Jazzy, Kilted)")
    for topic, n in sorted(counts.items()):
        print(f"  {topic}: {n}")


if __name__ == "__main__":
    main()
