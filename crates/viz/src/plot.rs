//! Charts as RGB images (plotters on a bitmap, text in the bundled font): joint trajectories
//! (the paper's Figs. 13–14), the tool path (Fig. 15), the calibration's per-view error
//! (Fig. 8) and reprojected corners (Fig. 9).
//!
//! Every chart also returns [`Probe`]s: where a few of its data points landed in the image and
//! in which colour, so tests can check that a chart draws its data where it says.

use image::RgbImage;
use nalgebra::{Vector2, Vector3};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::series::JointSeries;
use crate::{PlotError, font};

/// A data point of a chart and where it was drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct Probe {
    /// The series it belongs to.
    pub series: String,
    /// Its data value (x, y).
    pub value: (f64, f64),
    /// Where it was drawn (pixels).
    pub pixel: (i32, i32),
    /// The series' colour.
    pub rgb: [u8; 3],
}

/// A chart and its probes.
#[derive(Debug, Clone)]
pub struct Plot {
    /// The chart.
    pub image: RgbImage,
    /// Where its data points were drawn.
    pub probes: Vec<Probe>,
}

/// One colour per joint, readable on white.
pub const JOINT_COLORS: [RGBColor; 3] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
];
const MEASURED: RGBColor = RGBColor(20, 20, 20);
/// Via points passed without stopping: a grey-violet that no joint colour is.
const VIA: RGBColor = RGBColor(140, 110, 170);

/// plotters' errors are generic over the drawing backend, whose error type its signatures do
/// not bound to `'static`: they are kept as their message.
pub(crate) fn err<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Draw(e.to_string().into())
}

/// Draw into a fresh white `w` × `h` image.
pub(crate) fn draw(
    w: u32,
    h: u32,
    f: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>, &mut Vec<Probe>) -> Result<(), PlotError>,
) -> Result<Plot, PlotError> {
    draw_over(RgbImage::from_pixel(w, h, image::Rgb([255, 255, 255])), f)
}

/// Draw over `image`.
pub(crate) fn draw_over(
    mut image: RgbImage,
    f: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>, &mut Vec<Probe>) -> Result<(), PlotError>,
) -> Result<Plot, PlotError> {
    font::register()?;
    let (w, h) = image.dimensions();
    let mut probes = Vec::new();
    {
        let root = BitMapBackend::with_buffer(image.as_mut(), (w, h)).into_drawing_area();
        f(&root, &mut probes)?;
        root.present().map_err(err)?;
    }
    Ok(Plot { image, probes })
}

/// White, `title` across the top; the area below it.
fn titled<'a>(
    root: &DrawingArea<BitMapBackend<'a>, Shift>,
    title: &str,
) -> Result<DrawingArea<BitMapBackend<'a>, Shift>, PlotError> {
    root.fill(&WHITE).map_err(err)?;
    let (head, body) = root.split_vertically(40);
    head.draw(&Text::new(
        title.to_owned(),
        (20, 8),
        ("sans-serif", 24).into_font(),
    ))
    .map_err(err)?;
    Ok(body)
}

/// A range around `values` with a margin, never empty.
pub(crate) fn span(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
        (l.min(v), h.max(v))
    });
    if !lo.is_finite() {
        return -1.0..1.0;
    }
    let pad = ((hi - lo) * 0.08).max(1e-3);
    (lo - pad)..(hi + pad)
}

/// The chart's legend, boxed, at `position`.
pub(crate) fn legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    position: SeriesLabelPosition,
) -> Result<(), PlotError> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(err)
}

/// A chart with numeric axes.
pub(crate) type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// Every `stride`-th point of a series as probes.
fn probe_points<DB: DrawingBackend>(
    chart: &ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    name: &str,
    points: &[(f64, f64)],
    color: RGBColor,
    probes: &mut Vec<Probe>,
) {
    let stride = (points.len() / 8).max(1);
    for &p in points.iter().step_by(stride) {
        probes.push(Probe {
            series: name.to_owned(),
            value: p,
            pixel: chart.backend_coord(&p),
            rgb: [color.0, color.1, color.2],
        });
    }
}

/// Which of a joint state's vectors a panel shows.
type Quantity = fn(&hephaestus_motion::MotionState<3>) -> [f64; 3];

