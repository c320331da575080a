//! Small plots drawn straight into an RGBA image (no plotting crate): the Pareto plot of
//! error against run time (log-log) and horizontal bar charts, labels in the built-in
//! 5×7 font (`render::font`).

use crate::render::font::{stamp_text, text_width};
use crate::render::Image;

const BG: [u8; 4] = [255, 255, 255, 255];
const AXIS: [u8; 3] = [40, 40, 40];
const GRID: [u8; 3] = [225, 225, 225];
const TEXT: [u8; 3] = [20, 20, 20];

/// A point of a scatter plot.
#[derive(Clone, Debug)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub label: String,
    /// Series index (colour).
    pub series: usize,
    /// Drawn bigger and joined by the front line.
    pub front: bool,
}

/// Series colours: ours, peer, reference.
pub const COLOURS: [[u8; 3]; 3] = [[31, 100, 200], [230, 120, 20], [30, 150, 60]];

fn put(img: &mut Image, x: i32, y: i32, c: [u8; 3]) {
    if x < 0 || y < 0 || x >= img.width as i32 || y >= img.height as i32 {
        return;
    }
    let i = (y as usize * img.width as usize + x as usize) * 4;
    img.rgba[i..i + 3].copy_from_slice(&c);
    img.rgba[i + 3] = 255;
}

fn line(img: &mut Image, (x0, y0): (f64, f64), (x1, y1): (f64, f64), c: [u8; 3], w: i32) {
    let n = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as i32).max(1);
    for k in 0..=n {
        let t = k as f64 / n as f64;
        let (x, y) = (x0 + (x1 - x0) * t, y0 + (y1 - y0) * t);
        for dx in 0..w {
            for dy in 0..w {
                put(
                    img,
                    x.round() as i32 + dx - w / 2,
                    y.round() as i32 + dy - w / 2,
                    c,
                );
            }
        }
    }
}

fn disc(img: &mut Image, x: f64, y: f64, r: i32, c: [u8; 3]) {
    for dy in -r..=r {
        for dx in -r..=r {
            if dx * dx + dy * dy <= r * r {
                put(img, x.round() as i32 + dx, y.round() as i32 + dy, c);
            }
        }
    }
}

fn rect(img: &mut Image, x: i32, y: i32, w: i32, h: i32, c: [u8; 3]) {
    for yy in y..y + h {
        for xx in x..x + w {
            put(img, xx, yy, c);
        }
    }
}

fn decade_label(v: f64) -> String {
    if v >= 1.0 {
        format!("{v:.0}")
    } else {
        format!("{v}")
    }
}

