//! Property tests of the rotation conventions (docs/DESIGN.md §3), with explicit elementary rotation
//! matrices and nalgebra's own constructors as independent oracles.

use helistate_core::rotation::{
    attitude_error, euler_jacobian, euler_jacobian_inverse, euler_with_jacobian, exp_local,
    from_euler, log_local, quat_from_xyzw, skew, to_euler, to_xyzw, wrap_angle,
};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use std::f64::consts::{FRAC_PI_2, PI};

fn rx(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}
fn ry(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}
fn rz(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

fn angle() -> impl Strategy<Value = f64> {
    -PI..PI
}
/// Pitch away from the ±90° singularity.
fn pitch() -> impl Strategy<Value = f64> {
    (-FRAC_PI_2 + 0.05)..(FRAC_PI_2 - 0.05)
}
fn unit_quat() -> impl Strategy<Value = UnitQuaternion<f64>> {
    (angle(), pitch(), angle()).prop_map(|(r, p, y)| from_euler(r, p, y))
}
fn small_vector(scale: f64) -> impl Strategy<Value = Vector3<f64>> {
    (-scale..scale, -scale..scale, -scale..scale).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

proptest! {
    // Reproducible: a fixed seed and case count, so a CI failure recurs locally; the cases
    // saved in rotation.proptest-regressions run first.
    #![proptest_config(ProptestConfig {
        cases: 512,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x4865_6c69),
        ..ProptestConfig::default()
    })]
    #[test]
    fn euler_builds_rz_ry_rx(r in angle(), p in pitch(), y in angle()) {
        let q = from_euler(r, p, y);
        let expected = rz(y) * ry(p) * rx(r);
        prop_assert!((q.to_rotation_matrix().matrix() - expected).norm() < 1e-12);
        // nalgebra's documented roll–pitch–yaw constructor agrees.
        let n = UnitQuaternion::from_euler_angles(r, p, y);
        prop_assert!(q.angle_to(&n) < 1e-12);
    }

    #[test]
    fn euler_round_trip(r in angle(), p in pitch(), y in angle()) {
        let e = to_euler(&from_euler(r, p, y));
        prop_assert!(wrap_angle(e[0] - r).abs() < 1e-9);
        prop_assert!((e[1] - p).abs() < 1e-9);
        prop_assert!(wrap_angle(e[2] - y).abs() < 1e-9);
    }

    #[test]
    fn euler_with_jacobian_is_to_euler_and_euler_jacobian(q in unit_quat()) {
        // The trigonometry-free Euler-rate matrix of the measurement updates against the one
        // built from sin and cos of the angles; pitch within 89.4° of level, as the updates
        // require (MIN_COS_PITCH is 1e-3).
        let (e, cp, w) = euler_with_jacobian(&q);
        prop_assert_eq!(e, to_euler(&q));
        prop_assert!((cp - e[1].cos()).abs() < 1e-12);
        if cp > 1e-2 {
            let dense = euler_jacobian(e[0], e[1]);
            prop_assert!((w - dense).norm() < 1e-11 * dense.norm() / cp, "{} {}", w, dense);
        }
    }

    #[test]
    fn rotates_body_into_ned(q in unit_quat(), v in small_vector(10.0)) {
        // v_ned = R(q) v_body, and q ⊗ [v, 0] ⊗ q* is the same rotation.
        let r = q.to_rotation_matrix();
        let by_quat = (q.quaternion() * nalgebra::Quaternion::from_imag(v) * q.quaternion().conjugate()).imag();
        prop_assert!((r * v - by_quat).norm() < 1e-12 * (1.0 + v.norm()));
    }

    #[test]
    fn xyzw_round_trip_reports_non_negative_w(q in unit_quat()) {
        let c = to_xyzw(&q);
        prop_assert!(c[3] >= 0.0);
        let back = quat_from_xyzw("q", c).unwrap();
        prop_assert!(back.angle_to(&q) < 1e-12);
        let neg = quat_from_xyzw("q", [-c[0], -c[1], -c[2], -c[3]]).unwrap();
        let n = to_xyzw(&neg);
        for i in 0..4 {
            prop_assert!((n[i] - c[i]).abs() < 1e-15);
        }
    }

    #[test]
    fn composition_and_inverse(a in unit_quat(), b in unit_quat(), v in small_vector(5.0)) {
        let ab = a * b;
        let m = a.to_rotation_matrix().matrix() * b.to_rotation_matrix().matrix();
        prop_assert!((ab.to_rotation_matrix().matrix() - m).norm() < 1e-12);
        prop_assert!(((a.inverse() * a) * v - v).norm() < 1e-12 * (1.0 + v.norm()));
        prop_assert!((a.inverse().to_rotation_matrix().matrix() - a.to_rotation_matrix().matrix().transpose()).norm() < 1e-12);
    }

    #[test]
    fn local_error_round_trip(q in unit_quat(), d in small_vector(0.5)) {
        // q_true = q_est ⊗ δq(δθ)  ⇔  δθ = attitude_error(q_true, q_est)
        let q_true = q * exp_local(&d);
        prop_assert!((attitude_error(&q_true, &q) - d).norm() < 1e-12);
        prop_assert!((log_local(&exp_local(&d)) - d).norm() < 1e-12);
        // local (body) error: R_true = R_est exp([δθ×])
        let r_true = q.to_rotation_matrix().matrix() * exp_local(&d).to_rotation_matrix().matrix();
        prop_assert!((q_true.to_rotation_matrix().matrix() - r_true).norm() < 1e-12);
    }

    #[test]
    fn small_angle_quaternion(d in small_vector(1e-4)) {
        // δq ≈ [δθ/2, 1] to second order.
        let c = to_xyzw(&exp_local(&d));
        let err = Vector3::new(c[0], c[1], c[2]) - 0.5 * d;
        prop_assert!(err.norm() < 1e-12);
        prop_assert!((c[3] - 1.0).abs() <= 0.125 * d.norm_squared() + 1e-16);
    }

    #[test]
    fn euler_jacobian_is_derivative(q in unit_quat(), d in small_vector(1.0)) {
        let e0 = to_euler(&q);
        let w = euler_jacobian(e0[0], e0[1]);
        let h = 1e-6;
        let e1 = to_euler(&(q * exp_local(&(d * h))));
        let fd = Vector3::new(wrap_angle(e1[0] - e0[0]), e1[1] - e0[1], wrap_angle(e1[2] - e0[2])) / h;
        let scale = 1.0 / e0[1].cos().powi(2);
        prop_assert!((fd - w * d).norm() < 1e-4 * scale * (1.0 + d.norm()));
        let wi = euler_jacobian_inverse(e0[0], e0[1]);
        prop_assert!((w * wi - Matrix3::identity()).norm() < 1e-9 * scale);
    }

    #[test]
    fn skew_is_cross_product(a in small_vector(3.0), b in small_vector(3.0)) {
        prop_assert!((skew(&a) * b - a.cross(&b)).norm() < 1e-14);
    }

    #[test]
    fn wrap_is_in_half_open_interval(a in -100.0..100.0_f64) {
        let w = wrap_angle(a);
        prop_assert!(w > -PI && w <= PI);
        prop_assert!(((a - w) / (2.0 * PI)).fract().abs() < 1e-9 || ((a - w) / (2.0 * PI)).fract().abs() > 1.0 - 1e-9);
    }
}

#[test]
fn bad_quaternions_are_rejected() {
    assert!(quat_from_xyzw("q0", [0.0, 0.0, f64::NAN, 1.0]).is_err());
    let e = quat_from_xyzw("q0", [0.0, 0.0, 0.0, 2.0]).unwrap_err();
    assert_eq!(e.field, "q0");
}

#[test]
fn wrap_boundary() {
    assert_eq!(wrap_angle(PI), PI);
    assert_eq!(wrap_angle(-PI), PI);
}
