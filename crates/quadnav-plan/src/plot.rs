//! Plots of planned paths in the world, like the paper's Fig. 3: for each planner a row with the
//! top (x–y) and side (x–z) views, static obstacles' boxes filled, moving obstacles' swept regions
//! lighter and hatched, the raw path thin and the delivered (smoothed) path thick.
//!
//! Text uses DejaVu Sans from the repository's `assets/fonts`, compiled in and registered once
//! with plotters ([`register_font`]), so plots need no system font. Every quadnav plot calls it.

use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{register_font as register_font_bytes, FontStyle};
use quadnav_core::{Aabb, Path, World};

use crate::error::PlanError;

/// DejaVu Sans (Bitstream Vera licence, `assets/fonts/DejaVu-LICENSE.txt`).
const FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
/// Image width, px.
const WIDTH: u32 = 1800;
/// Height of one planner's row, px.
const ROW_HEIGHT: u32 = 330;
/// Spacing of the hatch lines over swept regions, m.
const HATCH_SPACING: f64 = 0.15;
/// Most hatch lines over one swept region.
const MAX_HATCH_LINES: usize = 400;
/// Font size of captions and axis labels, px.
const FONT_SIZE: u32 = 18;
/// Line widths of the raw and smoothed paths, px.
const RAW_WIDTH: u32 = 1;
const SMOOTH_WIDTH: u32 = 3;

const STATIC_FILL: RGBAColor = RGBAColor(110, 110, 110, 0.85);
const SWEPT_FILL: RGBAColor = RGBAColor(255, 165, 0, 0.2);
const SWEPT_HATCH: RGBAColor = RGBAColor(220, 120, 0, 0.7);
const RAW_COLOR: RGBColor = RGBColor(40, 90, 220);
const SMOOTH_COLOR: RGBColor = RGBColor(220, 30, 30);

/// Registers the compiled-in font as plotters' "sans-serif" (once per process); true on success.
pub fn register_font() -> bool {
    static FONT_OK: OnceLock<bool> = OnceLock::new();
    *FONT_OK.get_or_init(|| register_font_bytes("sans-serif", FontStyle::Normal, FONT).is_ok())
}

fn plot_err(file: &std::path::Path) -> impl Fn(String) -> PlanError + '_ {
    move |problem| PlanError::Plot {
        file: file.display().to_string(),
        problem,
    }
}

/// One view: the two world axes drawn (0 = x, 1 = y, 2 = z) and the axis looked along.
#[derive(Clone, Copy)]
struct View {
    h: usize,
    v: usize,
    depth: usize,
    name: &'static str,
}

const TOP: View = View {
    h: 0,
    v: 1,
    depth: 2,
    name: "top (x-y)",
};
const SIDE: View = View {
    h: 0,
    v: 2,
    depth: 1,
    name: "side (x-z)",
};

