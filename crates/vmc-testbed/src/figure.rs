//! The run's figure (`paths.png`): the arena in centimetres with axes, the
//! obstacles and their buffers (those that appear later marked with the time
//! they appear), each robot's planned paths (dashed) and driven path (solid),
//! and where each robot stood when it replanned, with a legend.
//!
//! The text is drawn with a built-in 5 × 7 pixel font so that the figure
//! needs no font files and no text-rendering dependency.

use image::{Rgb, RgbImage};
use imageproc::drawing::{
    draw_filled_circle_mut, draw_filled_rect_mut, draw_hollow_circle_mut, draw_hollow_rect_mut,
    draw_line_segment_mut,
};
use imageproc::rect::Rect;

use crate::report::Report;

/// Pixels per centimetre of the arena.
const SCALE: f64 = 3.0;
/// Margins around the plot: left, right (the legend), top, bottom (px).
const MARGIN: [u32; 4] = [70, 270, 40, 60];
/// Font size: pixels per font dot.
const DOT: u32 = 2;

const WHITE: Rgb<u8> = Rgb([255, 255, 255]);
const BLACK: Rgb<u8> = Rgb([0, 0, 0]);
const GRID: Rgb<u8> = Rgb([225, 225, 225]);
const OBSTACLE: Rgb<u8> = Rgb([30, 40, 170]);
const BUFFER: Rgb<u8> = Rgb([110, 120, 210]);
const NEW_OBSTACLE: Rgb<u8> = Rgb([220, 110, 0]);

