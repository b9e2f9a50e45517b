//! Hull-box geometry: vertical extent, submerged fraction, extents for the contact pre-check.

use nalgebra::{Vector3, Vector6};

/// The third row of R(Θ) (body → NED): the world z of a body vector v is `row · v`.
#[inline]
pub(crate) fn down_row(eta: &Vector6<f64>) -> Vector3<f64> {
    let (sphi, cphi) = eta[3].sin_cos();
    let (sth, cth) = eta[4].sin_cos();
    Vector3::new(-sth, cth * sphi, cth * cphi)
}

/// Half the vertical extent of a box of half-sizes `half` whose third rotation row is `row`.
#[inline]
pub(crate) fn vertical_half_extent(row: &Vector3<f64>, half: &Vector3<f64>) -> f64 {
    row.x.abs() * half.x + row.y.abs() * half.y + row.z.abs() * half.z
}

/// Fraction of the hull's (world-vertical) height below the surface z = 0, in [0, 1], for a box
/// centred on the body origin at depth `z` with vertical half extent `e`.
#[inline]
pub(crate) fn submerged_fraction(z: f64, e: f64) -> f64 {
    ((z + e) / (2.0 * e)).clamp(0.0, 1.0)
}

/// World-axis half extents of a box of half-sizes `half` rotated by R (body → NED), i.e. of its
/// axis-aligned bounding box: Σⱼ |R_ij| halfⱼ.
pub(crate) fn aabb_half_extents(r: &nalgebra::Matrix3<f64>, half: &Vector3<f64>) -> Vector3<f64> {
    r.abs() * half
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn fraction(eta: &Vector6<f64>, half: &Vector3<f64>) -> f64 {
        submerged_fraction(eta[2], vertical_half_extent(&down_row(eta), half))
    }

    #[test]
    fn fraction_of_a_level_hull() {
        let half = Vector3::new(0.3, 0.35, 0.15);
        let at = |z: f64| fraction(&Vector6::new(0.0, 0.0, z, 0.0, 0.0, 1.0), &half);
        assert_relative_eq!(at(1.0), 1.0);
        assert_relative_eq!(at(0.15), 1.0);
        assert_relative_eq!(at(0.0), 0.5);
        assert_relative_eq!(at(-0.075), 0.25);
        assert_relative_eq!(at(-0.2), 0.0);
    }

    #[test]
    fn rolled_hull_sticks_out_further() {
        let half = Vector3::new(0.3, 0.35, 0.15);
        let level = fraction(&Vector6::new(0.0, 0.0, 0.1, 0.0, 0.0, 0.0), &half);
        let rolled = fraction(&Vector6::new(0.0, 0.0, 0.1, 0.5, 0.0, 0.0), &half);
        assert!(rolled < level);
        let r = shoal_dynamics::kinematics::rotation(0.5, 0.0, 0.0);
        assert_relative_eq!(
            aabb_half_extents(&r, &half).z,
            vertical_half_extent(
                &down_row(&Vector6::new(0.0, 0.0, 0.0, 0.5, 0.0, 0.0)),
                &half
            ),
            epsilon = 1e-15
        );
    }
}
