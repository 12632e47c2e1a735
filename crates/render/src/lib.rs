//! The mounted webcam's view, rendered: the printed board on the table, balls, bins and the arm's
//! links, seen by casting rays through a lens model with strong distortion.
//!
//! Frames are rendered as a real webcam would see them: Lambert-shaded balls and links, the
//! board with its missing squares, the coloured bins beside it, the table around (the lab's
//! bench, cork, wood or white) and what lies on it (mats, drilled holes, lit LEDs, a tool);
//! light of any intensity and colour temperature, sensor noise and a little blur.
//!
//! Owns only drawing what it is given (robot frame, mm). It must not move anything, keep time
//! or know of the arm's protocols: the simulator's world says where things are.

mod exposure;
mod frame;
mod light;
mod raycast;
mod scene;
mod surface;

pub use frame::{FrameSize, look_at, mounted_camera};
pub use light::{Appearance, Lighting};
pub use raycast::Renderer;
pub use scene::{Capsule, Scene, SimBall};
pub use surface::{Prop, Surface};