/// A drawn line: its name, its points, its colour.
type Line = (String, Vec<(f64, f64)>, RGBColor);

/// Width of the legend column beside each panel (px): legends never cover data.
pub(crate) const LEGEND_W: u32 = 215;

/// How a legend entry is drawn.
#[derive(Clone, Copy)]
pub(crate) enum Mark {
    Line(ShapeStyle),
    Dashed(ShapeStyle),
    Dot(RGBColor),
    Ring(RGBColor),
    Swatch(RGBAColor),
}

/// A legend in a column of its own, beside the chart (matplotlib's `bbox_to_anchor` outside).
pub(crate) fn side_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(String, Mark)],
) -> Result<(), PlotError> {
    let font = ("sans-serif", 14).into_font();
    for (k, (text, mark)) in entries.iter().enumerate() {
        let y = 40 + 22 * k as i32;
        let (x0, x1) = (8, 34);
        match *mark {
            Mark::Line(style) => area.draw(&PathElement::new(vec![(x0, y), (x1, y)], style)),
            Mark::Dashed(style) => area
                .draw(&PathElement::new(vec![(x0, y), (x0 + 5, y)], style))
                .and_then(|()| area.draw(&PathElement::new(vec![(x0 + 10, y), (x0 + 15, y)], style)))
                .and_then(|()| area.draw(&PathElement::new(vec![(x0 + 20, y), (x1, y)], style))),
            Mark::Dot(c) => area.draw(&Circle::new(((x0 + x1) / 2, y), 5, c.filled())),
            Mark::Ring(c) => area.draw(&Circle::new(((x0 + x1) / 2, y), 6, c.stroke_width(2))),
            Mark::Swatch(c) => area.draw(&Rectangle::new([(x0, y - 6), (x1, y + 6)], c.filled())),
        }
        .map_err(err)?;
        area.draw(&Text::new(text.clone(), (x1 + 8, y - 8), font.clone()))
            .map_err(err)?;
    }
    Ok(())
}

