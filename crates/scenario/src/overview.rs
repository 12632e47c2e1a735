//! A picture of the simulated workspace from a viewer's place beside the table: the same ray
//! caster as the simulated camera, through a plain pinhole lens, so it shows the arm, the board,
//! the bins and the balls exactly as the simulation holds them.

use hephaestus_camera::{Camera, Distortion};
use hephaestus_kinematics::units::radians;
use hephaestus_sim::{Renderer, Scene, look_at};
use image::RgbImage;
use nalgebra::{IsometryMatrix3, Vector3};

/// A `width` × `height` pinhole camera (60° across) in front of the arm and to its right, a
/// little above, looking at the board; with its pose (robot → camera).
pub fn viewer_camera(width: u32, height: u32) -> (Camera, IsometryMatrix3<f64>) {
    let f = width as f64 / 2.0 / radians(30f64).tan();
    let camera = Camera {
        image_size: [width, height],
        fx: f,
        fy: f,
        cx: width as f64 / 2.0,
        cy: height as f64 / 2.0,
        distortion: Distortion::none_pinhole(),
    };
    (
        camera,
        look_at(
            &Vector3::new(420.0, -330.0, 330.0),
            &Vector3::new(90.0, 10.0, 30.0),
        ),
    )
}

/// `scene` seen by the [`viewer_camera`].
pub fn overview(scene: &Scene, width: u32, height: u32) -> RgbImage {
    let (camera, pose) = viewer_camera(width, height);
    Renderer::new(camera, pose).render(scene, 0)
}
