//! The first frame of an evaluation scene: `frame_of SEED OUT.png`, and what is detected.
use hephaestus_sim::World;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let seed: u64 = a[1].parse().expect("a seed");
    let spec = hephaestus_sorter::evaluation_scene(seed);
    println!("{spec:?}");
    let mut w = World::new(&spec, hephaestus_sorter::renderer());
    w.frame().save(&a[2]).expect("write the frame");
    for b in &w.balls {
        println!(
            "{} {:?} at pixel {:?}",
            b.color,
            b.center,
            w.renderer().project(&b.center)
        );
    }
}