/// Joint positions (°), velocities (°/s), accelerations (°/s²) and, when the arm was measured,
/// the tracking error (measured − planned, °) against time, one panel each: planned setpoints
/// as solid lines in the joint's colour, measured positions as thin black dashes, the legend
/// beside each panel.
pub fn joint_trajectories(series: &JointSeries, title: &str) -> Result<Plot, PlotError> {
    if series.is_empty() {
        return Err(PlotError::Empty("the series is empty"));
    }
    let measured: Vec<(f64, [f64; 3], [f64; 3])> = series
        .t
        .iter()
        .zip(&series.measured)
        .zip(&series.planned)
        .filter_map(|((t, m), p)| m.map(|m| (*t, m.map(f64::to_degrees), p.q.map(f64::to_degrees))))
        .collect();
    let panels_n = if measured.is_empty() { 3 } else { 4 };
    draw(1200, 1050 + 330 * (panels_n - 3), |root, probes| {
        let body = titled(root, title)?;
        let panels = body.split_evenly((panels_n as usize, 1));
        let t_range = span(series.t.iter().copied());
        let quantities: [(&str, &str, Quantity); 3] = [
            ("position", "q (°)", |s| s.q),
            ("velocity", "dq/dt (°/s)", |s| s.qd),
            ("acceleration", "d²q/dt² (°/s²)", |s| s.qdd),
        ];
        let measured_style = MEASURED.stroke_width(1);
        for (k, panel) in panels.iter().enumerate() {
            let (plot_area, legend_area) = panel.split_horizontally(panel.dim_in_pixel().0 - LEGEND_W);
            // Each line: its name, its points (t, value) in degrees.
            let mut lines: Vec<Line> = Vec::new();
            let (what, unit) = if let Some(&(what, unit, get)) = quantities.get(k) {
                let values: Vec<[f64; 3]> = series
                    .planned
                    .iter()
                    .map(|s| get(s).map(f64::to_degrees))
                    .collect();
                for j in 0..3 {
                    let pts = series.t.iter().zip(&values).map(|(t, v)| (*t, v[j])).collect();
                    lines.push((format!("q{} planned", j + 1), pts, JOINT_COLORS[j]));
                }
                (what, unit)
            } else {
                for j in 0..3 {
                    let pts = measured.iter().map(|(t, m, p)| (*t, m[j] - p[j])).collect();
                    lines.push((format!("q{} error", j + 1), pts, JOINT_COLORS[j]));
                }
                ("tracking error", "measured − planned (°)")
            };
            let shown_measured = what == "position" && !measured.is_empty();
            let y = span(
                lines
                    .iter()
                    .flat_map(|l| l.1.iter().map(|p| p.1))
                    .chain(measured.iter().filter(|_| shown_measured).flat_map(|m| m.1)),
            );
            let (y_lo, y_hi) = (y.start, y.end);
            let mut chart = ChartBuilder::on(&plot_area)
                .margin(12)
                .x_label_area_size(36)
                .y_label_area_size(70)
                .caption(format!("joint {what}"), ("sans-serif", 18))
                .build_cartesian_2d(t_range.clone(), y)
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc("t (s)")
                .y_desc(unit)
                .label_style(("sans-serif", 14))
                .light_line_style(RGBColor(235, 235, 235))
                .bold_line_style(RGBColor(205, 205, 205))
                .draw()
                .map_err(err)?;
            let mut entries = Vec::new();
            // Where a move flowed through a via point: the joints' speeds there are not zero.
            let via = VIA.mix(0.8).stroke_width(1);
            for &t in &series.vias {
                let line = DashedLineSeries::new([(t, y_lo), (t, y_hi)], 3, 5, via);
                chart.draw_series(line).map_err(err)?;
            }
            for (name, pts, color) in &lines {
                chart
                    .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
                    .map_err(err)?;
                let short = name.split(' ').next().unwrap_or(name);
                probe_points(&chart, &format!("{what} {short}"), pts, *color, probes);
                entries.push((name.clone(), Mark::Line(color.stroke_width(2))));
            }
            if shown_measured {
                for j in 0..3 {
                    let m: Vec<(f64, f64)> = measured.iter().map(|(t, v, _)| (*t, v[j])).collect();
                    chart
                        .draw_series(DashedLineSeries::new(m, 4, 4, measured_style))
                        .map_err(err)?;
                }
                entries.push(("measured".to_owned(), Mark::Dashed(measured_style)));
            }
            if !series.vias.is_empty() {
                entries.push(("via point".to_owned(), Mark::Dashed(via)));
            }
            side_legend(&legend_area, &entries)?;
        }
        Ok(())
    })
}

/// Colour for a fraction 0–1 of the way along (start dark blue, through teal, end yellow: a
/// perceptually ordered ramp like matplotlib's viridis, by its three anchor colours).
fn ramp(f: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 3] = [(68.0, 1.0, 84.0), (33.0, 145.0, 140.0), (253.0, 231.0, 37.0)];
    let f = f.clamp(0.0, 1.0) * 2.0;
    let (a, b, u) = if f < 1.0 {
        (STOPS[0], STOPS[1], f)
    } else {
        (STOPS[1], STOPS[2], f - 1.0)
    };
    let mix = |x: f64, y: f64| (x + (y - x) * u).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The tool's path seen from above (x–y) and from the side (x–z), in mm: the planned path