/// The figure of a run.
pub fn draw(report: &Report) -> RgbImage {
    let (w, h) = (report.arena.width, report.arena.height);
    let pw = (w * SCALE).ceil() as u32;
    let ph = (h * SCALE).ceil() as u32;
    let mut img = RgbImage::from_pixel(
        MARGIN[0] + pw + MARGIN[1],
        MARGIN[2] + ph + MARGIN[3],
        WHITE,
    );
    let px = |p: [f64; 2]| -> (f32, f32) {
        (
            (f64::from(MARGIN[0]) + p[0] * SCALE) as f32,
            (f64::from(MARGIN[2]) + (h - p[1]) * SCALE) as f32,
        )
    };
    let ipx = |p: [f64; 2]| {
        let (u, v) = px(p);
        (u.round() as i32, v.round() as i32)
    };
    // Grid, axes, ticks every 50 cm.
    let step = 50.0;
    let ticks = |len: f64| {
        (0..)
            .map(move |k| f64::from(k) * step)
            .take_while(move |&v| v <= len + 1e-9)
    };
    for x in ticks(w) {
        draw_line_segment_mut(&mut img, px([x, 0.0]), px([x, h]), GRID);
        let (u, v) = px([x, 0.0]);
        draw_line_segment_mut(&mut img, (u, v), (u, v + 6.0), BLACK);
        text_centered(&mut img, &format!("{x:.0}"), u as i32, v as i32 + 10, BLACK);
    }
    for y in ticks(h) {
        draw_line_segment_mut(&mut img, px([0.0, y]), px([w, y]), GRID);
        let (u, v) = px([0.0, y]);
        draw_line_segment_mut(&mut img, (u - 6.0, v), (u, v), BLACK);
        let label = format!("{y:.0}");
        text(
            &mut img,
            &label,
            u as i32 - 10 - text_width(&label),
            v as i32 - 7,
            BLACK,
        );
    }
    draw_hollow_rect_mut(
        &mut img,
        Rect::at(MARGIN[0] as i32, MARGIN[2] as i32).of_size(pw + 1, ph + 1),
        BLACK,
    );
    text_centered(
        &mut img,
        "x (cm)",
        (MARGIN[0] + pw / 2) as i32,
        (MARGIN[2] + ph + 34) as i32,
        BLACK,
    );
    text(&mut img, "y (cm)", 4, 10, BLACK);

    // Obstacles: the disc, its buffer; those that appear later in orange with their time.
    for (j, (c, r)) in report.obstacles.iter().enumerate() {
        let appears = report.obstacle_times.get(j).copied().unwrap_or(0.0);
        let (disc, ring) = if appears > 0.0 {
            (NEW_OBSTACLE, NEW_OBSTACLE)
        } else {
            (OBSTACLE, BUFFER)
        };
        let (u, v) = ipx(*c);
        draw_filled_circle_mut(&mut img, (u, v), (r * SCALE).round() as i32, disc);
        let rb = (report.buffer * SCALE).round() as i32;
        draw_hollow_circle_mut(&mut img, (u, v), rb, ring);
        draw_hollow_circle_mut(&mut img, (u, v), rb - 1, ring);
        if appears > 0.0 {
            let label = format!("t = {appears:.1} s");
            text_centered(&mut img, &label, u, v - rb - 16, NEW_OBSTACLE);
        }
    }
    let color = |i: usize| Rgb(report.colors.get(i).copied().unwrap_or([0, 0, 0]));
    let light = |i: usize| Rgb(color(i).0.map(|v| (u16::from(v) / 2 + 110).min(255) as u8));
    // Planned paths, dashed.
    for (i, path) in &report.planned {
        dashed(
            &mut img,
            &path.iter().map(|&p| px(p)).collect::<Vec<_>>(),
            light(*i),
        );
    }
    // Driven paths, solid and thick.
    for (i, path) in report.driven.iter().enumerate() {
        let pts: Vec<(f32, f32)> = path.iter().map(|&p| px(p)).collect();
        thick(&mut img, &pts, color(i));
    }
    // Where each robot stood when it (re)planned.
    for s in &report.sections {
        let Some(p) = s.start_position else { continue };
        let (u, v) = ipx(p);
        let r = (0.5 * report.separation * SCALE).round() as i32;
        draw_hollow_circle_mut(&mut img, (u, v), r, color(s.robot));
        draw_hollow_circle_mut(&mut img, (u, v), r - 1, color(s.robot));
        text(
            &mut img,
            &format!("S{}", s.section),
            u + r + 2,
            v - r,
            color(s.robot),
        );
    }

    // The legend.
    let x0 = (MARGIN[0] + pw + 20) as i32;
    let mut y = MARGIN[2] as i32 + 6;
    let row = 24;
    for (i, r) in report.robots.iter().enumerate() {
        draw_filled_rect_mut(&mut img, Rect::at(x0, y).of_size(30, 12), color(i));
        text(&mut img, &r.name, x0 + 40, y, BLACK);
        y += row;
    }
    y += row / 2;
    let sample = |y: i32| {
        [
            (x0 as f32, y as f32 + 6.0),
            (x0 as f32 + 30.0, y as f32 + 6.0),
        ]
    };
    let s = sample(y);
    dashed(&mut img, &s, light(0));
    text(&mut img, "planned", x0 + 40, y, BLACK);
    y += row;
    let s = sample(y);
    thick(&mut img, &s, color(0));
    text(&mut img, "driven", x0 + 40, y, BLACK);
    y += row;
    draw_hollow_circle_mut(&mut img, (x0 + 15, y + 6), 10, BUFFER);
    draw_filled_circle_mut(&mut img, (x0 + 15, y + 6), 4, OBSTACLE);
    text(&mut img, "obstacle, buffer", x0 + 40, y, BLACK);
    y += row;
    draw_hollow_circle_mut(&mut img, (x0 + 15, y + 6), 10, NEW_OBSTACLE);
    draw_filled_circle_mut(&mut img, (x0 + 15, y + 6), 4, NEW_OBSTACLE);
    text(&mut img, "new obstacle", x0 + 40, y, BLACK);
    y += row - 8;
    text(&mut img, "(t: appears at)", x0 + 40, y, BLACK);
    y += row;
    draw_hollow_circle_mut(&mut img, (x0 + 15, y + 6), 9, color(0));
    text(&mut img, "robot planning", x0 + 40, y, BLACK);
    y += row - 8;
    text(&mut img, "its section Sk", x0 + 40, y, BLACK);
    img
}

fn dashed(img: &mut RgbImage, pts: &[(f32, f32)], c: Rgb<u8>) {
    // Dashes of 8 px with gaps of 5 px, along the polyline's length.
    let (dash, gap) = (8.0f32, 5.0f32);
    let mut phase = 0.0f32;
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = (b.0 - a.0).hypot(b.1 - a.1);
        if len <= 0.0 {
            continue;
        }
        let mut s = 0.0f32;
        while s < len {
            let on = phase < dash;
            let left = if on { dash - phase } else { dash + gap - phase };
            let e = (s + left).min(len);
            if on {
                let p = |t: f32| (a.0 + (b.0 - a.0) * t / len, a.1 + (b.1 - a.1) * t / len);
                for (du, dv) in [(0.0, 0.0), (0.0, 1.0)] {
                    let (p0, p1) = (p(s), p(e));
                    draw_line_segment_mut(img, (p0.0 + du, p0.1 + dv), (p1.0 + du, p1.1 + dv), c);
                }
            }
            phase = (phase + (e - s)) % (dash + gap);
            s = e;
        }
    }
}

