//! Latency histogram picture, drawn with `plotters`: one row per hop and one for end to
//! end on a shared log time axis from 1 µs to 100 ms, bar heights the square root of the
//! count (so the tail stays visible), the p99 marked in red.

use std::path::Path;

use hdrhistogram::Histogram;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::latency::{percentiles_of, LatencyCollector, HOPS};
use crate::render::plotting::{plot, Canvas};
use crate::render::Image;

const W: u32 = 960;
const TITLE_H: u32 = 44;
const ROW_H: u32 = 104;
/// Under the last row: the time axis' labels and name.
const AXIS_H: u32 = 56;
const LEFT: u32 = 24;
const RIGHT: u32 = 30;
const DECADES: usize = 5; // 1 µs .. 100 ms
const BINS_PER_DECADE: usize = 20;
const BAR: RGBColor = RGBColor(60, 110, 180);
const P99: RGBColor = RGBColor(210, 40, 40);
const TEXT: RGBColor = RGBColor(20, 20, 20);

fn font(size: u32) -> TextStyle<'static> {
    ("sans-serif", size).into_font().color(&TEXT)
}

/// Lower edge (µs) of log bin `b`.
fn bin_edge(b: usize) -> f64 {
    10f64.powf(b as f64 / BINS_PER_DECADE as f64)
}

fn bin_of(us: f64) -> usize {
    let bins = DECADES * BINS_PER_DECADE;
    if us <= 1.0 {
        return 0;
    }
    ((us.log10() * BINS_PER_DECADE as f64) as usize).min(bins - 1)
}

/// Counts per log bin of a histogram of nanoseconds (the shortest bin holds everything
/// below 1 µs, the longest everything above 100 ms).
fn bin_counts(h: &Histogram<u64>) -> Vec<u64> {
    let mut counts = vec![0u64; DECADES * BINS_PER_DECADE];
    for v in h.iter_recorded() {
        counts[bin_of(v.value_iterated_to() as f64 / 1e3)] += v.count_at_value();
    }
    counts
}

fn fmt_us(us: f64) -> String {
    if us >= 1000.0 {
        format!("{:.1} ms", us / 1000.0)
    } else {
        format!("{us:.1} µs")
    }
}

fn time_label(us: f64) -> String {
    if us >= 1000.0 {
        format!("{:.0} ms", us / 1000.0)
    } else {
        format!("{us:.0} µs")
    }
}

fn row(
    area: &DrawingArea<Canvas, Shift>,
    name: &str,
    h: &Histogram<u64>,
    last: bool,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<_>| e.to_string();
    let p = percentiles_of(h);
    let label = if p.count == 0 {
        format!("{name}: no samples")
    } else {
        format!(
            "{name}:  p50 {}   p95 {}   p99 {}   max {}   ({} frames)",
            fmt_us(p.p50_us),
            fmt_us(p.p95_us),
            fmt_us(p.p99_us),
            fmt_us(p.max_us),
            p.count
        )
    };
    area.draw(&Text::new(label, (LEFT as i32, 4), font(16)))
        .map_err(e)?;
    let decades: Vec<f64> = (0..=DECADES).map(|d| 10f64.powi(d as i32)).collect();
    let mut chart = ChartBuilder::on(area)
        .margin_top(26)
        .margin_left(LEFT)
        .margin_right(RIGHT)
        .margin_bottom(4)
        .x_label_area_size(if last { AXIS_H } else { 0 })
        .build_cartesian_2d(
            (1.0..10f64.powi(DECADES as i32))
                .log_scale()
                .with_key_points(decades),
            0.0..1.05,
        )
        .map_err(e)?;
    let fmt = |v: &f64| time_label(*v);
    let mut mesh = chart.configure_mesh();
    mesh.disable_y_mesh()
        .y_labels(0)
        .bold_line_style(RGBColor(200, 200, 200))
        .axis_style(RGBColor(0, 0, 0))
        .label_style(font(15))
        .x_label_formatter(&fmt);
    if last {
        mesh.x_desc("latency (log scale; bar height: square root of the frame count)")
            .axis_desc_style(font(15));
    }
    mesh.draw().map_err(e)?;
    let counts = bin_counts(h);
    let top = counts.iter().copied().max().unwrap_or(0).max(1) as f64;
    chart
        .draw_series(
            counts
                .iter()
                .enumerate()
                .filter(|(_, &n)| n > 0)
                .map(|(b, &n)| {
                    let mut r = Rectangle::new(
                        [
                            (bin_edge(b), 0.0),
                            (bin_edge(b + 1), (n as f64 / top).sqrt()),
                        ],
                        BAR.filled(),
                    );
                    r.set_margin(0, 0, 1, 1);
                    r
                }),
        )
        .map_err(e)?;
    if p.count > 0 {
        let x = p.p99_us.clamp(1.0, 10f64.powi(DECADES as i32));
        chart
            .draw_series(std::iter::once(PathElement::new(
                [(x, 0.0), (x, 1.05)],
                P99.stroke_width(2),
            )))
            .map_err(e)?;
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((x, 1.05)) + Text::new("p99", (4, 0), font(14).color(&P99)),
            ))
            .map_err(e)?;
    }
    Ok(())
}

