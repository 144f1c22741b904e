//! PNG plots of a run: per-axis tracking (the paper's Fig. 6) and the XY view of reference vs
//! flown path for one or several controllers (Fig. 7), and sweep summaries. Text uses the font
//! compiled into `quadnav-plan`'s plots, so plots need no system font.

use std::path::Path;

use plotters::prelude::*;

use quadnav_core::{Aabb, World};

use crate::metrics::Sample;

/// Plot failure (drawing backend or font), as text.
pub type PlotResult = Result<(), String>;

/// Registers the compiled-in plot font (see [`quadnav_plan::plot::register_font`]).
pub fn register_font() {
    // Without a font the plots are still drawn, without text; registration of the compiled-in
    // font does not fail in practice.
    let _ = quadnav_plan::plot::register_font();
}

fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// Colour of the minor grid lines.
const LIGHT_GRID: RGBColor = RGBColor(238, 238, 238);

/// Palette for several controllers, colour-blind friendly (Okabe–Ito).
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
];

fn range(values: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let span = (hi - lo).max(1e-3);
    (lo - pad * span, hi + pad * span)
}

/// Height of a key band above a plot, px.
const KEY_HEIGHT: u32 = 36;

/// A key band: a line swatch and its label per entry, left to right.
fn key_band(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    entries: &[(&str, RGBColor)],
) -> PlotResult {
    let font = ("sans-serif", 16).into_font();
    let mut x = 70;
    let y = (KEY_HEIGHT / 2) as i32;
    for (label, color) in entries {
        area.draw(&PathElement::new(
            [(x, y), (x + 30, y)],
            color.stroke_width(3),
        ))
        .map_err(err)?;
        area.draw(&Text::new(label.to_string(), (x + 38, y - 9), font.clone()))
            .map_err(err)?;
        let (w, _) = area
            .estimate_text_size(label, &font.clone().into())
            .map_err(err)?;
        x += 38 + w as i32 + 40;
    }
    Ok(())
}