fn thick(img: &mut RgbImage, pts: &[(f32, f32)], c: Rgb<u8>) {
    for w in pts.windows(2) {
        for (du, dv) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
            draw_line_segment_mut(
                img,
                (w[0].0 + du, w[0].1 + dv),
                (w[1].0 + du, w[1].1 + dv),
                c,
            );
        }
    }
}

/// Width of `s` in pixels.
fn text_width(s: &str) -> i32 {
    (s.chars().count() as i32 * 6 - 1).max(0) * DOT as i32
}

fn text_centered(img: &mut RgbImage, s: &str, cx: i32, y: i32, c: Rgb<u8>) {
    text(img, s, cx - text_width(s) / 2, y, c);
}

/// Draws `s` with its top left corner at `(x, y)` (lower case as upper case;
/// characters without a glyph as blanks).
fn text(img: &mut RgbImage, s: &str, x: i32, y: i32, c: Rgb<u8>) {
    let d = DOT as i32;
    for (k, ch) in s.chars().enumerate() {
        let rows = glyph(ch.to_ascii_uppercase());
        let gx = x + k as i32 * 6 * d;
        for (r, bits) in rows.iter().enumerate() {
            for col in 0..5 {
                if bits & (0b10000 >> col) != 0 {
                    let (u, v) = (gx + col * d, y + r as i32 * d);
                    if u >= 0 && v >= 0 {
                        draw_filled_rect_mut(img, Rect::at(u, v).of_size(DOT, DOT), c);
                    }
                }
            }
        }
    }
}

/// The 5 × 7 glyph of `c`, one row per byte, the leftmost dot in bit 4.
fn glyph(c: char) -> [u8; 7] {
    match c {
        '0' => [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E],
        '1' => [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E],
        '2' => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F],
        '3' => [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E],
        '4' => [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02],
        '5' => [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E],
        '6' => [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E],
        '7' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
        '8' => [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E],
        '9' => [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C],
        'A' => [0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'B' => [0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E],
        'C' => [0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E],
        'D' => [0x1C, 0x12, 0x11, 0x11, 0x11, 0x12, 0x1C],
        'E' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F],
        'F' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10],
        'G' => [0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F],
        'H' => [0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'I' => [0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E],
        'J' => [0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C],
        'K' => [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11],
        'L' => [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F],
        'M' => [0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11],
        'N' => [0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11],
        'O' => [0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'P' => [0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10],
        'Q' => [0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D],
        'R' => [0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11],
        'S' => [0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E],
        'T' => [0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04],
        'U' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'V' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04],
        'W' => [0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A],
        'X' => [0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11],
        'Y' => [0x11, 0x11, 0x11, 0x0A, 0x04, 0x04, 0x04],
        'Z' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F],
        '.' => [0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C],
        ',' => [0x00, 0x00, 0x00, 0x00, 0x0C, 0x04, 0x08],
        '-' => [0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00],
        '(' => [0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02],
        ')' => [0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08],
        ':' => [0x00, 0x0C, 0x0C, 0x00, 0x0C, 0x0C, 0x00],
        '/' => [0x00, 0x01, 0x02, 0x04, 0x08, 0x10, 0x00],
        '=' => [0x00, 0x00, 0x1F, 0x00, 0x1F, 0x00, 0x00],
        '+' => [0x00, 0x04, 0x04, 0x1F, 0x04, 0x04, 0x00],
        '%' => [0x18, 0x19, 0x02, 0x04, 0x08, 0x13, 0x03],
        _ => [0; 7],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_printable_character_of_the_figure_has_a_glyph() {
        for c in "0123456789abcdefghijklmnopqrstuvwxyz .,-():/=+%".chars() {
            assert!(
                c == ' ' || glyph(c.to_ascii_uppercase()) != [0; 7],
                "no glyph for {c:?}"
            );
        }
        assert_eq!(text_width("ab"), 22);
    }
}
