//! The one place where shoal's nalgebra types meet rapier's glam types.
//!
//! Frames: the rapier world frame *is* the NED frame (x north, y east, z down — right-handed),
//! and a vehicle's rapier body frame *is* its Fossen body frame (forward, starboard, down) with
//! its origin at the body origin CO. Gravity is switched off in rapier, so its default −Y gravity
//! never matters; restoring forces come from the Fossen model. No axis swap is needed: this
//! module only changes representations (nalgebra ↔ glam, Euler angles ↔ quaternion, Fossen body
//! velocity about CO ↔ rapier world velocity of the centre of mass).

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3, Vector6};
use rapier3d_f64::math::{Pose, Rotation, Vector};

/// nalgebra → glam.
#[inline]
pub(crate) fn to_glam(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

/// glam → nalgebra.
#[inline]
pub(crate) fn from_glam(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// zyx Euler angles (φ, θ, ψ) → unit quaternion, R = Rz(ψ) Ry(θ) Rx(φ) (Fossen eq. 2.18).
#[inline]
pub(crate) fn unit_quaternion(eta: &Vector6<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(eta[3], eta[4], eta[5])
}

/// nalgebra unit quaternion → rapier rotation.
#[inline]
pub(crate) fn quat_to_glam(q: &UnitQuaternion<f64>) -> Rotation {
    Rotation::from_xyzw(q.i, q.j, q.k, q.w)
}

/// rapier rotation → nalgebra unit quaternion (renormalised).
#[inline]
pub(crate) fn quat_from_glam(r: &Rotation) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(r.w, r.x, r.y, r.z))
}

/// η (NED position of CO, zyx Euler angles) → rapier pose of the body frame.
pub(crate) fn pose_from_eta(eta: &Vector6<f64>) -> Pose {
    Pose::from_parts(
        Vector::new(eta[0], eta[1], eta[2]),
        quat_to_glam(&unit_quaternion(eta)),
    )
}

/// The angle equal to `a` modulo 2π that is nearest to `near` (keeps φ and ψ continuous).
#[inline]
pub(crate) fn unwrap_near(a: f64, near: f64) -> f64 {
    near + shoal_dynamics::wrap_angle(a - near)
}

/// rapier pose → η. Euler angles come out of the quaternion in (−π, π]; φ and ψ are unwrapped
/// to the branch nearest `previous` so that η stays continuous (as the RK4 reference's is).
pub(crate) fn eta_from_pose(pose: &Pose, previous: &Vector6<f64>) -> Vector6<f64> {
    let (phi, theta, psi) = quat_from_glam(&pose.rotation).euler_angles();
    let t = pose.translation;
    Vector6::new(
        t.x,
        t.y,
        t.z,
        unwrap_near(phi, previous[3]),
        theta,
        unwrap_near(psi, previous[5]),
    )
}

/// Fossen body velocity ν (about CO) → world-frame (linear velocity of the centre of mass at
/// body position `r_g`, angular velocity), for a body-to-NED rotation `r`:
/// v_c = R (ν₁ + ν₂ × r_g), ω = R ν₂.
pub(crate) fn world_velocity(
    r: &Matrix3<f64>,
    nu: &Vector6<f64>,
    r_g: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let v = Vector3::new(nu[0], nu[1], nu[2]);
    let w = Vector3::new(nu[3], nu[4], nu[5]);
    (r * (v + w.cross(r_g)), r * w)
}

/// The inverse of [`world_velocity`]: ν₂ = Rᵀ ω, ν₁ = Rᵀ v_c − ν₂ × r_g.
pub(crate) fn body_velocity(
    r: &Matrix3<f64>,
    v_com: &Vector3<f64>,
    omega: &Vector3<f64>,
    r_g: &Vector3<f64>,
) -> Vector6<f64> {
    let w = r.transpose() * omega;
    let v = r.transpose() * v_com - w.cross(r_g);
    Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use shoal_dynamics::kinematics::rotation;

    #[test]
    fn quaternion_is_the_fossen_zyx_rotation() {
        let eta = Vector6::new(1.0, -2.0, 3.0, 0.3, -0.4, 2.5);
        let q = unit_quaternion(&eta);
        let r = rotation(eta[3], eta[4], eta[5]);
        assert_relative_eq!(q.to_rotation_matrix().into_inner(), r, epsilon = 1e-14);
        // And the glam quaternion rotates vectors the same way.
        let g = quat_to_glam(&q);
        let v = Vector3::new(0.2, -0.7, 1.1);
        assert_relative_eq!(from_glam(g * to_glam(&v)), r * v, epsilon = 1e-14);
    }

    #[test]
    fn pose_round_trip_keeps_eta_continuous() {
        let prev = Vector6::new(0.0, 0.0, 0.0, 0.1, 0.2, 7.0);
        let eta = Vector6::new(1.0, 2.0, 3.0, 0.1 + std::f64::consts::TAU, 0.2, 7.01);
        let back = eta_from_pose(&pose_from_eta(&eta), &prev);
        let expect = Vector6::new(1.0, 2.0, 3.0, 0.1, 0.2, 7.01);
        assert_relative_eq!(back, expect, epsilon = 1e-12);
    }

    #[test]
    fn velocity_round_trip() {
        let r = rotation(0.3, -0.2, 1.0);
        let nu = Vector6::new(0.5, -0.1, 0.2, 0.3, 0.1, -0.4);
        let r_g = Vector3::new(0.01, -0.02, 0.05);
        let (v, w) = world_velocity(&r, &nu, &r_g);
        assert_relative_eq!(body_velocity(&r, &v, &w, &r_g), nu, epsilon = 1e-14);
    }
}
