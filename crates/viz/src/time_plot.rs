//! Where a sort's time went: per ball, a bar of the arm time it took and one of its bound, each
//! stacked by part (moving, grasping, looking, waiting).

use hephaestus_sorter::{BallTime, TimeParts};
use plotters::prelude::*;

use crate::PlotError;
use crate::plot::{Plot, Probe, draw, err, legend};

/// The parts' colours, in [`parts`]' order.
const PART_COLORS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(150, 150, 150),
];

/// The parts of `t`, bottom to top, named.
fn parts(t: &TimeParts) -> [(&'static str, f64); 4] {
    [
        ("moving", t.moving_s),
        ("grasping", t.grasping_s),
        ("looking", t.looking_s),
        ("waiting", t.waiting_s),
    ]
}

/// Per ball decided, two stacked bars: the arm time it took (solid) and the least the same
/// decisions could take (pale, beside it). Each part's probe is its segment's middle, valued
/// (ball index, the part's seconds).
pub fn time_per_ball(balls: &[BallTime]) -> Result<Plot, PlotError> {
    if balls.is_empty() {
        return Err(PlotError::Empty("no ball decided"));
    }
    let n = balls.len();
    // Head room for the legend above the tallest bar.
    let top = balls.iter().map(|b| b.spent.total()).fold(0.0, f64::max).max(0.1) * 1.6;
    draw(1000, 520, |root, probes| {
        root.fill(&WHITE).map_err(err)?;
        let mut chart = ChartBuilder::on(root)
            .margin(16)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .caption(
                "arm time per ball: taken (left) and its bound (right)",
                ("sans-serif", 22),
            )
            .build_cartesian_2d(0.0..n as f64, 0.0..top)
            .map_err(err)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_desc("ball (in the order decided)")
            .y_desc("arm time (s)")
            // Each ball is named under its pair of bars (below), not at the axis' ticks.
            .x_label_formatter(&|_| String::new())
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(err)?;
        let style =
            TextStyle::from(("sans-serif", 14).into_font()).pos(plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Center,
                plotters::style::text_anchor::VPos::Top,
            ));
        for (k, b) in balls.iter().enumerate() {
            let (x, y) = chart.backend_coord(&(k as f64 + 0.5, 0.0));
            root.draw(&Text::new(
                format!("{} {}", k + 1, b.color),
                (x, y + 6),
                style.clone(),
            ))
            .map_err(err)?;
        }
        for (p, color) in PART_COLORS.iter().enumerate() {
            let name = parts(&TimeParts::default())[p].0;
            let mut bars = Vec::new();
            for (k, b) in balls.iter().enumerate() {
                for (bound, t, x0) in [(false, &b.spent, 0.12), (true, &b.bound, 0.52)] {
                    let below: f64 = parts(t)[..p].iter().map(|(_, s)| s).sum();
                    let s = parts(t)[p].1;
                    if s <= 0.0 {
                        continue;
                    }
                    let k = k as f64;
                    let style = if bound {
                        color.mix(0.45).filled()
                    } else {
                        color.filled()
                    };
                    bars.push(Rectangle::new(
                        [(k + x0, below), (k + x0 + 0.36, below + s)],
                        style,
                    ));
                    if !bound {
                        let middle = (k + x0 + 0.18, below + s / 2.0);
                        probes.push(Probe {
                            series: name.to_owned(),
                            value: (k, s),
                            pixel: chart.backend_coord(&middle),
                            rgb: [color.0, color.1, color.2],
                        });
                    }
                }
            }
            let c = *color;
            chart
                .draw_series(bars)
                .map_err(err)?
                .label(name)
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], c.filled()));
        }
        legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ball(color: &str, spent: [f64; 4], bound: [f64; 4]) -> BallTime {
        let t = |[m, g, l, w]: [f64; 4]| TimeParts {
            moving_s: m,
            grasping_s: g,
            looking_s: l,
            waiting_s: w,
        };
        BallTime {
            color: color.into(),
            first_seen_mm: [120.0, 30.0],
            spent: t(spent),
            bound: t(bound),
        }
    }

    #[test]
    fn each_part_is_drawn_in_its_colour_where_it_stacks() {
        let balls = [
            ball("red", [3.0, 0.6, 0.0, 0.2], [2.4, 0.6, 0.0, 0.0]),
            ball("green", [2.5, 0.6, 0.0, 0.4], [2.1, 0.6, 0.0, 0.0]),
        ];
        let plot = time_per_ball(&balls).unwrap();
        // Three parts each (no looking time): six probes, each on its colour.
        assert_eq!(plot.probes.len(), 6);
        for p in &plot.probes {
            let px = plot.image.get_pixel(p.pixel.0 as u32, p.pixel.1 as u32).0;
            assert_eq!(px, p.rgb, "{} at {:?}", p.series, p.pixel);
        }
        // Moving sits below grasping on the same bar, waiting on top; ball 2 right of ball 1.
        let at = |series: &str, k: f64| {
            plot.probes
                .iter()
                .find(|p| p.series == series && p.value.0 == k)
                .unwrap()
                .pixel
        };
        assert!(at("moving", 0.0).1 > at("grasping", 0.0).1);
        assert!(at("waiting", 0.0).1 < at("grasping", 0.0).1);
        assert!(at("moving", 0.0).0 < at("moving", 1.0).0);
        assert!(matches!(time_per_ball(&[]), Err(PlotError::Empty(_))));
    }
}