/// Per-axis tracking: x, y, z of reference and flown path against time, plus the error norm,
/// under one key (the curves keep the whole plot area).
pub fn tracking(samples: &[Sample], title: &str, out: &Path) -> PlotResult {
    register_font();
    let root = BitMapBackend::new(out, (1200, 1000 + KEY_HEIGHT)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, ("sans-serif", 24)).map_err(err)?;
    let (key, root) = root.split_vertically(KEY_HEIGHT);
    key_band(
        &key,
        &[
            ("reference", BLACK),
            ("flown", PALETTE[0]),
            ("|error| = |reference − flown|", PALETTE[1]),
        ],
    )?;
    let areas = root.split_evenly((4, 1));
    let t_max = samples.last().map_or(1.0, |s| s.t).max(1e-3);
    for (axis, area) in areas.iter().enumerate() {
        if axis < 3 {
            let name = ["x", "y", "z"][axis];
            let (lo, hi) = range(
                samples.iter().flat_map(|s| [s.ref_pos[axis], s.pos[axis]]),
                0.1,
            );
            let mut chart = ChartBuilder::on(area)
                .margin(8)
                .x_label_area_size(30)
                .y_label_area_size(60)
                .build_cartesian_2d(0.0..t_max, lo..hi)
                .map_err(err)?;
            chart
                .configure_mesh()
                .light_line_style(LIGHT_GRID)
                .x_desc("t [s]")
                .y_desc(format!("{name} [m]"))
                .draw()
                .map_err(err)?;
            chart
                .draw_series(LineSeries::new(
                    samples.iter().map(|s| (s.t, s.ref_pos[axis])),
                    BLACK.stroke_width(2),
                ))
                .map_err(err)?;
            chart
                .draw_series(LineSeries::new(
                    samples.iter().map(|s| (s.t, s.pos[axis])),
                    PALETTE[0].stroke_width(2),
                ))
                .map_err(err)?;
        } else {
            let e: Vec<(f64, f64)> = samples
                .iter()
                .map(|s| {
                    let d = [0, 1, 2].map(|i| s.ref_pos[i] - s.pos[i]);
                    (s.t, (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt())
                })
                .collect();
            let (_, hi) = range(e.iter().map(|p| p.1).chain([0.0]), 0.1);
            let mut chart = ChartBuilder::on(area)
                .margin(8)
                .x_label_area_size(30)
                .y_label_area_size(60)
                .build_cartesian_2d(0.0..t_max, 0.0..hi)
                .map_err(err)?;
            chart
                .configure_mesh()
                .light_line_style(LIGHT_GRID)
                .x_desc("t [s]")
                .y_desc("|error| [m]")
                .draw()
                .map_err(err)?;
            chart
                .draw_series(LineSeries::new(e, PALETTE[1].stroke_width(2)))
                .map_err(err)?;
        }
    }
    root.present().map_err(err)
}

/// The axis label of scenario key `key`: the key and its unit from the scenario format's
/// tables ([`crate::scenario::unit_of`]), "[–]" for a number without unit.
pub fn key_label(key: &str) -> String {
    match crate::scenario::unit_of(key) {
        Some(u) => format!("{key} [{u}]"),
        None => key.to_string(),
    }
}

/// XY view: the reference and each controller's flown path (the paper's Fig. 7). Only the
/// measured window of each run is drawn. With a world, its obstacles are drawn underneath (static
/// boxes grey, moving obstacles' swept regions orange) and the view spans the planning bounds.
pub fn xy(
    runs: &[(&str, &[Sample])],
    world: Option<(&World, Aabb)>,
    title: &str,
    out: &Path,
) -> PlotResult {
    register_font();
    let measured = |s: &&Sample| s.measured;
    let all = || runs.iter().flat_map(|(_, s)| s.iter().filter(measured));
    let (mut x0, mut x1) = range(
        all().map(|s| s.pos[0]).chain(all().map(|s| s.ref_pos[0])),
        0.08,
    );
    let (mut y0, mut y1) = range(
        all().map(|s| s.pos[1]).chain(all().map(|s| s.ref_pos[1])),
        0.08,
    );
    if let Some((_, b)) = world {
        (x0, x1, y0, y1) = (
            x0.min(b.min[0]),
            x1.max(b.max[0]),
            y0.min(b.min[1]),
            y1.max(b.max[1]),
        );
    } else {
        // Square-ish view around the data.
        let span = (x1 - x0).max(y1 - y0);
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        (x0, x1, y0, y1) = (
            cx - span / 2.0,
            cx + span / 2.0,
            cy - span / 2.0,
            cy + span / 2.0,
        );
    }
    // Equal scale on both axes: the plot area's aspect follows the data's.
    let width = 1400u32;
    let plot_h = ((f64::from(width) - 100.0) * (y1 - y0) / (x1 - x0)).clamp(250.0, 1100.0);
    let root = BitMapBackend::new(out, (width, plot_h as u32 + 110)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 24))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .light_line_style(LIGHT_GRID)
        .x_desc("x [m]")
        .y_desc("y [m]")
        .draw()
        .map_err(err)?;
    if let Some((w, _)) = world {
        let rect = |b: Aabb, c: RGBAColor| {
            Rectangle::new([(b.min[0], b.min[1]), (b.max[0], b.max[1])], c.filled())
        };
        for i in 0..w.obstacles().len() {
            let moving = !w.obstacles()[i].motion.is_fixed();
            let (b, c) = if moving {
                (w.obstacle_swept_aabb(i), RGBAColor(255, 165, 0, 0.25))
            } else {
                (w.obstacle_aabb(i, 0.0), RGBAColor(110, 110, 110, 0.8))
            };
            chart
                .draw_series(std::iter::once(rect(b, c)))
                .map_err(err)?;
        }
    }
    if let Some((_, s)) = runs.first() {
        chart
            .draw_series(LineSeries::new(
                s.iter()
                    .filter(measured)
                    .map(|s| (s.ref_pos[0], s.ref_pos[1])),
                BLACK.stroke_width(3),
            ))
            .map_err(err)?
            .label("reference")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(3)));
    }
    for (i, (name, s)) in runs.iter().enumerate() {
        let c = PALETTE[i % PALETTE.len()];
        chart
            .draw_series(LineSeries::new(
                s.iter().filter(measured).map(|s| (s.pos[0], s.pos[1])),
                c.stroke_width(2),
            ))
            .map_err(err)?
            .label(*name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 16))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)
}

