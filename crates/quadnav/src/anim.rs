//! `xy.gif`: the top view of a run as an animation, for people without rerun — the obstacles
//! (moving ones where they were), the reference, the path flown so far, the drone with its
//! collision radius and the MPC's predicted trajectory at that moment.
//!
//! Frames are drawn with plotters into an RGB buffer and written with the `gif` crate against a
//! fixed 256-colour palette (a 6×6×6 colour cube and 40 greys): the plots use a handful of flat
//! colours, so a per-frame quantiser (NeuQuant, ~50× slower) would buy nothing.

use std::path::Path;

use nalgebra::Vector3;
use plotters::prelude::*;
use quadnav_core::{Obstacle, Shape};

use crate::plot::{register_font, PlotResult, PALETTE};
use crate::runner::Episode;
use crate::scenario::Scenario;

/// Width of the animation, px.
const WIDTH: u32 = 800;
/// Most frames (longer runs get a coarser frame interval).
const MAX_FRAMES: usize = 300;
/// Shortest interval between frames, s of simulated time (10 frames per simulated second).
const MIN_FRAME_INTERVAL: f64 = 0.1;
/// Height of the key band under the plot, px.
const KEY_HEIGHT: u32 = 26;
/// Levels per channel of the colour cube.
const CUBE: usize = 6;
/// Greys after the cube.
const GREYS: usize = 40;

fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// The palette: the 6×6×6 cube (index r·36 + g·6 + b) then 40 greys.
fn palette() -> Vec<u8> {
    let mut p = Vec::with_capacity(3 * 256);
    for r in 0..CUBE {
        for g in 0..CUBE {
            for b in 0..CUBE {
                p.extend([r, g, b].map(|c| (c * 51) as u8));
            }
        }
    }
    for k in 0..GREYS {
        let v = (k * 255 / (GREYS - 1)) as u8;
        p.extend([v, v, v]);
    }
    p
}

/// The palette index nearest to an RGB pixel: a grey when the channels nearly agree (text
/// anti-aliasing, the grey obstacles), else the nearest cube colour.
fn index_of(r: u8, g: u8, b: u8) -> u8 {
    let (hi, lo) = (r.max(g).max(b), r.min(g).min(b));
    if hi - lo < 12 {
        let v = (u16::from(r) + u16::from(g) + u16::from(b)) / 3;
        return (CUBE * CUBE * CUBE + (usize::from(v) * (GREYS - 1) + 127) / 255) as u8;
    }
    let q = |c: u8| (usize::from(c) + 25) / 51;
    (q(r) * 36 + q(g) * 6 + q(b)) as u8
}

/// The outline of obstacle `o` centred at `c` in the x–y plane (its yaw applied), m.
fn footprint(o: &Obstacle, c: &Vector3<f64>) -> Vec<(f64, f64)> {
    let yaw = o.rpy[2];
    let (s, co) = yaw.sin_cos();
    match o.shape {
        Shape::Box { size } => {
            let (hx, hy) = (0.5 * size[0], 0.5 * size[1]);
            [(hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)]
                .iter()
                .map(|&(x, y)| (c.x + co * x - s * y, c.y + s * x + co * y))
                .collect()
        }
        Shape::Cylinder { radius, .. } | Shape::Sphere { radius } => circle((c.x, c.y), radius),
    }
}

/// A circle of radius `r` (m) round `c` as a 24-gon.
fn circle(c: (f64, f64), r: f64) -> Vec<(f64, f64)> {
    (0..24)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / 24.0;
            (c.0 + r * a.cos(), c.1 + r * a.sin())
        })
        .collect()
}

