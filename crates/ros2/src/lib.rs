//! ROS 2 without ROS: the bench's state, camera, balls and sort on ROS 2's wire, so a lab's
//! tools see it — MCAP recordings that Foxglove, `ros2 bag` and rosbags open, and (with the
//! `zenoh` feature, in the command line) the live topics of rmw_zenoh.
//!
//! - [`cdr`]: CDR as ROS 2 writes it; [`types`]: the message definitions, their RIHS01 hashes
//!   and `ros2msg` texts; [`msgs`]: the messages; [`keys`]: rmw_zenoh's keys, liveliness
//!   tokens, QoS strings and attachments, and the checks on names;
//! - [`topics`]: what the bench says, topic by topic (joints, frames, camera, balls, state);
//! - [`mcap_file`]: the recording's file; [`recorder`]: a run's topics made as it goes on, on
//!   a thread of its own (an [`Observer`](hephaestus_sorter::Observer) of a sort), for the
//!   recording and for live [`Outlet`]s; [`run`]: a run's topics, live session and Foxglove
//!   server put together as a program asks for them, and the emulated world mirrored.
//!
//! Owns the ROS 2 encodings and the mapping onto them; it knows no hardware and moves nothing.
//! Everything a sample carries is made once here, for every sink.

pub mod cdr;
#[cfg(feature = "foxglove")]
pub mod foxglove;
pub mod keys;
#[cfg(feature = "zenoh")]
pub mod live;
pub mod mcap_file;
pub mod msgs;
pub mod recorder;
pub mod run;
pub mod topics;
pub mod types;

pub use keys::{NameError, Qos};
pub use mcap_file::{McapError, McapFile};
pub use recorder::{Live, Outlet, RecordOptions, Recorder};