/// Draws `entries` (label, raw path, smoothed path), one row each, into the PNG `out`. The view
/// spans the union of `bounds` (the planning bounds) and the world's flight bounds; obstacles
/// wholly outside the planning bounds along a view's depth axis (e.g. walls in the side view) are
/// left out of that view.
pub fn draw_paths(
    world: &World,
    bounds: &Aabb,
    entries: &[(&str, &Path, &Path)],
    out: &std::path::Path,
) -> Result<(), PlanError> {
    let err = plot_err(out);
    let rows = entries.len().max(1) as u32;
    let root = BitMapBackend::new(out, (WIDTH, ROW_HEIGHT * rows)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let text = register_font();
    let extent = world.bounds().union(bounds);
    let cells = root.split_evenly((rows as usize, 2));
    for (r, (label, raw, smooth)) in entries.iter().enumerate() {
        for (c, view) in [TOP, SIDE].into_iter().enumerate() {
            draw_view(
                &cells[2 * r + c],
                world,
                bounds,
                &extent,
                view,
                label,
                raw,
                smooth,
                text && r == 0 && c == 0,
                text,
            )
            .map_err(&err)?;
        }
    }
    root.present().map_err(|e| err(e.to_string()))?;
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn draw_view(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    world: &World,
    bounds: &Aabb,
    extent: &Aabb,
    view: View,
    label: &str,
    raw: &Path,
    smooth: &Path,
    legend: bool,
    text: bool,
) -> Result<(), String> {
    let (h, v) = (view.h, view.v);
    let mut builder = ChartBuilder::on(area);
    builder.margin(10);
    if text {
        builder
            .caption(format!("{label}: {}", view.name), ("sans-serif", FONT_SIZE))
            .x_label_area_size(30)
            .y_label_area_size(40);
    }
    let mut chart = builder
        .build_cartesian_2d(extent.min[h]..extent.max[h], extent.min[v]..extent.max[v])
        .map_err(|e| e.to_string())?;
    if text {
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(["x", "y", "z"][h].to_string() + " (m)")
            .y_desc(["x", "y", "z"][v].to_string() + " (m)")
            .label_style(("sans-serif", FONT_SIZE - 4))
            .draw()
            .map_err(|e| e.to_string())?;
    }
    // Planning bounds outline.
    let corners = |b: &Aabb| [(b.min[h], b.min[v]), (b.max[h], b.max[v])];
    chart
        .draw_series(std::iter::once(Rectangle::new(
            corners(bounds),
            BLACK.mix(0.4),
        )))
        .map_err(|e| e.to_string())?;
    let d = view.depth;
    let visible = |b: &Aabb| b.max[d] > bounds.min[d] && b.min[d] < bounds.max[d];
    let statics: Vec<Aabb> = world
        .static_aabbs(0.0)
        .into_iter()
        .map(|(_, b)| b)
        .filter(visible)
        .collect();
    chart
        .draw_series(
            statics
                .iter()
                .map(|b| Rectangle::new(corners(b), STATIC_FILL.filled())),
        )
        .map_err(|e| e.to_string())?;
    for &i in world.moving_indices() {
        let b = world.obstacle_swept_aabb(i);
        if !visible(&b) {
            continue;
        }
        chart
            .draw_series(std::iter::once(Rectangle::new(
                corners(&b),
                SWEPT_FILL.filled(),
            )))
            .map_err(|e| e.to_string())?;
        // Hatch only what is in view, with at most ~MAX_HATCH_LINES lines.
        let x0 = b.min[h].max(extent.min[h]);
        let x1 = b.max[h].min(extent.max[h]);
        let y0 = b.min[v].max(extent.min[v]);
        let y1 = b.max[v].min(extent.max[v]);
        let spacing = HATCH_SPACING.max(((x1 - x0) + (y1 - y0)) / MAX_HATCH_LINES as f64);
        chart
            .draw_series(hatch(x0, x1, y0, y1, spacing))
            .map_err(|e| e.to_string())?;
    }
    let xy = |p: &Path| p.points.iter().map(|q| (q[h], q[v])).collect::<Vec<_>>();
    let raw_series = chart
        .draw_series(LineSeries::new(xy(raw), RAW_COLOR.stroke_width(RAW_WIDTH)))
        .map_err(|e| e.to_string())?;
    if legend {
        raw_series
            .label("raw")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RAW_COLOR));
    }
    chart
        .draw_series(
            xy(raw)
                .into_iter()
                .map(|p| Circle::new(p, 2, RAW_COLOR.filled())),
        )
        .map_err(|e| e.to_string())?;
    let smooth_series = chart
        .draw_series(LineSeries::new(
            xy(smooth),
            SMOOTH_COLOR.stroke_width(SMOOTH_WIDTH),
        ))
        .map_err(|e| e.to_string())?;
    if legend {
        smooth_series
            .label("smoothed (delivered)")
            .legend(|(x, y)| {
                PathElement::new(
                    [(x, y), (x + 20, y)],
                    SMOOTH_COLOR.stroke_width(SMOOTH_WIDTH),
                )
            });
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", FONT_SIZE - 4))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// 45° hatch lines `spacing` apart clipped to the rectangle [x0, x1] × [y0, y1] (data units);
/// at most [`MAX_HATCH_LINES`] + 1 lines whatever the numbers.
fn hatch(x0: f64, x1: f64, y0: f64, y1: f64, spacing: f64) -> Vec<PathElement<(f64, f64)>> {
    let mut out = Vec::new();
    if !(x0 < x1 && y0 < y1 && spacing > 0.0) {
        return out;
    }
    // Lines y = x − c for c from x0 − y1 to x1 − y0, counted by an integer, never by a float.
    let span = (x1 - y0) - (x0 - y1);
    let n = ((span / spacing).floor().min(MAX_HATCH_LINES as f64)).max(0.0) as usize;
    for k in 0..=n {
        let c = x0 - y1 + k as f64 * spacing;
        let lo = x0.max(y0 + c);
        let hi = x1.min(y1 + c);
        if lo < hi {
            out.push(PathElement::new([(lo, lo - c), (hi, hi - c)], SWEPT_HATCH));
        }
    }
    out
}
