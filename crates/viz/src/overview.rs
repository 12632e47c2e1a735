//! A picture of the simulated workspace from a viewer's place beside the table: the same ray
//! caster as the simulated camera, through a plain pinhole lens, so it shows the arm, the board,
//! the bins and the balls exactly as the simulation holds them.

use hephaestus_camera::{Camera, Distortion};
use hephaestus_sim::{Renderer, Scene};
use image::RgbImage;
use nalgebra::{IsometryMatrix3, Matrix3, Rotation3, Translation3, Vector3};

/// A `width` × `height` pinhole camera (60° across) in front of the arm and to its right, a
/// little above, looking at the board; with its pose (robot → camera).
pub fn viewer_camera(width: u32, height: u32) -> (Camera, IsometryMatrix3<f64>) {
    let f = width as f64 / 2.0 / (30f64).to_radians().tan();
    let camera = Camera {
        image_size: [width, height],
        fx: f,
        fy: f,
        cx: width as f64 / 2.0,
        cy: height as f64 / 2.0,
        distortion: Distortion::none_pinhole(),
    };
    let eye = Vector3::new(420.0, -330.0, 330.0);
    let target = Vector3::new(90.0, 10.0, 30.0);
    let z = (target - eye).normalize();
    let x = Vector3::new(0.0, 0.0, -1.0).cross(&z).normalize();
    let y = z.cross(&x);
    let r =
        Rotation3::from_matrix_unchecked(Matrix3::from_rows(&[x.transpose(), y.transpose(), z.transpose()]));
    (
        camera,
        IsometryMatrix3::from_parts(Translation3::from(-(r * eye)), r),
    )
}

/// `scene` seen by the [`viewer_camera`].
pub fn overview(scene: &Scene, width: u32, height: u32) -> RgbImage {
    let (camera, pose) = viewer_camera(width, height);
    Renderer::new(camera, pose).render(scene, 0)
}
