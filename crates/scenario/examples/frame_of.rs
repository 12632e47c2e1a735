//! The first frame of an evaluation scene: `frame_of SEED OUT.png`, and what is detected.
use hephaestus_sim::World;
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().collect();
    let (Some(seed), Some(out)) = (a.get(1).and_then(|s| s.parse::<u64>().ok()), a.get(2)) else {
        return Err("usage: frame_of SEED OUT.png".into());
    };
    let spec = hephaestus_scenario::evaluation_scene(seed, &Default::default());
    println!("{spec:?}");
    let mut w = World::new(
        &spec,
        hephaestus_scenario::renderer(hephaestus_scenario::evaluation_frame(seed)),
    );
    w.frame().save(out).map_err(|e| format!("{out}: {e}"))?;
    for b in &w.balls {
        println!(
            "{} {:?} at pixel {:?}",
            b.color,
            b.center,
            w.renderer().project(&b.center)
        );
    }
    Ok(())
}
