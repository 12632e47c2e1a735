//! Render one simulated frame: `cargo run --release -p hephaestus-sim --example render_scene OUT.png [SEED]`.

use hephaestus_sim::{Lighting, SceneSpec, World, mounted_renderer};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args().nth(1).unwrap_or_else(|| "scene.png".into());
    let seed = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let spec = SceneSpec {
        seed,
        colors: ["red", "orange", "yellow", "green"]
            .map(hephaestus_vision::BallColor::from)
            .to_vec(),
        balls: 4,
        lighting: Lighting::normal(),
        touching: false,
        distractor: false,
        green: hephaestus_sim::GreenShade::default(),
        surroundings: Default::default(),
        bins: hephaestus_workspace::course_bins(),
    };
    let t0 = std::time::Instant::now();
    let renderer = mounted_renderer(hephaestus_sim::FrameSize::Svga);
    println!("rays in {:?}", t0.elapsed());
    let mut world = World::new(&spec, renderer);
    let t0 = std::time::Instant::now();
    let mut img = world.frame();
    println!("first frame in {:?}", t0.elapsed());
    let t0 = std::time::Instant::now();
    for _ in 0..20 {
        img = world.frame();
    }
    println!("frame in {:?} (mean of 20)", t0.elapsed() / 20);
    img.save(&out).map_err(|e| format!("{out}: {e}"))?;
    Ok(())
}
