//! One simulated sort of a `sim-eval` scene, with every transition, to look into a failure that
//! `sim-eval --json` reports: `cargo run --release -p hephaestus-scenario --example sim_once SEED`.

use hephaestus_scenario::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let seed = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let setup = SimSetup::default();
    let spec = evaluation_scene(seed, &setup.sorter);
    println!("{spec:?}");
    let r = simulate(&spec, &setup, renderer(evaluation_frame(seed)), &mut ())?;
    for t in &r.transitions {
        println!("{:7.2} {:>12} -> {:<12} {}", t.t, t.from, t.to, t.why);
    }
    for b in &r.balls {
        println!("{b:?}");
    }
    println!(
        "sorted {}/{} sim {:.1}s wall {:.2}s calib err {:.2} mm final {}",
        r.sorted, r.total, r.sim_time_s, r.wall_time_s, r.calibration_error_mm, r.final_state
    );
    Ok(())
}
