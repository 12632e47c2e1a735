//! The arm's links as solids: one capsule per link, for the simulated camera, the URDF and the
//! 3-D view alike, so all three draw the same arm.

use nalgebra::Vector3;

use crate::{ArmModel, JointVector};

/// One link as a capsule (a segment with a radius), in the robot frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkShape {
    /// Its name (the URDF's visual).
    pub name: &'static str,
    /// The DH frame (index into [`crate::Frames`]) the link moves with: the frame before the
    /// joint that drives it.
    pub frame: usize,
    /// One end (robot frame, mm).
    pub a: Vector3<f64>,
    /// The other end (robot frame, mm).
    pub b: Vector3<f64>,
    /// Radius (mm).
    pub radius: f64,
}

/// The last stretch of the forearm is the gripper: it closes around the ball at the tool point.
pub const GRIPPER_LENGTH_MM: f64 = 16.0;

impl ArmModel {
    /// The base column, upper arm and forearm (up to the gripper) at `q`.
    pub fn link_shapes(&self, q: &JointVector) -> [LinkShape; 3] {
        let f = self.frames(q);
        let o = |i: usize| f.0[i].translation.vector;
        let tool = o(3);
        let wrist = tool + (o(2) - tool).normalize() * GRIPPER_LENGTH_MM;
        [
            LinkShape {
                name: "base",
                frame: 0,
                a: Vector3::zeros(),
                b: o(1),
                radius: 30.0,
            },
            LinkShape {
                name: "upper_arm",
                frame: 1,
                a: o(1),
                b: o(2),
                radius: 14.0,
            },
            LinkShape {
                name: "forearm",
                frame: 2,
                a: o(2),
                b: wrist,
                radius: 11.0,
            },
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn links_chain_from_the_base_to_the_gripper() {
        let arm = ArmModel::hephaestus();
        let q = JointVector::new(0.4, 0.3, -0.5);
        let s = arm.link_shapes(&q);
        assert_eq!(s[0].a, Vector3::zeros());
        assert_eq!(s[0].b, s[1].a);
        assert_eq!(s[1].b, s[2].a);
        let tool = arm.forward(&q);
        assert!(((s[2].b - tool).norm() - GRIPPER_LENGTH_MM).abs() < 1e-9);
    }
}