/// coloured by time (dark at the start, yellow at the end) so its passes tell apart, the
/// measured one as thin black dashes, the legend beside the panels.
pub fn tool_path(
    planned: &[Vector3<f64>],
    measured: &[Vector3<f64>],
    title: &str,
) -> Result<Plot, PlotError> {
    if planned.is_empty() {
        return Err(PlotError::Empty("the path is empty"));
    }
    draw(1200, 620, |root, probes| {
        let body = titled(root, title)?;
        let (charts, legend_area) = body.split_horizontally(body.dim_in_pixel().0 - LEGEND_W);
        let panels = charts.split_evenly((1, 2));
        let views: [(&str, &str, usize); 2] = [("top view", "y (mm)", 1), ("side view", "z (mm)", 2)];
        for (panel, (name, y_desc, axis)) in panels.iter().zip(views) {
            // The same scale on both axes, so the path keeps its shape.
            let pts =
                |path: &[Vector3<f64>]| -> Vec<(f64, f64)> { path.iter().map(|p| (p.x, p[axis])).collect() };
            let (p, m) = (pts(planned), pts(measured));
            let (xs, ys) = (
                span(p.iter().chain(&m).map(|q| q.0)),
                span(p.iter().chain(&m).map(|q| q.1)),
            );
            let half = (xs.end - xs.start).max(ys.end - ys.start) / 2.0;
            let (cx, cy) = ((xs.start + xs.end) / 2.0, (ys.start + ys.end) / 2.0);
            let mut chart = ChartBuilder::on(panel)
                .margin(12)
                .x_label_area_size(36)
                .y_label_area_size(60)
                .caption(name, ("sans-serif", 18))
                .build_cartesian_2d((cx - half)..(cx + half), (cy - half)..(cy + half))
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc("x (mm)")
                .y_desc(y_desc)
                .label_style(("sans-serif", 14))
                .light_line_style(RGBColor(235, 235, 235))
                .bold_line_style(RGBColor(205, 205, 205))
                .draw()
                .map_err(err)?;
            // In ten bands of time: where the tool dwells its short segments share one colour.
            let band = |k: usize| ramp((k * 10 / p.len()) as f64 / 9.0);
            chart
                .draw_series(
                    p.windows(2)
                        .enumerate()
                        .map(|(k, w)| PathElement::new(vec![w[0], w[1]], band(k).stroke_width(3))),
                )
                .map_err(err)?;
            let stride = (p.len() / 8).max(1);
            for (k, &q) in p.iter().enumerate().step_by(stride) {
                let c = band(k);
                probes.push(Probe {
                    series: format!("{name} planned"),
                    value: q,
                    pixel: chart.backend_coord(&q),
                    rgb: [c.0, c.1, c.2],
                });
            }
            if !m.is_empty() {
                chart
                    .draw_series(DashedLineSeries::new(m, 4, 4, MEASURED.stroke_width(1)))
                    .map_err(err)?;
            }
        }
        let mut entries = vec![
            (
                "planned, at the start".to_owned(),
                Mark::Line(ramp(0.0).stroke_width(3)),
            ),
            (
                "planned, half way".to_owned(),
                Mark::Line(ramp(0.5).stroke_width(3)),
            ),
            (
                "planned, at the end".to_owned(),
                Mark::Line(ramp(1.0).stroke_width(3)),
            ),
        ];
        if !measured.is_empty() {
            entries.push(("measured".to_owned(), Mark::Dashed(MEASURED.stroke_width(1))));
        }
        side_legend(&legend_area, &entries)
    })
}

/// One bar per calibration view (its RMS reprojection error), used views blue and rejected
/// ones red, with the mean of the used views.
pub fn error_histogram(views: &[(String, f64, bool)]) -> Result<Plot, PlotError> {
    if views.is_empty() {
        return Err(PlotError::Empty("no views"));
    }
    const USED: RGBColor = RGBColor(60, 110, 200);
    const REJECTED: RGBColor = RGBColor(210, 60, 60);
    draw(1000, 480, |root, probes| {
        root.fill(&WHITE).map_err(err)?;
        let top = views.iter().map(|v| v.1).fold(0.0, f64::max).max(1e-6) * 1.15;
        let n = views.len();
        let mut chart = ChartBuilder::on(root)
            .margin(16)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .caption("reprojection error per view", ("sans-serif", 22))
            .build_cartesian_2d(0.0..n as f64, 0.0..top)
            .map_err(err)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_desc("view")
            .y_desc("RMS error (px)")
            .x_labels(n.min(20))
            .x_label_formatter(&|x| format!("{}", *x as usize + 1))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(err)?;
        for (used, color, label) in [(true, USED, "used"), (false, REJECTED, "rejected")] {
            let bars: Vec<(usize, f64)> = views
                .iter()
                .enumerate()
                .filter(|(_, v)| v.2 == used)
                .map(|(k, v)| (k, v.1))
                .collect();
            if bars.is_empty() {
                continue;
            }
            chart
                .draw_series(bars.iter().map(|&(k, e)| {
                    Rectangle::new([(k as f64 + 0.15, 0.0), (k as f64 + 0.85, e)], color.filled())
                }))
                .map_err(err)?
                .label(label)
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], color.filled()));
            let centres: Vec<(f64, f64)> = bars.iter().map(|&(k, e)| (k as f64 + 0.5, e * 0.5)).collect();
            probe_points(&chart, label, &centres, color, probes);
        }
        let used: Vec<f64> = views.iter().filter(|v| v.2).map(|v| v.1).collect();
        if !used.is_empty() {
            let mean = used.iter().sum::<f64>() / used.len() as f64;
            let green = RGBColor(0, 140, 0);
            chart
                .draw_series(DashedLineSeries::new(
                    [(0.0, mean), (n as f64, mean)],
                    6,
                    4,
                    green.stroke_width(2),
                ))
                .map_err(err)?
                .label(format!("mean of used views {mean:.3} px"))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], green.stroke_width(2)));
        }
        legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        Ok(())
    })
}

