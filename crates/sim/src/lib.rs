//! The simulated world: the emulated Hephaestus firmware (in-process and over UDP) and a
//! virtual LX-224 bus on a pseudo-terminal, both speaking the real protocols with fault
//! injection on injected time; and the workspace itself, balls, bins, gripper contact, and its
//! mounted camera (drawn by `hephaestus-render`, whose types are re-exported here).
//!
//! Owns emulation only: it implements the hardware side of the link crate's protocols and must
//! not share code paths the real hardware would skip (the host talks to it through the very
//! drivers it uses for the real arm).

mod bus;
mod faults;
mod firmware;
mod hand;
mod props;
mod udp_server;
mod world;

pub use bus::{VirtualBus, VirtualServo};
pub use faults::{Fault, FaultPlan, FaultSpecError};
pub use firmware::{FirmwareTransport, PLANNER_PERIOD, ServoDynamics, VirtualFirmware};
pub use hand::Hand;
pub use hephaestus_render::{
    Appearance, Capsule, FrameSize, Lighting, Prop, Renderer, Scene, SimBall, Surface, look_at,
    mounted_camera,
};
pub use props::Surroundings;
pub use udp_server::FirmwareServer;
pub use world::{
    BallPlace, BoardPlace, GreenShade, Roll, SceneSpec, World, ball_rgb, held_board_pose, mounted_renderer,
};
