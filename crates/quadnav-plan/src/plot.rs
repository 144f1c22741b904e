//! Plots of planned paths in the world, like the paper's Fig. 3: for each planner a row with the
//! top (x–y) and side (x–z) views under a key, static obstacles' boxes filled (outlined when the
//! path passes beside them), moving obstacles' swept regions lighter and hatched, the raw path
//! thin, the shortcut path and the delivered (smoothed) path thick.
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
const ROW_HEIGHT: u32 = 360;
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

/// Height of the key band at the top of the image, px.
const KEY_HEIGHT: u32 = 64;
/// Outline of obstacles the delivered path passes beside (side view) or above/below (top view):
/// not filled, so that many of them overlapping never look like one in the path's way.
const BESIDE_LINE: RGBAColor = RGBAColor(110, 110, 110, 0.55);
const SHORTCUT_COLOR: RGBColor = RGBColor(150, 60, 170);
const SHORTCUT_WIDTH: u32 = 2;

/// One planner's row of [`draw_paths`]: its label and its three paths.
#[derive(Clone, Copy)]
pub struct PlotEntry<'a> {
    /// Row label (the planner's name).
    pub label: &'a str,
    /// The planner's raw path.
    pub raw: &'a Path,
    /// The raw path after shortcutting.
    pub shortcut: &'a Path,
    /// The smoothed (delivered) path.
    pub smoothed: &'a Path,
}

