//! `draw_paths` writes a PNG of several planners' raw, shortcut and smoothed paths, for the
//! corridor and the partition corridor (left in the temp dir for a look), and the paths are
//! drawn where they run. The PNG is decoded; in each view of each planner's row the plotting
//! area is found from the axes (plotters draws the y axis in the column left of the plotting
//! area over its full height, the x axis in the row below it over its full width) and each path
//! is mapped through them as plotters maps data to pixels. Then, for each path:
//!
//! - every pixel along it shows its colour, or the colour of a path drawn over it (raw, then
//!   shortcut, then smoothed), within 2 px;
//! - every pixel of its colour lies along it (within its half width, the miter cap of a thick
//!   line's joins and the raw waypoints' dots);
//!
//! and a render of the same world without paths has none of the paths' colours.
mod common;

use quadnav_core::{Aabb, Path, World};
use quadnav_plan::plot::{draw_paths, PlotEntry};
use quadnav_plan::{plan_reference, Algorithm, PlannerConfig};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Colours of `quadnav_plan::plot`: raw, shortcut and smoothed path, in drawing order.
const RAW: [u8; 3] = [40, 90, 220];
const SHORTCUT: [u8; 3] = [150, 60, 170];
const SMOOTH: [u8; 3] = [220, 30, 30];
/// Image width, one planner's row and the key band above the rows, px (`plot`'s layout).
const WIDTH: usize = 1800;
const ROW_HEIGHT: usize = 360;
const KEY_HEIGHT: usize = 64;
/// How far (px) a path's pixels may lie from the polyline through its mapped points: raw (1 px
/// line, dots of radius 2), shortcut (2 px) and smoothed (3 px; plotters caps a thick line's
/// miter joins at 4 × its half width), each plus 1 px of rounding.
const REACH: [f64; 3] = [3.0, 5.0, 7.0];
/// Radius (px) around each pixel along a path within which its colour must show.
const SHOWS_WITHIN: i64 = 2;
/// Black, the axes' colour.
const AXIS: [u8; 3] = [0, 0, 0];

/// True when a pixel of colour `c` was drawn by path `i` (0 raw, 1 shortcut, 2 smoothed). The
/// thick lines are filled polygons in their exact colour. The raw line is antialiased: its
/// pixels are its blue blended with what lies beneath, and bluer than red by 60 and than green
/// by 40 (a third of the way to the raw colour over white or grey, half over the orange of swept
/// regions) where nothing else in the plot is (greys, orange, the red and the purple).
fn drawn_by(i: usize, c: [u8; 3]) -> bool {
    let [r, g, b] = c.map(i32::from);
    match i {
        0 => c == RAW || (b - r >= 60 && b - g >= 40),
        1 => c == SHORTCUT,
        _ => c == SMOOTH,
    }
}

/// A decoded RGB image.
struct Image {
    w: usize,
    h: usize,
    rgb: Vec<u8>,
}

impl Image {
    fn read(file: &std::path::Path) -> Image {
        let mut decoder = png::Decoder::new(std::fs::File::open(file).expect("written"));
        decoder.set_transformations(png::Transformations::EXPAND);
        let mut reader = decoder.read_info().expect("a PNG");
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).expect("decodes");
        assert_eq!(info.bit_depth, png::BitDepth::Eight);
        let channels = match info.color_type {
            png::ColorType::Rgb => 3,
            png::ColorType::Rgba => 4,
            other => panic!("unexpected colour type {other:?}"),
        };
        let (w, h) = (info.width as usize, info.height as usize);
        let mut rgb = Vec::with_capacity(w * h * 3);
        for y in 0..h {
            let line = &buf[y * info.line_size..][..w * channels];
            for px in line.chunks(channels) {
                rgb.extend_from_slice(&px[..3]);
            }
        }
        Image { w, h, rgb }
    }

    fn at(&self, x: i64, y: i64) -> Option<[u8; 3]> {
        if x < 0 || y < 0 || x as usize >= self.w || y as usize >= self.h {
            return None;
        }
        let i = 3 * (y as usize * self.w + x as usize);
        Some([self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]])
    }
}

/// A rectangle of pixels [x0, x1) × [y0, y1).
#[derive(Debug, Clone, Copy)]
struct Rect {
    x0: i64,
    x1: i64,
    y0: i64,
    y1: i64,
}

