//! The mounted webcam: its frame sizes, its lens and where it hangs over the table.

use hephaestus_camera::{Camera, Distortion};
use nalgebra::{IsometryMatrix3, Matrix3, Rotation3, Translation3, Vector3};

/// The frame sizes the mounted webcam delivers. 1920×1080 is what a webcam's 1080p mode gives:
/// the middle 16:9 band of the same lens's 4:3 picture at 2.4 times the 800×600 frame's
/// resolution (rows 75–525 of the 800×600 view: the board and the bins whole, the top of the
/// arm's reach cut off).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub enum FrameSize {
    /// 800×600, the course's.
    #[default]
    Svga,
    /// 1920×1080.
    FullHd,
}

impl FrameSize {
    /// Both, in order.
    pub const ALL: [FrameSize; 2] = [FrameSize::Svga, FrameSize::FullHd];

    /// Width and height (pixels).
    pub fn pixels(self) -> [u32; 2] {
        match self {
            FrameSize::Svga => [800, 600],
            FrameSize::FullHd => [1920, 1080],
        }
    }

    /// Its name (`800x600`, `1920x1080`).
    pub fn name(self) -> &'static str {
        match self {
            FrameSize::Svga => "800x600",
            FrameSize::FullHd => "1920x1080",
        }
    }

    /// The size of frames `pixels` wide and high, if one of these.
    pub fn of(pixels: [u32; 2]) -> Option<FrameSize> {
        FrameSize::ALL.into_iter().find(|f| f.pixels() == pixels)
    }

    /// Its pixels per 800×600 pixel.
    pub fn scale(self) -> f64 {
        match self {
            FrameSize::Svga => 1.0,
            FrameSize::FullHd => 2.4,
        }
    }

    /// Where pixel `p` of the 800×600 frame lies in this one.
    pub fn from_svga(self, p: [f64; 2]) -> [f64; 2] {
        let k = self.scale();
        let top = (600.0 * k - self.pixels()[1] as f64) / 2.0;
        [p[0] * k, p[1] * k - top]
    }
}

/// The camera as built: a wide-angle lens (fisheye model) on a mount near robot (230, 0, 260)
/// looking back and down at the board, giving frames of `size`. The simulator's truth; the
/// sorter never sees it.
pub fn mounted_camera(size: FrameSize) -> (Camera, IsometryMatrix3<f64>) {
    let k = size.scale();
    let [cx, cy] = size.from_svga([404.0, 297.0]);
    let camera = Camera {
        image_size: size.pixels(),
        fx: 540.0 * k,
        fy: 540.0 * k,
        cx,
        cy,
        distortion: Distortion::Fisheye {
            k1: -0.2,
            k2: -0.03,
            k3: 0.0,
            k4: 0.0,
        },
    };
    (
        camera,
        look_at(&Vector3::new(235.0, 4.0, 265.0), &Vector3::new(105.0, 0.0, 0.0)),
    )
}

/// The pose (robot → camera) of a camera at `eye` looking at `target`, image x level with the
/// table (camera axes: x right, y down, z forward).
pub fn look_at(eye: &Vector3<f64>, target: &Vector3<f64>) -> IsometryMatrix3<f64> {
    let z = (target - eye).normalize();
    let x = Vector3::new(0.0, 0.0, -1.0).cross(&z).normalize();
    let y = z.cross(&x);
    // Rows of R are the camera axes in robot coordinates.
    let r =
        Rotation3::from_matrix_unchecked(Matrix3::from_rows(&[x.transpose(), y.transpose(), z.transpose()]));
    IsometryMatrix3::from_parts(Translation3::from(-(r * eye)), r)
}