/// The histogram picture of everything `c` collected.
fn draw(c: &LatencyCollector) -> Image {
    let series: Vec<(&str, &Histogram<u64>)> = HOPS
        .iter()
        .copied()
        .zip(c.hops.iter())
        .chain(std::iter::once(("end to end", &c.end_to_end)))
        .collect();
    let h = TITLE_H + ROW_H * series.len() as u32 + AXIS_H;
    plot(W, h, |root| {
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        root.draw(&Text::new(
            "latency per hop (frames after the warm-up)",
            (LEFT as i32, 12),
            font(22),
        ))
        .map_err(|e| e.to_string())?;
        let mut rest = root.split_vertically(TITLE_H).1;
        for (k, (name, hist)) in series.iter().enumerate() {
            let last = k + 1 == series.len();
            let (this, below) = if last {
                (rest.clone(), rest.clone())
            } else {
                rest.split_vertically(ROW_H)
            };
            row(&this, name, hist, last)?;
            rest = below;
        }
        Ok(())
    })
}

/// Writes the histogram PNG of everything `c` collected.
pub fn write_histogram(c: &LatencyCollector, path: &Path) -> std::io::Result<()> {
    crate::render::write_png(path, &draw(c)).map_err(std::io::Error::other)
}

#[cfg(test)]
mod tests {
    use super::super::latency::{histogram, record};
    use super::*;

    #[test]
    fn the_histogram_is_a_png_with_one_row_per_hop_and_the_p99_in_red() {
        let mut c = LatencyCollector::default();
        for i in 0..500u64 {
            let v = 2_000 + (i * 7919) % 40_000; // 2..42 µs
            c.hops.iter_mut().for_each(|h| record(h, v));
            record(&mut c.end_to_end, v * 100);
        }
        let dir = tempfile::tempdir().unwrap();
        let path = std::env::var("TRYON_PLOT_OUT")
            .map(|d| std::path::PathBuf::from(d).join("latency.png"))
            .unwrap_or_else(|_| dir.path().join("h.png"));
        write_histogram(&c, &path).unwrap();
        let img = crate::render::read_png(&path).unwrap();
        assert_eq!((img.width, img.height), (W, TITLE_H + 6 * ROW_H + AXIS_H));
        let has = |y0: u32, y1: u32, c: RGBColor| {
            (y0..y1).any(|y| (0..W).any(|x| img.pixel(x, y)[..3] == [c.0, c.1, c.2]))
        };
        for k in 0..6 {
            let (y0, y1) = (TITLE_H + k * ROW_H, TITLE_H + (k + 1) * ROW_H);
            assert!(has(y0, y1, P99) && has(y0, y1, BAR), "row {k}");
        }
        // The bars sit where the samples are: 2..42 µs in the hops, 0.2..4.2 ms end to end.
        let x_of = |us: f64| LEFT as f64 + (W - LEFT - RIGHT) as f64 * us.log10() / 5.0;
        let mid = TITLE_H + ROW_H / 2 + 12;
        let blue_x: Vec<u32> = (0..W)
            .filter(|&x| img.pixel(x, mid)[..3] == [BAR.0, BAR.1, BAR.2])
            .collect();
        let (lo, hi) = (blue_x[0] as f64, *blue_x.last().unwrap() as f64);
        assert!(lo > x_of(1.5) && hi < x_of(50.0), "bars at x {lo}..{hi}");
    }

    #[test]
    fn the_bins_count_every_recorded_frame_and_clamp_the_ends() {
        let mut h = histogram();
        for ns in [10, 500, 3_000, 3_000, 2_000_000_000] {
            record(&mut h, ns);
        }
        let counts = bin_counts(&h);
        assert_eq!(counts.iter().sum::<u64>(), 5);
        assert_eq!(counts[0], 2, "below 1 µs");
        assert_eq!(counts[bin_of(3.0)], 2);
        assert_eq!(*counts.last().unwrap(), 1, "above 100 ms");
    }
}