/// Longest run of `colour` in `cell` along columns (`vertical`) or rows: (line, first, last).
fn longest_run(img: &Image, cell: Rect, colour: [u8; 3], vertical: bool) -> (i64, i64, i64) {
    let (lines, along) = if vertical {
        (cell.x0..cell.x1, cell.y0..cell.y1)
    } else {
        (cell.y0..cell.y1, cell.x0..cell.x1)
    };
    let mut best = (0, 0, -1);
    for l in lines {
        let mut start = None;
        for a in along.clone().chain(std::iter::once(along.end)) {
            let (x, y) = if vertical { (l, a) } else { (a, l) };
            let on = a < along.end && img.at(x, y) == Some(colour);
            match (on, start) {
                (true, None) => start = Some(a),
                (false, Some(s)) => {
                    if a - 1 - s > best.2 - best.1 {
                        best = (l, s, a - 1);
                    }
                    start = None;
                }
                _ => {}
            }
        }
    }
    best
}

/// The plotting area of the chart in `cell`: the pixels [x0, x1] × [y0, y1] (inclusive) that
/// the axes frame.
fn plotting_area(img: &Image, cell: Rect) -> Rect {
    let (y_axis, top, bottom) = longest_run(img, cell, AXIS, true);
    let (x_axis, left, right) = longest_run(img, cell, AXIS, false);
    assert!(
        bottom - top > 100 && right - left > 300,
        "no axes in {cell:?}"
    );
    assert_eq!(
        y_axis,
        left - 1,
        "y axis left of the plotting area, {cell:?}"
    );
    assert_eq!(
        x_axis,
        bottom + 1,
        "x axis below the plotting area, {cell:?}"
    );
    Rect {
        x0: left,
        x1: right,
        y0: top,
        y1: bottom,
    }
}

/// Pixel of data value `v` on an axis spanning `lo..hi` over pixels `from..=to` (plotters'
/// linear map; `to < from` for the upward y axis).
fn to_pixel(v: f64, lo: f64, hi: f64, from: i64, to: i64) -> i64 {
    let l = (v - lo) / (hi - lo);
    let span = (to - from) as f64;
    if to > from {
        from + (span * l + 1e-3).floor() as i64
    } else {
        from + (span * l - 1e-3).ceil() as i64
    }
}

