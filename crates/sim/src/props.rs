//! What lies about the balls on a bench of the course besides the board, the bins and the
//! distractors: the table's surface, a mat of it, drilled holes, lit LEDs, a tool, a cable; and
//! where a scene puts them, clear of the balls.

use hephaestus_render::{Prop, SimBall, Surface};
use hephaestus_workspace::Bin;
use nalgebra::Vector3;
use rand::RngExt;
use rand::rngs::SmallRng;

/// What lies about the balls besides the board, the bins and the distractor: what the table is
/// made of and things on it that are no balls, as the course's other benches have them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Surroundings {
    /// The table around the board. Unless it is the lab's bench, a mat of it lies on the board
    /// under some of the balls: on other benches the balls lie on the table itself, and the
    /// board must stay whole for the extrinsics photo (the mat goes down with the balls).
    pub table: Surface,
    /// Lit red LEDs (a controller board's) among the balls.
    pub leds: usize,
    /// A screwdriver with a red handle lying among the balls.
    pub tool: bool,
    /// Holes drilled through the plate, cork showing through.
    pub holes: usize,
    /// A black cable draped across one of the balls (the first), parting it in the camera's
    /// view.
    pub cable: bool,
}

/// How far a prop keeps from a ball (mm): far enough that the ball, standing up from the table,
/// does not touch it in the mounted camera's oblique view (a ball touching something of a
/// neighbouring hue is a test of its own: a bin's).
const PROP_GAP_MM: f64 = 8.0;

/// The props of `surroundings`, drawn after the balls and the distractors (so a seed's balls
/// stay where they were): a mat across the balls' rows, then holes, LEDs and a tool, each clear
/// of the balls, the distractors, the bins and one another, and a cable across the first ball,
/// clear of the rest (at most 200 tries each).
pub(crate) fn place_props(
    surroundings: &Surroundings,
    balls: &[SimBall],
    clutter: &[SimBall],
    bins: &[Bin],
    rng: &mut SmallRng,
) -> Vec<Prop> {
    let mut props = Vec::new();
    if surroundings.table != Surface::Bench {
        // 110 mm of the balls' 210 mm wide field, the whole of its depth: about half the balls.
        let y0 = rng.random_range(-125.0..15.0);
        props.push(Prop::Mat {
            surface: surroundings.table,
            min: [55.0, y0],
            max: [200.0, y0 + 110.0],
        });
    }
    // Whether a disc of radius `r` at `p` keeps clear of the balls `near` (and the distractors),
    // the bins and the props so far.
    let clear_of = |near: &[SimBall], props: &[Prop], p: [f64; 2], r: f64| {
        near.iter()
            .chain(clutter)
            .all(|b| (b.center.xy() - nalgebra::Vector2::from(p)).norm() >= b.radius + r + PROP_GAP_MM)
            && bins.iter().all(|b| b.distance_xy(p[0], p[1]) >= r + 3.0)
            && props.iter().all(|q| q.clear_of(p, r))
    };
    let clear = |props: &[Prop], p: [f64; 2], r: f64| clear_of(balls, props, p, r);
    let spot = |rng: &mut SmallRng| [rng.random_range(60.0..195.0), rng.random_range(-110.0..110.0)];
    for _ in 0..surroundings.holes {
        let radius = rng.random_range(4.0..6.0);
        if let Some(center) = (0..200).map(|_| spot(rng)).find(|p| clear(&props, *p, radius)) {
            props.push(Prop::Hole {
                center,
                radius,
                below: Surface::Cork,
            });
        }
    }
    for _ in 0..surroundings.leds {
        let radius = 2.5;
        if let Some([x, y]) = (0..200)
            .map(|_| spot(rng))
            .find(|p| clear(&props, *p, radius * 4.0))
        {
            props.push(Prop::Led {
                center: Vector3::new(x, y, radius),
                radius,
                emission: [3.0, 0.35, 0.25],
            });
        }
    }
    if surroundings.tool {
        // The whole tool lies clear: its handle's middle, and points along it every 10 mm.
        let placed = (0..200).find_map(|_| {
            let (at, angle) = (spot(rng), rng.random_range(0.0..std::f64::consts::TAU));
            let tool = Prop::screwdriver(at, angle);
            let mut along = (-3..=9).map(|k| {
                let t = k as f64 * 10.0;
                [at[0] + t * angle.cos(), at[1] + t * angle.sin()]
            });
            along.all(|p| clear(&props, p, 7.0)).then_some(tool)
        });
        props.extend(placed.into_iter().flatten());
    }
    if surroundings.cable
        && let Some(ball) = balls.first()
    {
        // Across the ball near its centre, clear of the other balls along the table (the
        // prop's own ball is left out), the bins and the other props.
        let others = &balls[1..];
        let placed = (0..200).find_map(|_| {
            let (offset, angle) = (
                rng.random_range(-4.0..4.0),
                rng.random_range(0.0..std::f64::consts::PI),
            );
            let cable = Prop::cable_over([ball.center.x, ball.center.y], ball.radius, offset, angle);
            // Points every few mm along its length, on the table's plane.
            let rods = cable.iter().filter_map(|prop| match prop {
                Prop::Rod(c) => Some(c),
                _ => None,
            });
            let mut along = rods.flat_map(|c| {
                (0..=10).map(move |k| {
                    let p = c.a.xy() + (c.b.xy() - c.a.xy()) * (k as f64 / 10.0);
                    [p.x, p.y]
                })
            });
            along
                .all(|p| clear_of(others, &props, p, Prop::CABLE_RADIUS_MM))
                .then_some(cable)
        });
        props.extend(placed.into_iter().flatten());
    }
    props
}
