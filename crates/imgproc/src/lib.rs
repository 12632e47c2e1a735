//! Image primitives the detector is built on, each knowing pixels only: runs of equal class and
//! their 8-connected components with moments and holes (`regions`); a region's mask, smoothed,
//! and its outline (`mask`); distance
//! transforms and morphology (`distance`); a frame's sensor noise and its 3×3 mean (`denoise`);
//! white balance from the scene and what a clipped channel says (`white_balance`); hue bands by
//! label and the single pass that labels a frame's pixels into runs, in AVX2 lanes where the CPU
//! has them (`bands`).
//!
//! Must not know what a ball, a colour class or a camera is: the judging is `hephaestus-vision`'s.
//!
//! ```
//! use hephaestus_imgproc::regions::{Run, components, holes};
//! // A ring of class 1 over three rows, and a lone pixel of class 2 beside it.
//! let run = |y, x0, x1, class| Run { y, x0, x1, class };
//! let runs = [
//!     run(0, 0, 3, 1),
//!     run(1, 0, 1, 1), run(1, 2, 3, 1), run(1, 5, 6, 2),
//!     run(2, 0, 3, 1),
//! ];
//! let (regions, noise) = components(&runs, 2, |a, b| a == b);
//! assert_eq!((regions.len(), noise), (1, 1));
//! assert_eq!(regions[0].moments.n, 8.0);
//! assert_eq!(regions[0].moments.centroid(), (1.0, 1.0));
//! // Its hole: the middle pixel (holes have no class).
//! assert_eq!(holes(&regions[0].runs), vec![run(1, 1, 2, 0)]);
//! ```

// Channel and lane loops index several parallel arrays at once; ranges read clearest there.
#![allow(clippy::needless_range_loop)]

pub mod bands;
pub mod denoise;
pub mod distance;
pub mod mask;
pub mod regions;
pub mod white_balance;

pub use white_balance::{WhiteBalance, WhiteBalanceGains};
