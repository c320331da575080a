//! Latency histogram picture: one row per hop and one for end to end, log-scaled time axis
//! from 1 µs to 100 ms, the p99 marked in red. Pixels and a 5×7 font drawn here, PNG via `png`.

use std::path::Path;

use super::latency::{percentiles, LatencyCollector, HOPS};

const W: usize = 860;
const ROW_H: usize = 96;
const LEFT: usize = 40;
const RIGHT: usize = 60;
const DECADES: usize = 5; // 1 µs .. 100 ms
const BINS_PER_DECADE: usize = 20;

struct Canvas {
    w: usize,
    h: usize,
    px: Vec<u8>,
}

impl Canvas {
    fn new(w: usize, h: usize) -> Self {
        Self {
            w,
            h,
            px: vec![255; w * h * 3],
        }
    }

    fn rect(&mut self, x0: usize, y0: usize, x1: usize, y1: usize, c: [u8; 3]) {
        for y in y0.min(self.h)..y1.min(self.h) {
            for x in x0.min(self.w)..x1.min(self.w) {
                let i = (y * self.w + x) * 3;
                self.px[i..i + 3].copy_from_slice(&c);
            }
        }
    }

    /// Text in the 5×7 font at scale 2; unknown characters are left blank.
    fn text(&mut self, x: usize, y: usize, s: &str, c: [u8; 3]) {
        for (k, ch) in s.chars().enumerate() {
            let Some(rows) = glyph(ch) else { continue };
            for (r, bits) in rows.iter().enumerate() {
                for col in 0..5 {
                    if bits >> (4 - col) & 1 == 1 {
                        let (px, py) = (x + k * 12 + col * 2, y + r * 2);
                        self.rect(px, py, px + 2, py + 2, c);
                    }
                }
            }
        }
    }
}

fn glyph(c: char) -> Option<[u8; 7]> {
    Some(match c {
        '0' => [14, 17, 19, 21, 25, 17, 14],
        '1' => [4, 12, 4, 4, 4, 4, 14],
        '2' => [14, 17, 1, 2, 4, 8, 31],
        '3' => [31, 2, 4, 2, 1, 17, 14],
        '4' => [2, 6, 10, 18, 31, 2, 2],
        '5' => [31, 16, 30, 1, 1, 17, 14],
        '6' => [6, 8, 16, 30, 17, 17, 14],
        '7' => [31, 1, 2, 4, 8, 8, 8],
        '8' => [14, 17, 17, 14, 17, 17, 14],
        '9' => [14, 17, 17, 15, 1, 2, 12],
        'a' => [0, 0, 14, 1, 15, 17, 15],
        'c' => [0, 0, 14, 16, 16, 17, 14],
        'd' => [1, 1, 13, 19, 17, 17, 15],
        'e' => [0, 0, 14, 17, 31, 16, 14],
        'i' => [4, 0, 12, 4, 4, 4, 14],
        'l' => [12, 4, 4, 4, 4, 4, 14],
        'm' => [0, 0, 26, 21, 21, 17, 17],
        'n' => [0, 0, 22, 25, 17, 17, 17],
        'o' => [0, 0, 14, 17, 17, 17, 14],
        'p' => [0, 0, 30, 17, 30, 16, 16],
        'r' => [0, 0, 22, 25, 16, 16, 16],
        's' => [0, 0, 14, 16, 14, 1, 30],
        't' => [8, 8, 28, 8, 8, 9, 6],
        'u' => [0, 0, 17, 17, 17, 19, 13],
        'x' => [0, 0, 17, 10, 4, 10, 17],
        '-' => [0, 0, 0, 31, 0, 0, 0],
        '>' => [8, 4, 2, 1, 2, 4, 8],
        '.' => [0, 0, 0, 0, 0, 12, 12],
        ':' => [0, 12, 12, 0, 12, 12, 0],
        ' ' => [0; 7],
        _ => return None,
    })
}

fn bin_of(us: f64) -> usize {
    let bins = DECADES * BINS_PER_DECADE;
    if us <= 1.0 {
        return 0;
    }
    ((us.log10() * BINS_PER_DECADE as f64) as usize).min(bins - 1)
}

