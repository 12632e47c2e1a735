//! The light a frame is rendered under: the lamp's intensity and colour temperature, the
//! sensor's noise, and the look of a real webcam frame (ambient, highlights, shadows, grain,
//! defocus, compression).

use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};

use crate::raycast::BOARD_WHITE;

/// The light: overall intensity and per-channel gains (colour temperature).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lighting {
    /// Overall brightness (1 for normal light).
    pub intensity: f64,
    /// Per-channel gains: the colour temperature.
    pub tint: [f64; 3],
    /// Sensor noise, standard deviation in 8-bit levels.
    pub noise: f64,
    /// What the surfaces and the sensor add beyond diffuse light.
    pub appearance: Appearance,
}

/// What makes a rendered frame look like a real webcam's, each effect on its own so the
/// evaluation can tell which one a failure comes from. [`Appearance::plain`] is none of them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Appearance {
    /// Light every surface gets whatever its normal; 0.5 is the lab's soft ceiling light, less
    /// gives balls a darker limb.
    pub ambient: f64,
    /// Strength of the balls' specular spot, the lamp's mirror image (0 for none).
    pub specular: f64,
    /// How much a ball's cast shadow darkens the table under it (0 for none).
    pub shadow: f64,
    /// Matte texture: per-pixel spread of the balls' albedo (share of it).
    pub texture: f64,
    /// Passes of the 3×3 defocus (1 as the lens is; more is a blurrier webcam).
    pub blur: u32,
    /// JPEG quality the frame is compressed at (`None`: raw frames).
    pub jpeg_quality: Option<u8>,
}

impl Appearance {
    /// Diffuse light, sharp raw frames: the simulator as it was first built.
    pub const fn plain() -> Appearance {
        Appearance {
            ambient: 0.5,
            specular: 0.0,
            shadow: 0.0,
            texture: 0.0,
            blur: 1,
            jpeg_quality: None,
        }
    }

    /// Every effect at once, at strengths measured on real frames: a desk lamp's highlight and
    /// shadow, a dark limb, a matte surface, a compressed, slightly soft frame.
    pub const fn real() -> Appearance {
        Appearance {
            ambient: 0.3,
            specular: 0.9,
            shadow: 0.5,
            texture: 0.05,
            blur: 2,
            jpeg_quality: Some(75),
        }
    }
}

impl Lighting {
    /// Neutral office light.
    pub fn normal() -> Self {
        Lighting {
            intensity: 1.0,
            tint: [1.0; 3],
            noise: 2.0,
            appearance: Appearance::plain(),
        }
    }

    /// A dim room.
    pub fn dim() -> Self {
        Lighting {
            intensity: 0.45,
            tint: [1.08, 1.0, 0.85],
            noise: 3.0,
            appearance: Appearance::plain(),
        }
    }

    /// A bright lamp.
    pub fn bright() -> Self {
        Lighting {
            intensity: 1.5,
            tint: [0.92, 1.0, 1.1],
            noise: 2.0,
            appearance: Appearance::plain(),
        }
    }

    /// Anything from dim and warm to bright and cold, as a webcam's auto-exposure delivers it:
    /// never so bright that the board's white clips in every channel (a frame whose whites all
    /// clip shows no cast at all; over-exposure is an effect of its own).
    pub fn random(rng: &mut SmallRng) -> Self {
        let warmth: f64 = rng.random_range(-1.0..1.0);
        let mut lighting = Lighting {
            intensity: rng.random_range(0.45..1.5f64),
            tint: [1.0 + 0.12 * warmth, 1.0, 1.0 - 0.2 * warmth],
            noise: rng.random_range(1.0..4.0),
            appearance: Appearance::plain(),
        };
        lighting.unclip(BOARD_WHITE);
        lighting
    }

    /// Dim the light, if need be, until a surface of `albedo` no longer clips in every channel
    /// (its dimmest channel at 245 of 255 at most): a frame whose whites all clip shows no cast.
    pub fn unclip(&mut self, albedo: f64) {
        let dimmest = self.tint.iter().copied().fold(f64::INFINITY, f64::min);
        self.intensity = self.intensity.min(245.0 / (albedo * 255.0 * dimmest));
    }

    /// [`Lighting::random`] from a generator of its own, seeded by `seed`.
    pub fn seeded(seed: u64) -> Self {
        Self::random(&mut SmallRng::seed_from_u64(seed))
    }
}
