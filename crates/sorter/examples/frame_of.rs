//! Render the first frame of a test scene: `frame_of SEED dim|bright|normal OUT.png`.
use hephaestus_sim::{Lighting, SceneSpec, World};
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let seed: u64 = a[1].parse().unwrap();
    let lighting = match a[2].as_str() {
        "dim" => Lighting::dim(),
        "bright" => Lighting::bright(),
        _ => Lighting::normal(),
    };
    let spec = SceneSpec {
        seed,
        colors: ["red", "orange", "yellow", "green"].map(String::from).to_vec(),
        balls: 4,
        lighting,
        touching: false,
        distractor: false,
    };
    let mut w = World::new(&spec, hephaestus_sorter::renderer());
    w.frame().save(&a[3]).unwrap();
    for b in &w.balls {
        println!("{} {:?}", b.color, b.center);
    }
}