/// Writes the animated top view of `ep` to `out` (GIF, looping). Nothing is written for a run
/// without samples.
pub fn xy_gif(scn: &Scenario, ep: &Episode, out: &Path) -> PlotResult {
    let samples = &ep.samples;
    let (Some(first), Some(last)) = (samples.first(), samples.last()) else {
        return Ok(());
    };
    register_font();
    let b = scn.planning_bounds;
    let pad = 0.3;
    let (x0, x1, y0, y1) = (
        b.min[0] - pad,
        b.max[0] + pad,
        b.min[1] - pad,
        b.max[1] + pad,
    );
    let plot_w = f64::from(WIDTH) - 90.0;
    let height = ((plot_w * (y1 - y0) / (x1 - x0)).clamp(200.0, 900.0) + 100.0) as u32 + KEY_HEIGHT;
    let (w16, h16) = (
        u16::try_from(WIDTH).map_err(err)?,
        u16::try_from(height).map_err(err)?,
    );
    let duration = last.t - first.t;
    let interval = MIN_FRAME_INTERVAL.max(duration / MAX_FRAMES as f64);
    let frames = (duration / interval).floor() as usize + 1;
    let file = std::fs::File::create(out).map_err(err)?;
    let mut gif =
        gif::Encoder::new(std::io::BufWriter::new(file), w16, h16, &palette()).map_err(err)?;
    gif.set_repeat(gif::Repeat::Infinite).map_err(err)?;
    let world = &ep.world;
    let moving = world.tracked_indices();
    let radius = scn.vehicle.collision_radius;
    let mut rgb = vec![0u8; (WIDTH * height * 3) as usize];
    let mut previous: Vec<u8> = Vec::new();
    for f in 0..frames {
        let t = first.t + f as f64 * interval;
        let i = samples
            .partition_point(|s| s.t <= t + 1e-9)
            .saturating_sub(1);
        let s = &samples[i];
        {
            let root = BitMapBackend::with_buffer(&mut rgb, (WIDTH, height)).into_drawing_area();
            root.fill(&WHITE).map_err(err)?;
            let (top, bottom) = root.split_vertically(height - KEY_HEIGHT);
            let mut chart = ChartBuilder::on(&top)
                .caption(
                    format!("{} — {}: t = {:5.1} s", scn.file.name, ep.controller, s.t),
                    ("sans-serif", 18),
                )
                .margin(8)
                .x_label_area_size(40)
                .y_label_area_size(48)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(err)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc("x [m]")
                .y_desc("y [m]")
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(err)?;
            for (k, o) in world.obstacles().iter().enumerate() {
                if !o.motion.is_fixed() || !world.present(k, s.t) {
                    continue;
                }
                let c = world.obstacle_position(k, s.t);
                chart
                    .draw_series(std::iter::once(Polygon::new(
                        footprint(o, &c),
                        RGBColor(110, 110, 110).filled(),
                    )))
                    .map_err(err)?;
            }
            if let Some(track) = ep.moving_track.get(i) {
                for (&k, p) in moving.iter().zip(track) {
                    let o = &world.obstacles()[k];
                    // Boxes that appear are drawn with the static ones once present.
                    if o.motion.is_fixed() || !world.present(k, s.t) {
                        continue;
                    }
                    chart
                        .draw_series(std::iter::once(Polygon::new(
                            footprint(o, &Vector3::from(*p)),
                            RGBColor(230, 140, 20).filled(),
                        )))
                        .map_err(err)?;
                }
            }
            chart
                .draw_series(LineSeries::new(
                    samples.iter().map(|s| (s.ref_pos[0], s.ref_pos[1])),
                    RGBColor(150, 150, 150).stroke_width(1),
                ))
                .map_err(err)?;
            chart
                .draw_series(LineSeries::new(
                    samples[..=i].iter().map(|s| (s.pos[0], s.pos[1])),
                    PALETTE[0].stroke_width(2),
                ))
                .map_err(err)?;
            if let Some(tick) = ep.mpc_ticks.get(
                ep.mpc_ticks
                    .partition_point(|m| m.t <= s.t + 1e-9)
                    .wrapping_sub(1),
            ) {
                chart
                    .draw_series(LineSeries::new(
                        tick.states.iter().map(|x| (x[0], x[1])),
                        PALETTE[2].stroke_width(2),
                    ))
                    .map_err(err)?;
            }
            chart
                .draw_series(std::iter::once(Polygon::new(
                    circle((s.pos[0], s.pos[1]), radius),
                    PALETTE[0].filled(),
                )))
                .map_err(err)?;
            let key = [
                ("reference", RGBColor(150, 150, 150)),
                ("flown", PALETTE[0]),
                ("MPC prediction", PALETTE[2]),
                ("static obstacle", RGBColor(110, 110, 110)),
                ("moving obstacle", RGBColor(230, 140, 20)),
            ];
            let font = ("sans-serif", 13).into_font();
            let mut x = 60;
            let y = (KEY_HEIGHT / 2) as i32;
            for (label, c) in key {
                bottom
                    .draw(&Rectangle::new([(x, y - 5), (x + 18, y + 5)], c.filled()))
                    .map_err(err)?;
                bottom
                    .draw(&Text::new(label, (x + 24, y - 7), font.clone()))
                    .map_err(err)?;
                let (tw, _) = bottom
                    .estimate_text_size(label, &font.clone().into())
                    .map_err(err)?;
                x += 24 + tw as i32 + 24;
            }
            root.present().map_err(err)?;
        }
        let indices: Vec<u8> = rgb
            .chunks_exact(3)
            .map(|p| index_of(p[0], p[1], p[2]))
            .collect();
        let mut frame = changed_part(&previous, &indices, WIDTH as usize);
        frame.delay = (interval * 100.0).round().clamp(2.0, 500.0) as u16;
        frame.dispose = gif::DisposalMethod::Keep;
        gif.write_frame(&frame).map_err(err)?;
        previous = indices;
    }
    Ok(())
}

