//! The crate stays `no_std` without `alloc`: no dependency may have its `std` or `alloc`
//! feature enabled, and no crate known to need std may be in the tree. Checked on the
//! resolved dependency graph (`cargo tree`, normal edges only, no dev-dependencies), and,
//! where a bare-metal target is installed, by building for it.

use std::ffi::OsStr;
use std::path::Path;
use std::process::Command;

/// Runs `cargo <args> -p uamkit-control --offline` from the crate's folder and returns
/// its standard output; fails the test with cargo's standard error if cargo fails.
fn cargo(args: &[&OsStr]) -> String {
    let out = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")))
        .args(args)
        .args(["-p", "uamkit-control", "--offline"])
        .output()
        .expect("run cargo");
    assert!(
        out.status.success(),
        "cargo {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Crates that require std (or an allocator) whatever their features.
const NEEDS_STD: &[&str] = &[
    "rayon",
    "rayon-core",
    "crossbeam-utils",
    "crossbeam-deque",
    "toml",
    "serde_json",
    "matrixmultiply",
];

/// The offending lines of `cargo tree -e features,normal` output, if any.
pub fn violations(tree: &str) -> Vec<String> {
    let mut bad = Vec::new();
    for line in tree.lines() {
        let item = line.trim_start_matches(|c: char| !c.is_ascii_alphanumeric());
        let name = item.split_whitespace().next().unwrap_or("");
        let std_feature = item.contains("feature \"std\"") || item.contains("feature \"alloc\"");
        let std_crate = NEEDS_STD.contains(&name) && !item.contains("feature");
        if std_feature || std_crate {
            bad.push(line.trim().to_string());
        }
    }
    bad
}

#[test]
fn dependency_tree_has_no_std() {
    let tree = cargo(&["tree".as_ref(), "-e".as_ref(), "features,normal".as_ref()]);
    assert!(tree.contains("nalgebra feature \"libm\""), "{tree}");
    let bad = violations(&tree);
    assert!(
        bad.is_empty(),
        "uamkit-control must stay no_std without alloc, but:\n{}\n\n{tree}",
        bad.join("\n")
    );
}

#[test]
fn the_check_catches_std() {
    // Lines as cargo prints them when a dependency turns std on.
    let tree = "uamkit-control v0.1.0\n└── nalgebra feature \"std\"\n    ├── nalgebra v0.35.0\n    │   ├── matrixmultiply v0.3.11\n";
    assert_eq!(
        violations(tree),
        [
            "└── nalgebra feature \"std\"",
            "│   ├── matrixmultiply v0.3.11"
        ]
    );
    assert!(violations("uamkit-control v0.1.0\n└── libm feature \"default\"\n").is_empty());
}

#[test]
fn builds_for_a_bare_metal_target_when_installed() {
    let installed = Command::new("rustup")
        .args(["target", "list", "--installed"])
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
        .unwrap_or_default();
    let Some(target) = installed
        .lines()
        .map(str::trim)
        .find(|t| t.contains("-none"))
    else {
        eprintln!(
            "skipped: no bare-metal target installed (rustup target list --installed: {:?}); \
             install e.g. thumbv7em-none-eabihf to build uamkit-control for it",
            installed.split_whitespace().collect::<Vec<_>>()
        );
        return;
    };
    let dir = std::env::temp_dir().join(format!("uamkit-control-{target}"));
    cargo(&[
        "build".as_ref(),
        "--target".as_ref(),
        target.as_ref(),
        "--target-dir".as_ref(),
        dir.as_os_str(),
    ]);
}

#[test]
fn the_arm_controllers_run_on_stack_buffers_in_the_no_std_build() {
    // An integration test links the library built without `cfg(test)`: under
    // `cargo test -p uamkit-control` (no `std` feature) that is the `#![no_std]` build.
    // The arm interface works there on fixed-size data alone: every registered kind, by
    // `&mut dyn`, writes `n` torques into a stack array.
    use uamkit_control::arm::{
        self, ArmController, ComputedTorque, ComputedTorqueGains, JointInput, JointMeasured,
        JointModel, JointPd, JointPdGains, JointReference, ModelTerms, MAX_ARM_JOINTS,
    };
    let mut pd = JointPd::new(JointPdGains::default());
    let mut ct = ComputedTorque::new(ComputedTorqueGains::default());
    let controllers: [&mut dyn ArmController; 2] = [&mut pd, &mut ct];
    assert_eq!(arm::KINDS.len(), controllers.len());
    let mut model = JointModel::zeros(MAX_ARM_JOINTS);
    for j in 0..MAX_ARM_JOINTS {
        model.inertia[j][j] = 0.01;
        model.gravity[j] = 0.1 * j as f64;
    }
    let mut reference = JointReference::default();
    reference.theta[0] = 0.1;
    for (c, terms) in controllers
        .into_iter()
        .zip([ModelTerms::Gravity, ModelTerms::Full])
    {
        assert_eq!(c.model_terms(), terms);
        let mut tau = [f64::NAN; MAX_ARM_JOINTS];
        c.update(
            &JointInput::new(JointMeasured::default(), reference, model),
            1e-3,
            &mut tau,
        )
        .unwrap();
        assert!(tau[0] > 0.0);
        assert_eq!(tau[1..], model.gravity[1..]);
        assert_eq!(c.state_len(), 0);
        c.save_state(&mut []);
        c.restore_state(&[]).unwrap();
    }
}