/// `image` with the detected corners (green +), their reprojection through the calibration
/// (red ×), each error magnified 40× (magenta line) and the board's origin circled.
pub fn reprojection(
    image: &RgbImage,
    detected: &[Vector2<f64>],
    reprojected: &[Vector2<f64>],
) -> Result<Plot, PlotError> {
    const DETECTED: RGBColor = RGBColor(0, 220, 0);
    const REPROJECTED: RGBColor = RGBColor(255, 0, 0);
    const ERROR: RGBColor = RGBColor(230, 0, 230);
    const ORIGIN: RGBColor = RGBColor(255, 170, 0);
    const ERROR_GAIN: f64 = 40.0;
    draw_over(image.clone(), |root, probes| {
        let px = |p: &Vector2<f64>| (p.x.round() as i32, p.y.round() as i32);
        for p in detected {
            let (x, y) = px(p);
            root.draw(&PathElement::new(
                vec![(x - 6, y), (x + 6, y)],
                DETECTED.stroke_width(2),
            ))
            .map_err(err)?;
            root.draw(&PathElement::new(
                vec![(x, y - 6), (x, y + 6)],
                DETECTED.stroke_width(2),
            ))
            .map_err(err)?;
        }
        for p in reprojected {
            let (x, y) = px(p);
            root.draw(&PathElement::new(
                vec![(x - 4, y - 4), (x + 4, y + 4)],
                REPROJECTED.stroke_width(1),
            ))
            .map_err(err)?;
            root.draw(&PathElement::new(
                vec![(x - 4, y + 4), (x + 4, y - 4)],
                REPROJECTED.stroke_width(1),
            ))
            .map_err(err)?;
        }
        // Sub-pixel errors are invisible at scale: each is drawn as a line from the detected
        // corner, ERROR_GAIN times as long.
        for (d, r) in detected.iter().zip(reprojected) {
            let tip = d + (r - d) * ERROR_GAIN;
            root.draw(&PathElement::new(vec![px(d), px(&tip)], ERROR.stroke_width(2)))
                .map_err(err)?;
        }
        if let Some(o) = detected.first() {
            root.draw(&Circle::new(px(o), 10, ORIGIN.stroke_width(2)))
                .map_err(err)?;
        }
        let legend = ("sans-serif", 18).into_font();
        root.draw(&Rectangle::new([(8, 8), (390, 112)], WHITE.mix(0.85).filled()))
            .map_err(err)?;
        let lines = [
            ("+ detected corner".to_owned(), DETECTED),
            ("× reprojected through the fit".to_owned(), REPROJECTED),
            (format!("— the error, ×{ERROR_GAIN:.0}"), ERROR),
            ("○ the board's corner (0, 0)".to_owned(), ORIGIN),
        ];
        for (k, (text, color)) in lines.iter().enumerate() {
            let shade = RGBColor(color.0 / 4 * 3, color.1 / 4 * 3, color.2 / 4 * 3);
            root.draw(&Text::new(
                text.clone(),
                (16, 14 + 24 * k as i32),
                legend.color(&shade),
            ))
            .map_err(err)?;
        }
        // Probe each mark on an arm of its own (the two marks share their centre).
        for (name, pts, c, (dx, dy)) in [
            ("detected", detected, DETECTED, (5, 0)),
            ("reprojected", reprojected, REPROJECTED, (3, 3)),
        ] {
            for p in pts.iter().step_by((pts.len() / 6).max(1)) {
                let (x, y) = px(p);
                probes.push(Probe {
                    series: name.into(),
                    value: (p.x, p.y),
                    pixel: (x + dx, y + dy),
                    rgb: [c.0, c.1, c.2],
                });
            }
        }
        Ok(())
    })
}
