//! The workspace from above (the paper's Fig. 12): the board, the bins and the balls in the robot
//! frame, located balls filled, true positions as rings.

use hephaestus_vision::BallColor;
use hephaestus_workspace::Bin;
use nalgebra::Vector3;
use plotters::prelude::*;

use crate::PlotError;
use crate::plot::{Chart, LEGEND_W, Mark, Plot, Probe, draw, err, side_legend, span};

/// What the top view of the workspace shows (robot frame, mm).
#[derive(Debug, Clone, Default)]
pub struct TopView {
    /// The board and its place in the robot frame.
    pub board: Option<(hephaestus_camera::Board, hephaestus_camera::BoardToRobot)>,
    /// Balls located by the camera.
    pub located: Vec<(BallColor, Vector3<f64>)>,
    /// Where the balls really are (the simulator knows).
    pub truth: Vec<(BallColor, Vector3<f64>)>,
    /// The bins.
    pub bins: Vec<Bin>,
    /// A ball's radius (mm).
    pub ball_radius_mm: f64,
}

/// The colour a ball of `color` is drawn in (the one table: [`BallColor::display_rgb`]).
pub fn ball_color(color: &BallColor) -> RGBColor {
    let [r, g, b] = color.display_rgb();
    RGBColor(r, g, b)
}

/// The board, the bins and the balls seen from above in robot coordinates (the paper's
/// Fig. 12): located balls filled, true positions as rings, the robot's base at the origin.
pub fn top_view(view: &TopView) -> Result<Plot, PlotError> {
    draw(900 + LEGEND_W, 900, |root, probes| {
        root.fill(&WHITE).map_err(err)?;
        let (plot_area, legend_area) = root.split_horizontally(900);
        let squares = dark_squares(view);
        let (cx, cy, half) = extent(view, &squares);
        // Robot x points up the page and y to the left, as seen from above the base.
        let mut chart = ChartBuilder::on(&plot_area)
            .margin(16)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .caption("workspace from above (robot frame)", ("sans-serif", 22))
            .build_cartesian_2d((cy + half)..(cy - half), (cx - half)..(cx + half))
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("y (mm)")
            .y_desc("x (mm)")
            .label_style(("sans-serif", 14))
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(205, 205, 205))
            .draw()
            .map_err(err)?;
        chart
            .draw_series(squares.iter().map(|c| {
                Polygon::new(
                    c.iter().copied().map(swap).collect::<Vec<_>>(),
                    RGBColor(60, 60, 60).mix(0.35).filled(),
                )
            }))
            .map_err(err)?;
        draw_bins(&mut chart, &view.bins)?;
        draw_board_axes(&mut chart, view, probes)?;
        chart
            .draw_series([Circle::new((0.0, 0.0), 6, BLACK.filled())])
            .map_err(err)?;
        draw_balls(&mut chart, view, probes)?;
        side_legend(&legend_area, &legend_entries(view))
    })
}

/// The shapes (in gray: each is drawn in its ball's colour), then one swatch per colour shown.
fn legend_entries(view: &TopView) -> Vec<(String, Mark)> {
    let gray = RGBColor(110, 110, 110);
    let mut entries = vec![("robot base".to_owned(), Mark::Dot(BLACK))];
    if view.board.is_some() {
        entries.push((
            "board corner (0, 0)".to_owned(),
            Mark::Ring(RGBColor(230, 120, 0)),
        ));
    }
    if !view.truth.is_empty() {
        entries.push(("true position".to_owned(), Mark::Ring(gray)));
    }
    if !view.located.is_empty() {
        entries.push(("located by the camera".to_owned(), Mark::Dot(gray)));
    }
    let mut colors: Vec<&BallColor> = Vec::new();
    let shown = view.truth.iter().chain(&view.located).map(|(c, _)| c);
    for c in shown.chain(view.bins.iter().map(|b| &b.color)) {
        if !colors.contains(&c) {
            colors.push(c);
        }
    }
    for c in colors {
        let what = if view.bins.iter().any(|b| &b.color == c) {
            "ball and bin"
        } else {
            "ball"
        };
        entries.push((format!("{c} {what}"), Mark::Swatch(ball_color(c).mix(0.8))));
    }
    entries
}

/// Robot (x, y) to the top view's (across, up): x points up the page, y to the left.
fn swap((x, y): (f64, f64)) -> (f64, f64) {
    (y, x)
}

