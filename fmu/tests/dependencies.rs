//! The FMU links only what it uses: `uamkit-core` without its `scenario` and `parallel`
//! features, so no toml, serde or rayon in its (normal, non-dev) dependency tree.

use std::process::Command;

#[test]
fn no_toml_serde_or_rayon() {
    let out = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args([
            "tree",
            "-p",
            "uamkit-fmu",
            "-e",
            "normal",
            "--prefix",
            "none",
            "--offline",
        ])
        .output()
        .expect("run cargo tree");
    assert!(
        out.status.success(),
        "cargo tree failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let tree = String::from_utf8(out.stdout).unwrap();
    let names: Vec<&str> = tree
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .collect();
    assert!(names.contains(&"uamkit-core"), "{tree}");
    assert!(names.contains(&"uamkit-control"), "{tree}");
    for banned in [
        "toml",
        "serde",
        "serde_core",
        "serde_derive",
        "rayon",
        "rayon-core",
    ] {
        assert!(
            !names.contains(&banned),
            "`{banned}` is in the FMU's dependency tree:\n{tree}"
        );
    }
}