/// The frame that turns `previous` into `next` (indexed pixels, `width` per row): the smallest
/// rectangle holding every changed pixel (the whole image for the first frame), drawn over the
/// last one. Most of a frame (walls, tables, axes) does not change, so frames stay small.
fn changed_part(previous: &[u8], next: &[u8], width: usize) -> gif::Frame<'static> {
    let height = next.len() / width;
    let (mut x0, mut x1, mut y0, mut y1) = (width, 0, height, 0);
    if previous.len() != next.len() {
        (x0, x1, y0, y1) = (0, width - 1, 0, height - 1);
    } else {
        for (y, (a, b)) in previous
            .chunks_exact(width)
            .zip(next.chunks_exact(width))
            .enumerate()
        {
            if a == b {
                continue;
            }
            let first = a.iter().zip(b).position(|(p, q)| p != q).unwrap_or(0);
            let last = width
                - 1
                - a.iter()
                    .rev()
                    .zip(b.iter().rev())
                    .position(|(p, q)| p != q)
                    .unwrap_or(0);
            (x0, x1, y0, y1) = (x0.min(first), x1.max(last), y0.min(y), y1.max(y));
        }
        if x0 > x1 {
            // Nothing changed: one pixel, redrawn as it was.
            (x0, x1, y0, y1) = (0, 0, 0, 0);
        }
    }
    let (w, h) = (x1 - x0 + 1, y1 - y0 + 1);
    let mut pixels = Vec::with_capacity(w * h);
    for y in y0..=y1 {
        pixels.extend_from_slice(&next[y * width + x0..=y * width + x1]);
    }
    // The image is at most WIDTH × ~1000 px, so every coordinate fits in u16.
    let mut frame = gif::Frame::from_indexed_pixels(w as u16, h as u16, pixels, None);
    frame.left = x0 as u16;
    frame.top = y0 as u16;
    frame
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn palette_keeps_the_plot_colours() {
        let p = palette();
        assert_eq!(p.len(), 3 * 256);
        for c in [
            [255u8, 255, 255],
            [0, 0, 0],
            [110, 110, 110],
            [230, 140, 20],
        ] {
            let i = usize::from(index_of(c[0], c[1], c[2]));
            let got = &p[3 * i..3 * i + 3];
            for k in 0..3 {
                assert!(
                    (i32::from(got[k]) - i32::from(c[k])).abs() <= 26,
                    "{c:?} -> {got:?}"
                );
            }
        }
    }

    #[test]
    fn frames_carry_only_what_changed() {
        let (w, h) = (10, 6);
        let a = vec![0u8; w * h];
        let mut b = a.clone();
        b[2 * w + 3] = 7;
        b[4 * w + 5] = 9;
        let full = changed_part(&[], &a, w);
        assert_eq!(
            (full.left, full.top, full.width, full.height),
            (0, 0, 10, 6)
        );
        let same = changed_part(&a, &a, w);
        assert_eq!((same.width, same.height), (1, 1));
        let part = changed_part(&a, &b, w);
        assert_eq!((part.left, part.top, part.width, part.height), (3, 2, 3, 3));
        assert_eq!(part.buffer[0], 7);
        assert_eq!(part.buffer[2 * 3 + 2], 9);
    }
}