/// Success rate (with its 95% interval) and median RMSE against the first varied parameter.
pub fn sweep(summaries: &[crate::sweep::SweepSummary], key: &str, out: &Path) -> PlotResult {
    register_font();
    let pts: Vec<&crate::sweep::SweepSummary> =
        summaries.iter().filter(|s| s.x.is_some()).collect();
    if pts.is_empty() {
        return Ok(());
    }
    let xs = || pts.iter().filter_map(|s| s.x);
    let (x0, x1) = range(xs(), 0.08);
    let root = BitMapBackend::new(out, (1000, 800)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let root = root
        .titled(&format!("sweep over {key}"), ("sans-serif", 24))
        .map_err(err)?;
    let (top, bottom) = root.split_vertically(380);
    let mut c = ChartBuilder::on(&top)
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, 0.0..1.05)
        .map_err(err)?;
    c.configure_mesh()
        .light_line_style(LIGHT_GRID)
        .x_desc(key_label(key))
        .y_desc("share of episodes")
        .draw()
        .map_err(err)?;
    c.draw_series(pts.iter().filter_map(|s| {
        let x = s.x?;
        Some(PathElement::new(
            vec![(x, s.success_ci95[0]), (x, s.success_ci95[1])],
            PALETTE[0].stroke_width(2),
        ))
    }))
    .map_err(err)?
    .label("success (bar: 95 % Wilson interval)")
    .legend(|(x, y)| {
        PathElement::new(
            vec![(x + 10, y - 6), (x + 10, y + 6)],
            PALETTE[0].stroke_width(2),
        )
    });
    c.draw_series(LineSeries::new(
        pts.iter().filter_map(|s| Some((s.x?, s.success_rate))),
        PALETTE[0].stroke_width(2),
    ))
    .map_err(err)?;
    c.draw_series(
        pts.iter()
            .filter_map(|s| Some(Circle::new((s.x?, s.success_rate), 5, PALETTE[0].filled()))),
    )
    .map_err(err)?;
    let collided =
        |s: &crate::sweep::SweepSummary| s.collision_episodes as f64 / s.episodes.max(1) as f64;
    c.draw_series(LineSeries::new(
        pts.iter().filter_map(|s| Some((s.x?, collided(s)))),
        PALETTE[3].stroke_width(2),
    ))
    .map_err(err)?
    .label("share of episodes with a collision")
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], PALETTE[3].stroke_width(2)));
    c.configure_series_labels()
        .position(SeriesLabelPosition::MiddleRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(err)?;
    let (_, r1) = range(
        pts.iter()
            .flat_map(|s| [s.rmse_median_m, s.rmse_p95_m, s.estimation_rmse_median_m])
            .filter(|v| v.is_finite())
            .chain([0.0]),
        0.1,
    );
    let mut c = ChartBuilder::on(&bottom)
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, 0.0..r1)
        .map_err(err)?;
    c.configure_mesh()
        .light_line_style(LIGHT_GRID)
        .x_desc(key_label(key))
        .y_desc("error [m]")
        .draw()
        .map_err(err)?;
    c.draw_series(LineSeries::new(
        pts.iter().filter_map(|s| Some((s.x?, s.rmse_median_m))),
        PALETTE[1].stroke_width(2),
    ))
    .map_err(err)?
    .label("tracking RMSE, median")
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], PALETTE[1].stroke_width(2)));
    c.draw_series(LineSeries::new(
        pts.iter().filter_map(|s| Some((s.x?, s.rmse_p95_m))),
        PALETTE[2].stroke_width(2),
    ))
    .map_err(err)?
    .label("tracking RMSE, p95")
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], PALETTE[2].stroke_width(2)));
    if pts.iter().any(|s| s.estimation_rmse_median_m.is_finite()) {
        c.draw_series(LineSeries::new(
            pts.iter().filter_map(|s| {
                let e = s.estimation_rmse_median_m;
                e.is_finite().then_some((s.x?, e))
            }),
            PALETTE[4].stroke_width(2),
        ))
        .map_err(err)?
        .label("state-estimate error, median of RMS")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], PALETTE[4].stroke_width(2)));
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(err)?;
    root.present().map_err(err)
}

