//! The `hover` example converges: the proposed controller brings the hand-written
//! rigid body to the hover point, level, at the commanded yaw.

#[path = "../examples/hover.rs"]
mod hover;

use uamkit_control::math::{euler_from_quat, Vec3};

#[test]
fn hover_example_converges() {
    let target = Vec3::new(1.0, -0.5, 2.0);
    let b = hover::fly(target, 0.3, 15.0);
    let e = euler_from_quat(b.q.quaternion());
    assert!((b.x - target).norm() < 1e-3, "position {:?}", b.x);
    assert!(b.v.norm() < 1e-3, "velocity {:?}", b.v);
    assert!(e.x.abs() < 1e-3 && e.y.abs() < 1e-3, "tilt {e:?}");
    assert!((e.z - 0.3).abs() < 1e-3, "yaw {}", e.z);
    // Halfway it is still on its way: the test is not trivially satisfied.
    let mid = hover::fly(target, 0.3, 1.0);
    assert!((mid.x - target).norm() > 0.1, "{:?}", mid.x);
}