fn fmt_us(us: f64) -> String {
    if us >= 1000.0 {
        format!("{:.1}ms", us / 1000.0)
    } else {
        format!("{us:.1}us")
    }
}

/// Writes the histogram PNG of everything `c` collected.
pub fn write_histogram(c: &LatencyCollector, path: &Path) -> std::io::Result<()> {
    let series: Vec<(&str, &Vec<u64>)> = HOPS
        .iter()
        .copied()
        .zip(c.hops.iter())
        .chain(std::iter::once(("end to end", &c.end_to_end)))
        .collect();
    let h = series.len() * ROW_H + 40;
    let mut cv = Canvas::new(W, h);
    let plot_w = W - LEFT - RIGHT;
    let bins = DECADES * BINS_PER_DECADE;
    let bin_w = plot_w / bins;
    for (row, (name, ns)) in series.iter().enumerate() {
        let y0 = row * ROW_H;
        let base = y0 + ROW_H - 8;
        let mut counts = vec![0u32; bins];
        ns.iter().for_each(|&v| counts[bin_of(v as f64 / 1e3)] += 1);
        let top = counts.iter().copied().max().unwrap_or(0).max(1) as f64;
        let bar_max = (ROW_H - 30) as f64;
        for (b, &n) in counts.iter().enumerate() {
            if n == 0 {
                continue;
            }
            let hgt = ((n as f64 / top).sqrt() * bar_max).max(1.0) as usize; // sqrt: tails stay visible
            let x = LEFT + b * bin_w;
            cv.rect(x, base - hgt, x + bin_w - 1, base, [60, 110, 180]);
        }
        cv.rect(LEFT, base, LEFT + bins * bin_w, base + 1, [0, 0, 0]);
        let p = percentiles(ns);
        if p.count > 0 {
            let x = LEFT + bin_of(p.p99_us) * bin_w + bin_w / 2;
            cv.rect(x, y0 + 20, x + 2, base, [210, 40, 40]);
        }
        let label = format!(
            "{name}  p50 {}  p99 {}  max {}",
            fmt_us(p.p50_us),
            fmt_us(p.p99_us),
            fmt_us(p.max_us)
        );
        cv.text(LEFT, y0 + 4, &label, [0, 0, 0]);
    }
    // Decade ticks and labels under the last row.
    let ty = series.len() * ROW_H;
    for (d, label) in ["1us", "10us", "100us", "1ms", "10ms", "100ms"]
        .iter()
        .enumerate()
    {
        let x = LEFT + d * BINS_PER_DECADE * bin_w;
        cv.rect(x, 0, x + 1, ty + 4, [200, 200, 200]);
        cv.text(x.saturating_sub(12), ty + 10, label, [0, 0, 0]);
    }
    let file = std::fs::File::create(path)?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), W as u32, h as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc.write_header().map_err(std::io::Error::other)?;
    w.write_image_data(&cv.px).map_err(std::io::Error::other)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_histogram_is_a_png_with_one_row_per_hop_and_the_p99_in_red() {
        let mut c = LatencyCollector::default();
        for i in 0..500u64 {
            let v = 2_000 + (i * 7919) % 40_000; // 2..42 µs
            c.hops.iter_mut().for_each(|h| h.push(v));
            c.end_to_end.push(v * 100);
        }
        let dir = tempfile::tempdir().unwrap();
        let path = std::env::var("TRYON_PLOT_OUT")
            .map(std::path::PathBuf::from)
            .unwrap_or_else(|_| dir.path().join("h.png"));
        write_histogram(&c, &path).unwrap();
        let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
        let mut r = dec.read_info().unwrap();
        let mut buf = vec![0; r.output_buffer_size().unwrap()];
        let info = r.next_frame(&mut buf).unwrap();
        assert_eq!(
            (info.width as usize, info.height as usize),
            (W, 6 * ROW_H + 40)
        );
        let px = |x: usize, y: usize| &buf[(y * W + x) * 3..(y * W + x) * 3 + 3];
        let red = (0..W).any(|x| px(x, ROW_H / 2) == [210, 40, 40]);
        let blue = (0..W).any(|x| px(x, ROW_H - 10) == [60, 110, 180]);
        assert!(red && blue, "red p99 marker {red}, blue bars {blue}");
    }
}