/// Draws `entries`, one row each (top and side view), under a key band, into the PNG `out`.
/// The view spans the union of `bounds` (the planning bounds) and the world's flight bounds;
/// obstacles wholly outside the planning bounds along a view's depth axis (e.g. walls in the
/// side view) are left out of that view. An obstacle is drawn solid where the delivered path
/// passes at its depth (its height in the top view, its y in the side view) and outlined where the
/// path goes beside, above or below it — so a gap in a wall does not look like a wall in the
/// side view.
pub fn draw_paths(
    world: &World,
    bounds: &Aabb,
    entries: &[PlotEntry<'_>],
    out: &std::path::Path,
) -> Result<(), PlanError> {
    let err = plot_err(out);
    let rows = entries.len().max(1) as u32;
    let root = BitMapBackend::new(out, (WIDTH, KEY_HEIGHT + ROW_HEIGHT * rows)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let text = register_font();
    let (key, body) = root.split_vertically(KEY_HEIGHT);
    if text {
        draw_key(&key).map_err(&err)?;
    }
    let extent = world.bounds().union(bounds);
    let cells = body.split_evenly((rows as usize, 2));
    for (r, entry) in entries.iter().enumerate() {
        for (c, view) in [TOP, SIDE].into_iter().enumerate() {
            draw_view(&cells[2 * r + c], world, bounds, &extent, view, entry, text)
                .map_err(&err)?;
        }
    }
    root.present().map_err(|e| err(e.to_string()))?;
    Ok(())
}

/// A swatch of the key.
enum Swatch {
    Line(RGBColor, u32, bool),
    Fill(RGBAColor, bool),
    Outline(RGBAColor),
}

/// The key: what each line and fill means, in two rows of swatches laid out left to right.
fn draw_key(area: &DrawingArea<BitMapBackend<'_>, Shift>) -> Result<(), String> {
    let font: TextStyle = ("sans-serif", FONT_SIZE - 2).into();
    let e = |e: DrawingAreaErrorKind<_>| e.to_string();
    let rows: [&[(Swatch, &str)]; 2] = [
        &[
            (
                Swatch::Line(RAW_COLOR, RAW_WIDTH, true),
                "raw planner path (dots: its waypoints)",
            ),
            (
                Swatch::Line(SHORTCUT_COLOR, SHORTCUT_WIDTH, false),
                "after shortcutting",
            ),
            (
                Swatch::Line(SMOOTH_COLOR, SMOOTH_WIDTH, false),
                "smoothed: the delivered reference",
            ),
            (
                Swatch::Fill(SWEPT_FILL, true),
                "moving obstacle: the region it sweeps",
            ),
        ],
        &[
            (
                Swatch::Fill(STATIC_FILL, false),
                "static obstacle in the path's plane (top view: at the path's height; side view: at its y)",
            ),
            (
                Swatch::Outline(BESIDE_LINE),
                "static obstacle the path passes above or below (top) or beside (side)",
            ),
        ],
    ];
    for (r, items) in rows.iter().enumerate() {
        let y = 16 + 30 * r as i32;
        let mut x = 20;
        for (swatch, label) in items.iter() {
            match swatch {
                Swatch::Line(c, w, dots) => {
                    area.draw(&PathElement::new([(x, y), (x + 28, y)], c.stroke_width(*w)))
                        .map_err(e)?;
                    if *dots {
                        area.draw(&Circle::new((x + 14, y), 2, c.filled()))
                            .map_err(e)?;
                    }
                }
                Swatch::Outline(c) => {
                    area.draw(&Rectangle::new([(x, y - 7), (x + 28, y + 7)], *c))
                        .map_err(e)?;
                }
                Swatch::Fill(c, hatched) => {
                    area.draw(&Rectangle::new([(x, y - 7), (x + 28, y + 7)], c.filled()))
                        .map_err(e)?;
                    if *hatched {
                        for l in hatch(0.0, 28.0, 0.0, 14.0, 5.0) {
                            let px = l.map(|(hx, hy)| (x + hx as i32, y + 7 - hy as i32));
                            area.draw(&PathElement::new(px, SWEPT_HATCH)).map_err(e)?;
                        }
                    }
                }
            }
            area.draw(&Text::new(label.to_string(), (x + 36, y - 8), font.clone()))
                .map_err(e)?;
            let (w, _) = area.estimate_text_size(label, &font).map_err(e)?;
            x += 36 + w as i32 + 36;
        }
    }
    Ok(())
}

/// True when `path` passes at `b`'s depth: some sample whose horizontal coordinate lies within
/// `b`'s extent has its depth coordinate within it too.
fn at_path_depth(path: &Path, b: &Aabb, h: usize, depth: usize) -> bool {
    path.points.iter().any(|p| {
        p[h] >= b.min[h] && p[h] <= b.max[h] && p[depth] >= b.min[depth] && p[depth] <= b.max[depth]
    })
}

fn draw_view(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    world: &World,
    bounds: &Aabb,
    extent: &Aabb,
    view: View,
    entry: &PlotEntry<'_>,
    text: bool,
) -> Result<(), String> {
    let (h, v) = (view.h, view.v);
    let mut builder = ChartBuilder::on(area);
    builder.margin(10);
    if text {
        builder
            .caption(
                format!("{}: {}", entry.label, view.name),
                ("sans-serif", FONT_SIZE),
            )
            .x_label_area_size(48)
            .y_label_area_size(56);
    }
    let mut chart = builder
        .build_cartesian_2d(extent.min[h]..extent.max[h], extent.min[v]..extent.max[v])
        .map_err(|e| e.to_string())?;
    if text {
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(["x", "y", "z"][h].to_string() + " [m]")
            .y_desc(["x", "y", "z"][v].to_string() + " [m]")
            .label_style(("sans-serif", FONT_SIZE - 4))
            .axis_desc_style(("sans-serif", FONT_SIZE - 2))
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
        .draw_series(statics.iter().map(|b| {
            if at_path_depth(entry.smoothed, b, h, d) {
                Rectangle::new(corners(b), STATIC_FILL.filled())
            } else {
                Rectangle::new(corners(b), BESIDE_LINE.stroke_width(1))
            }
        }))
        .map_err(|e| e.to_string())?;
    for &i in world.tracked_indices() {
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
            .draw_series(
                hatch(x0, x1, y0, y1, spacing)
                    .into_iter()
                    .map(|l| PathElement::new(l, SWEPT_HATCH)),
            )
            .map_err(|e| e.to_string())?;
    }
    let xy = |p: &Path| p.points.iter().map(|q| (q[h], q[v])).collect::<Vec<_>>();
    chart
        .draw_series(LineSeries::new(
            xy(entry.raw),
            RAW_COLOR.stroke_width(RAW_WIDTH),
        ))
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(
            xy(entry.raw)
                .into_iter()
                .map(|p| Circle::new(p, 2, RAW_COLOR.filled())),
        )
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(LineSeries::new(
            xy(entry.shortcut),
            SHORTCUT_COLOR.stroke_width(SHORTCUT_WIDTH),
        ))
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(LineSeries::new(
            xy(entry.smoothed),
            SMOOTH_COLOR.stroke_width(SMOOTH_WIDTH),
        ))
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// 45° hatch lines `spacing` apart clipped to the rectangle [x0, x1] × [y0, y1] (data units);
/// at most [`MAX_HATCH_LINES`] + 1 lines whatever the numbers.
fn hatch(x0: f64, x1: f64, y0: f64, y1: f64, spacing: f64) -> Vec<[(f64, f64); 2]> {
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
            out.push([(lo, lo - c), (hi, hi - c)]);
        }
    }
    out
}