/// The board's dark squares (and the border row and column around it) in the robot frame.
fn dark_squares(view: &TopView) -> Vec<[(f64, f64); 4]> {
    let mut squares = Vec::new();
    if let Some((board, to_robot)) = &view.board {
        let s = board.square_mm;
        for j in -1..board.rows as i64 {
            for i in -1..board.cols as i64 {
                if (i + j).rem_euclid(2) != 0 {
                    continue;
                }
                let at = |u: i64, v: i64| {
                    let p = to_robot.apply(&Vector3::new(u as f64 * s, v as f64 * s, 0.0));
                    (p.x, p.y)
                };
                squares.push([at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
    }
    squares
}

/// The square (centre x, centre y, half side) that holds the base, the board, the balls and the
/// bins.
fn extent(view: &TopView, squares: &[[(f64, f64); 4]]) -> (f64, f64, f64) {
    let mut xs = vec![0.0];
    let mut ys = vec![0.0];
    for c in squares.iter().flatten() {
        xs.push(c.0);
        ys.push(c.1);
    }
    for (_, p) in view.located.iter().chain(&view.truth) {
        xs.push(p.x);
        ys.push(p.y);
    }
    for Bin {
        center_mm: c,
        half_size_mm: h,
        ..
    } in &view.bins
    {
        xs.extend([c[0] - h, c[0] + h]);
        ys.extend([c[1] - h, c[1] + h]);
    }
    let (xr, yr) = (span(xs.into_iter()), span(ys.into_iter()));
    let half = (xr.end - xr.start).max(yr.end - yr.start) / 2.0 + 10.0;
    ((xr.start + xr.end) / 2.0, (yr.start + yr.end) / 2.0, half)
}

/// The board's corner (0, 0) ringed, and its x (columns) and y (rows) axes as arrows two
/// squares long: what `calibrate board-to-robot`'s corners are counted from.
fn draw_board_axes<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    view: &TopView,
    probes: &mut Vec<Probe>,
) -> Result<(), PlotError> {
    let Some((board, to_robot)) = &view.board else {
        return Ok(());
    };
    let at = |u: f64, v: f64| {
        let p = to_robot.apply(&Vector3::new(u, v, 0.0));
        swap((p.x, p.y))
    };
    let (o, s) = (at(0.0, 0.0), 2.0 * board.square_mm);
    let origin = RGBColor(230, 120, 0);
    chart
        .draw_series([Circle::new(o, 7, origin.stroke_width(3))])
        .map_err(err)?;
    probes.push(Probe {
        series: "board corner (0, 0)".into(),
        value: o,
        pixel: chart.backend_coord(&o),
        rgb: [origin.0, origin.1, origin.2],
    });
    for (tip, name) in [(at(s, 0.0), "board x (columns)"), (at(0.0, s), "board y (rows)")] {
        chart
            .draw_series([PathElement::new(vec![o, tip], origin.stroke_width(3))])
            .map_err(err)?;
        chart
            .draw_series([Text::new(
                name.to_owned(),
                tip,
                ("sans-serif", 14).into_font().color(&origin),
            )])
            .map_err(err)?;
    }
    Ok(())
}

/// Each bin as a translucent square in its balls' colour, named beside it.
fn draw_bins<'a, DB: DrawingBackend + 'a>(chart: &mut Chart<'a, DB>, bins: &[Bin]) -> Result<(), PlotError> {
    for Bin {
        color: name,
        center_mm: c,
        half_size_mm: h,
        ..
    } in bins
    {
        let color = ball_color(name);
        chart
            .draw_series([Rectangle::new(
                [swap((c[0] - h, c[1] - h)), swap((c[0] + h, c[1] + h))],
                color.mix(0.45).filled(),
            )])
            .map_err(err)?;
        // Inside the bin, centred: a label beside it would fall on the board.
        let style = ("sans-serif", 14)
            .into_font()
            .color(&BLACK)
            .pos(plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Center,
                plotters::style::text_anchor::VPos::Center,
            ));
        chart
            .draw_series([Text::new(format!("{name} bin"), swap((c[0], c[1])), style)])
            .map_err(err)?;
    }
    Ok(())
}

/// True positions as rings a ball wide, located balls as smaller discs (each a probe).
fn draw_balls<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    view: &TopView,
    probes: &mut Vec<Probe>,
) -> Result<(), PlotError> {
    // A ball's radius in pixels at this scale.
    let r_px = {
        let a = chart.backend_coord(&(0.0, 0.0));
        let b = chart.backend_coord(&(0.0, view.ball_radius_mm.max(1.0)));
        ((b.1 - a.1).abs()).max(3)
    };
    for (name, p) in &view.truth {
        let color = ball_color(name);
        chart
            .draw_series([Circle::new(swap((p.x, p.y)), r_px, color.stroke_width(2))])
            .map_err(err)?;
    }
    for (name, p) in &view.located {
        let color = ball_color(name);
        let at = swap((p.x, p.y));
        chart
            .draw_series([Circle::new(at, (r_px * 2 / 3).max(2), color.filled())])
            .map_err(err)?;
        probes.push(Probe {
            series: format!("located {name}"),
            value: (p.x, p.y),
            pixel: chart.backend_coord(&at),
            rgb: [color.0, color.1, color.2],
        });
    }
    Ok(())
}