/// `clearance.png`: the signed clearance to the nearest obstacle over time (drone shape vs exact
/// obstacle shapes, at each control step) with the MPC's margin, its personal space around
/// people when it keeps one (`personal_space` > 0, m beyond the margin), the berth of fixed
/// obstacles when it is wider (`static_margin` > 0) and the contact line;
/// nothing written when the world has nothing to clear.
pub fn clearance(
    samples: &[Sample],
    margin: f64,
    personal_space: f64,
    static_margin: f64,
    title: &str,
    out: &Path,
) -> PlotResult {
    register_font();
    let pts: Vec<(f64, f64)> = samples
        .iter()
        .filter(|s| s.clearance.is_finite())
        .map(|s| (s.t, s.clearance))
        .collect();
    if pts.is_empty() {
        return Ok(());
    }
    let t_max = samples.last().map_or(1.0, |s| s.t).max(1e-3);
    let lowest = pts.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    // Show the approach in detail: cap the axis at 1 m (or 4 margins) above the floor line.
    let top = pts
        .iter()
        .map(|p| p.1)
        .fold(0.0, f64::max)
        .min((4.0 * (margin + personal_space)).max(1.0));
    let bottom = lowest.min(0.0) - 0.05 * (top - lowest.min(0.0)).max(0.01);
    let root = BitMapBackend::new(out, (1200, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(err)?;
    let mut chart = ChartBuilder::on(&root)
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..t_max, bottom..top * 1.4)
        .map_err(err)?;
    chart
        .configure_mesh()
        .light_line_style(LIGHT_GRID)
        .x_desc("t [s]")
        .y_desc("clearance to the nearest obstacle [m]")
        .draw()
        .map_err(err)?;
    chart
        .draw_series(LineSeries::new(
            pts.iter().map(|&(t, c)| (t, c.min(top * 1.05))),
            PALETTE[0].stroke_width(2),
        ))
        .map_err(err)?
        .label(format!("clearance (min {lowest:.3} m)"))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], PALETTE[0].stroke_width(2)));
    // Level lines: the margin, and the room kept from people and the berth of fixed obstacles
    // when the MPC keeps them (dash and gap lengths tell them apart in grey print).
    let mut levels = vec![(
        margin,
        8,
        6,
        PALETTE[1],
        format!("MPC margin (controller.mpc.obstacle_margin = {margin} m)"),
    )];
    if personal_space > 0.0 {
        let room = margin + personal_space;
        levels.push((
            room,
            3,
            5,
            PALETTE[2],
            format!("room kept from people when it can (margin + controller.mpc.personal_space = {room:.2} m)"),
        ));
    }
    if static_margin > 0.0 {
        let berth = margin + static_margin;
        levels.push((
            berth,
            14,
            4,
            PALETTE[3],
            format!(
                "kept from fixed obstacles (margin + controller.mpc.static_margin = {berth:.2} m)"
            ),
        ));
    }
    for (y, dash, gap, colour, label) in levels {
        chart
            .draw_series(DashedLineSeries::new(
                [(0.0, y), (t_max, y)],
                dash,
                gap,
                colour.stroke_width(2),
            ))
            .map_err(err)?
            .label(label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
    }
    chart
        .draw_series(LineSeries::new(
            [(0.0, 0.0), (t_max, 0.0)],
            RED.stroke_width(2),
        ))
        .map_err(err)?
        .label("contact (0 m)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(err)?;
    root.present().map_err(err)
}