/// Distance from (x, y) to the polyline `pts`, px.
fn distance_to(pts: &[(f64, f64)], x: f64, y: f64) -> f64 {
    let seg = |a: (f64, f64), b: (f64, f64)| {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len2 = dx * dx + dy * dy;
        let t = if len2 > 0.0 {
            (((x - a.0) * dx + (y - a.1) * dy) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (x - a.0 - t * dx).hypot(y - a.1 - t * dy)
    };
    match pts {
        [] => f64::INFINITY,
        [p] => seg(*p, *p),
        _ => pts
            .windows(2)
            .map(|w| seg(w[0], w[1]))
            .fold(f64::INFINITY, f64::min),
    }
}

/// Checks the three paths of `entry` in the view (world axes `h`, `v`) drawn in `cell`.
fn check_view(img: &Image, cell: Rect, extent: &Aabb, (h, v): (usize, usize), entry: &PlotEntry) {
    let area = plotting_area(img, cell);
    let map = |p: &Path| -> Vec<(f64, f64)> {
        p.points
            .iter()
            .map(|q| {
                let x = to_pixel(q[h], extent.min[h], extent.max[h], area.x0, area.x1);
                let y = to_pixel(q[v], extent.min[v], extent.max[v], area.y1, area.y0);
                (x as f64, y as f64)
            })
            .collect()
    };
    let paths = [
        ("raw", map(entry.raw)),
        ("shortcut", map(entry.shortcut)),
        ("smoothed", map(entry.smoothed)),
    ];
    let view = format!("{} view {h}-{v}", entry.label);
    for (i, (name, pts)) in paths.iter().enumerate() {
        assert!(pts.len() >= 2, "{view}: {name} path");
        // Along the path, pixel by pixel: it or a later path shows near.
        let shows = |c: [u8; 3]| (i..3).any(|j| drawn_by(j, c));
        for w in pts.windows(2) {
            let n = (w[1].0 - w[0].0).abs().max((w[1].1 - w[0].1).abs()).ceil() as usize;
            for j in 0..=n {
                let t = if n == 0 { 0.0 } else { j as f64 / n as f64 };
                let x = (w[0].0 + t * (w[1].0 - w[0].0)).round() as i64;
                let y = (w[0].1 + t * (w[1].1 - w[0].1)).round() as i64;
                let found = (-SHOWS_WITHIN..=SHOWS_WITHIN).any(|dy| {
                    (-SHOWS_WITHIN..=SHOWS_WITHIN)
                        .any(|dx| img.at(x + dx, y + dy).is_some_and(shows))
                });
                assert!(
                    found,
                    "{view}: the {name} path does not show at pixel ({x}, {y})"
                );
            }
        }
        // Every pixel of its colour in the cell is along it.
        for y in cell.y0..cell.y1 {
            for x in cell.x0..cell.x1 {
                if img.at(x, y).is_some_and(|c| drawn_by(i, c)) {
                    let d = distance_to(pts, x as f64, y as f64);
                    assert!(
                        d <= REACH[i],
                        "{view}: a {name} pixel at ({x}, {y}) lies {d:.1} px off the {name} path"
                    );
                }
            }
        }
    }
}

/// The cell of planner row `r`, view `c` (0 top, 1 side).
fn cell(r: usize, c: usize) -> Rect {
    let (r, c) = (r as i64, c as i64);
    let (w, rh, key) = ((WIDTH / 2) as i64, ROW_HEIGHT as i64, KEY_HEIGHT as i64);
    Rect {
        x0: c * w,
        x1: (c + 1) * w,
        y0: key + r * rh,
        y1: key + (r + 1) * rh,
    }
}

fn draw(world: &World, file: &str) {
    let results: Vec<_> = Algorithm::ALL
        .into_iter()
        .map(|algorithm| {
            let cfg = PlannerConfig {
                algorithm,
                ..PlannerConfig::default()
            };
            plan_reference(
                world,
                &cfg,
                common::bounds(),
                common::DRONE_RADIUS,
                common::start(),
                common::goal(),
                &mut ChaCha8Rng::seed_from_u64(1),
            )
            .expect("solvable")
        })
        .collect();
    let entries: Vec<_> = results
        .iter()
        .map(|r| PlotEntry {
            label: r.algorithm.name(),
            raw: &r.plan.path,
            shortcut: &r.shortcut,
            smoothed: &r.smoothed.path,
        })
        .collect();
    let out = std::env::temp_dir().join(file);
    draw_paths(world, &common::bounds(), &entries, &out).expect("draws");
    let img = Image::read(&out);
    assert_eq!(
        (img.w, img.h),
        (WIDTH, KEY_HEIGHT + ROW_HEIGHT * entries.len())
    );
    // The view spans the world's bounds and the planning bounds.
    let (wb, pb) = (world.bounds(), common::bounds());
    let extent = Aabb::new(
        std::array::from_fn(|i| wb.min[i].min(pb.min[i])),
        std::array::from_fn(|i| wb.max[i].max(pb.max[i])),
    );
    for (r, entry) in entries.iter().enumerate() {
        for (c, axes) in [(0, 1), (0, 2)].into_iter().enumerate() {
            check_view(&img, cell(r, c), &extent, axes, entry);
        }
    }
    // The same world without paths: none of the paths' colours below the key.
    let none = Path::new(Vec::new());
    let bare: Vec<_> = entries
        .iter()
        .map(|e| PlotEntry {
            label: e.label,
            raw: &none,
            shortcut: &none,
            smoothed: &none,
        })
        .collect();
    let out = std::env::temp_dir().join(format!("bare_{file}"));
    draw_paths(world, &common::bounds(), &bare, &out).expect("draws");
    let img = Image::read(&out);
    for y in KEY_HEIGHT..img.h {
        for x in 0..img.w {
            let c = img.at(x as i64, y as i64);
            assert!(
                !c.is_some_and(|c| (0..3).any(|i| drawn_by(i, c))),
                "{file} without paths: {c:?} at ({x}, {y})"
            );
        }
    }
    let _ = std::fs::remove_file(&out);
}

#[test]
fn plot_draws_paths() {
    draw(&common::corridor(), "quadnav_plan_corridor.png");
    draw(&common::partition_corridor(), "quadnav_plan_partition.png");
}
