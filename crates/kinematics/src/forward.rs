//! Forward and velocity kinematics.

use nalgebra::{IsometryMatrix3, Matrix3, Vector3};

use crate::model::{ArmModel, JointVector};

/// Every frame of the chain in the robot base frame: `T_0^1` (after the fixed base row),
/// `T_0^2`, `T_0^3` and the tool `T_0^4`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frames(pub [IsometryMatrix3<f64>; 4]);

impl Frames {
    /// The tool pose `T_0^4`.
    pub fn tool(&self) -> &IsometryMatrix3<f64> {
        &self.0[3]
    }
}

impl ArmModel {
    #[inline(always)]
    fn joint_trig(&self, q: &JointVector) -> [(f64, f64); 3] {
        [0, 1, 2].map(|i| (q[i] + self.joints[i].dh.theta).sin_cos())
    }

    /// Tool position (mm) for joint angles `q` (rad).
    ///
    /// ```
    /// use hephaestus_kinematics::{ArmModel, JointVector};
    /// let arm = ArmModel::hephaestus();
    /// let p = arm.forward(&JointVector::zeros());
    /// assert!((p - nalgebra::Vector3::new(100.0, 0.0, 195.0)).norm() < 1e-9);
    /// ```
    #[inline]
    pub fn forward(&self, q: &JointVector) -> Vector3<f64> {
        let [t1, t2, t3] = self.joint_trig(q);
        let [j1, j2, j3] = &self.joints;
        // Apply the rows right to left to the tool origin: no matrix products needed.
        let p = j3.dh.apply(t3, Vector3::zeros());
        let p = j2.dh.apply(t2, p);
        let p = j1.dh.apply(t1, p);
        (self.base_transform * nalgebra::Point3::from(p)).coords
    }

    /// Every frame `T_0^i` of the chain, ending with the tool.
    pub fn frames(&self, q: &JointVector) -> Frames {
        let trig = self.joint_trig(q);
        let t1 = self.base_transform * self.joints[0].dh.transform(trig[0]);
        let t2 = t1 * self.joints[1].dh.transform(trig[1]);
        let t3 = t2 * self.joints[2].dh.transform(trig[2]);
        Frames([self.base_transform, t1, t2, t3])
    }

    /// Position Jacobian ∂p/∂q (mm/rad), exact: column i is `z_i × (p − o_i)`, with `z_i`, `o_i`
    /// the axis and origin of joint i.
    pub fn jacobian(&self, q: &JointVector) -> Matrix3<f64> {
        let Frames([t0, t1, t2, t3]) = self.frames(q);
        let p = t3.translation.vector;
        let column = |t: &IsometryMatrix3<f64>| {
            let z = t.rotation.matrix().column(2).into_owned();
            z.cross(&(p - t.translation.vector))
        };
        Matrix3::from_columns(&[column(&t0), column(&t1), column(&t2)])
    }

    /// Yoshikawa's manipulability `sqrt(det(J Jᵀ)) = |det J|` (mm³/rad³); zero at a singularity.
    pub fn manipulability(&self, q: &JointVector) -> f64 {
        self.jacobian(q).determinant().abs()
    }

    /// Ratio of the smallest to the largest singular value of J, in [0, 1]: a unit-free
    /// singularity measure (0 = singular, 1 = isotropic).
    pub fn inverse_condition(&self, q: &JointVector) -> f64 {
        let sv = self.jacobian(q).singular_values();
        let max = sv.max();
        if max > 0.0 { sv.min() / max } else { 0.0 }
    }
}