/// A log-log scatter plot; points with a non-positive coordinate are left out (and said so
/// in the footnote). Points flagged `front` are joined in x order.
pub fn scatter_loglog(
    title: &str,
    x_label: &str,
    y_label: &str,
    points: &[Point],
    legend: &[&str],
    footnote: &str,
) -> Image {
    let (w, h) = (960u32, 640u32);
    let mut img = Image::filled(w, h, BG);
    let (l, r, t, b) = (90.0, 40.0, 50.0, 80.0);
    let pw = w as f64 - l - r;
    let ph = h as f64 - t - b;
    let ok: Vec<&Point> = points
        .iter()
        .filter(|p| p.x > 0.0 && p.y > 0.0 && p.x.is_finite() && p.y.is_finite())
        .collect();
    let lo_hi = |f: &dyn Fn(&Point) -> f64| {
        let lo = ok.iter().map(|p| f(p)).fold(f64::MAX, f64::min);
        let hi = ok.iter().map(|p| f(p)).fold(f64::MIN, f64::max);
        if ok.is_empty() {
            (0.0, 1.0)
        } else {
            ((lo / 1.6).log10().floor(), (hi * 1.6).log10().ceil())
        }
    };
    let (x0, x1) = lo_hi(&|p| p.x);
    let (y0, y1) = lo_hi(&|p| p.y);
    let (x1, y1) = (x1.max(x0 + 1.0), y1.max(y0 + 1.0));
    let px = |v: f64| l + (v.log10() - x0) / (x1 - x0) * pw;
    let py = |v: f64| t + ph - (v.log10() - y0) / (y1 - y0) * ph;
    // Grid: decades and 2, 5 in between.
    for (lo, hi, vertical) in [(x0, x1, true), (y0, y1, false)] {
        for d in lo as i32..=hi as i32 {
            for m in [1.0, 2.0, 5.0] {
                let v = m * 10f64.powi(d);
                if v.log10() > hi + 1e-9 {
                    continue;
                }
                let c = if m == 1.0 { [190, 190, 190] } else { GRID };
                if vertical {
                    let x = px(v);
                    line(&mut img, (x, t), (x, t + ph), c, 1);
                    if m == 1.0 || hi - lo <= 2.0 {
                        let s = decade_label(v);
                        let tw = text_width(&s, 2) as f64;
                        stamp_text(
                            &mut img,
                            &s,
                            (x - tw / 2.0) as i32,
                            (t + ph + 8.0) as i32,
                            2,
                            TEXT,
                        );
                    }
                } else {
                    let y = py(v);
                    line(&mut img, (l, y), (l + pw, y), c, 1);
                    if m == 1.0 || hi - lo <= 2.0 {
                        let s = decade_label(v);
                        let tw = text_width(&s, 2) as f64;
                        stamp_text(
                            &mut img,
                            &s,
                            (l - tw - 8.0) as i32,
                            (y - 7.0) as i32,
                            2,
                            TEXT,
                        );
                    }
                }
            }
        }
    }
    line(&mut img, (l, t + ph), (l + pw, t + ph), AXIS, 2);
    line(&mut img, (l, t), (l, t + ph), AXIS, 2);
    stamp_text(&mut img, title, l as i32, 14, 2, TEXT);
    let xw = text_width(x_label, 2) as f64;
    stamp_text(
        &mut img,
        x_label,
        (l + pw / 2.0 - xw / 2.0) as i32,
        (t + ph + 32.0) as i32,
        2,
        TEXT,
    );
    stamp_text(&mut img, y_label, 8, (t - 22.0) as i32, 1, TEXT);
    let mut front: Vec<&&Point> = ok.iter().filter(|p| p.front).collect();
    front.sort_by(|a, b| a.x.total_cmp(&b.x));
    for w2 in front.windows(2) {
        line(
            &mut img,
            (px(w2[0].x), py(w2[0].y)),
            (px(w2[1].x), py(w2[1].y)),
            [150, 150, 150],
            2,
        );
    }
    for p in &ok {
        let c = COLOURS[p.series.min(COLOURS.len() - 1)];
        disc(&mut img, px(p.x), py(p.y), if p.front { 6 } else { 4 }, c);
        stamp_text(
            &mut img,
            &p.label,
            px(p.x) as i32 + 8,
            py(p.y) as i32 - 10,
            1,
            c,
        );
    }
    for (k, name) in legend.iter().enumerate() {
        let y = t as i32 + 10 + 18 * k as i32;
        let x = (l + pw) as i32 - 230;
        rect(&mut img, x, y, 10, 10, COLOURS[k.min(COLOURS.len() - 1)]);
        stamp_text(&mut img, name, x + 16, y + 1, 1, TEXT);
    }
    stamp_text(&mut img, footnote, l as i32, h as i32 - 18, 1, [90, 90, 90]);
    img
}

/// Horizontal bars (value ≥ 0), one per label, with the value printed after the bar.
pub fn bars(title: &str, unit: &str, items: &[(String, f64, usize)]) -> Image {
    let row = 22u32;
    let (w, h) = (960u32, 70 + row * items.len().max(1) as u32);
    let mut img = Image::filled(w, h, BG);
    stamp_text(&mut img, title, 16, 14, 2, TEXT);
    let l = 330.0;
    let pw = w as f64 - l - 140.0;
    let max = items.iter().map(|i| i.1).fold(0.0f64, f64::max).max(1e-12);
    for (k, (label, v, s)) in items.iter().enumerate() {
        let y = 50 + row as i32 * k as i32;
        let lw = text_width(label, 1) as i32;
        stamp_text(&mut img, label, l as i32 - lw - 8, y + 5, 1, TEXT);
        let bw = ((v / max) * pw).max(1.0) as i32;
        rect(
            &mut img,
            l as i32,
            y,
            bw,
            row as i32 - 6,
            COLOURS[(*s).min(2)],
        );
        stamp_text(
            &mut img,
            &format!("{v:.3} {unit}"),
            l as i32 + bw + 6,
            y + 5,
            1,
            TEXT,
        );
    }
    img
}
