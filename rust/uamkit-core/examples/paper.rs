//! Runs the three paper scenarios with both controllers and prints the RMSE table as
//! JSON and Markdown, beside the paper's numbers (SPEC §6).
//!
//! `cargo run --release -p uamkit-core --example paper [-- --json PATH]`
//! (`--json PATH` also writes the JSON table to PATH).
//!
//! The baseline "\[23\]" is our reconstruction (SPEC §5b): the paper gives no equations.

use uamkit_core::metrics::Summary;
use uamkit_core::scenario::Scenario;
use uamkit_core::sim::simulate;

/// The paper's Tables 2–4: (scenario, controller) → per-axis RMSE.
const PAPER: &[(&str, &str, [f64; 3])] = &[
    ("paper-position", "proposed", [0.0485, 0.5385, 0.1676]),
    ("paper-position", "baseline", [0.1176, 0.5712, 0.1676]),
    ("paper-attitude-s1", "proposed", [0.0422, 0.0222, 6.1043e-4]),
    ("paper-attitude-s1", "baseline", [0.0483, 0.0286, 0.0018]),
    ("paper-attitude-s2", "proposed", [0.0311, 0.0224, 0.0012]),
    ("paper-attitude-s2", "baseline", [0.0513, 0.0470, 0.0028]),
];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut rows = Vec::new();
    for (name, ctrl, paper) in PAPER {
        let sc = Scenario::builtin(name)?.with_controller(ctrl)?;
        let log = simulate(&sc)?;
        let s = Summary::of(&log);
        let ours = if *name == "paper-position" {
            s.position_rmse
        } else {
            s.attitude_rmse
        };
        rows.push((*name, *ctrl, ours, *paper));
    }
    // JSON (hand-written: the example needs no serde_json). `{:e}` prints the shortest
    // representation that round-trips, so the numbers are exact.
    let mut json = String::from("[\n");
    for (i, (name, ctrl, ours, paper)) in rows.iter().enumerate() {
        let comma = if i + 1 < rows.len() { "," } else { "" };
        json.push_str(&format!(
            "  {{\"scenario\": \"{name}\", \"controller\": \"{ctrl}\", \"rmse\": [{:e}, {:e}, {:e}], \"paper\": [{:e}, {:e}, {:e}]}}{comma}\n",
            ours[0], ours[1], ours[2], paper[0], paper[1], paper[2]
        ));
    }
    json.push(']');
    println!("{json}\n");
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--json") {
        let path = args.get(i + 1).ok_or("--json needs a path")?;
        std::fs::write(path, &json)?;
    }
    println!("| scenario | controller | axis 1 | axis 2 | axis 3 | paper axis 1 | paper axis 2 | paper axis 3 |");
    println!("|---|---|---|---|---|---|---|---|");
    for (name, ctrl, ours, paper) in &rows {
        println!(
            "| {name} | {ctrl} | {:.4} | {:.4} | {:.2e} | {:.4} | {:.4} | {:.2e} |",
            ours[0], ours[1], ours[2], paper[0], paper[1], paper[2]
        );
    }
    println!("\nUnits: m for paper-position (x, y, z), rad for the attitude scenarios (φ, θ, ψ).");
    println!("The baseline is our reconstruction of [23] (SPEC §5b); the paper publishes no equations for it.");
    Ok(())
}
