//! The benchmark plots, drawn with `plotters` into an RGBA [`Image`]: the Pareto plot of
//! error against run time (log-log) and horizontal bar charts. Text is Ubuntu Light, the
//! printed values Hack (`render::plotting`).

use plotters::prelude::*;

use crate::render::plotting::plot;
use crate::render::Image;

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

const TEXT: RGBColor = RGBColor(20, 20, 20);
const NOTE: RGBColor = RGBColor(90, 90, 90);

fn colour(series: usize) -> RGBColor {
    let [r, g, b] = COLOURS[series.min(COLOURS.len() - 1)];
    RGBColor(r, g, b)
}

fn font(size: u32) -> TextStyle<'static> {
    ("sans-serif", size).into_font().color(&TEXT)
}

fn decade_label(v: f64) -> String {
    if v >= 1.0 {
        format!("{v:.0}")
    } else {
        // 0.1, 0.02, ...: as many decimals as the value needs, no float noise.
        let d = (-v.log10().floor()) as usize;
        format!("{v:.d$}")
    }
}

/// Decades `lo..=hi` (powers of ten): the bold points are the decades, and 2 and 5 in
/// between when the axis spans at most two decades; the light points are 2..9 × each.
fn log_ticks(lo: i32, hi: i32) -> (Vec<f64>, Vec<f64>) {
    let few = hi - lo <= 2;
    let (mut bold, mut light) = (Vec::new(), Vec::new());
    for d in lo..=hi {
        for m in 1..10 {
            let v = m as f64 * 10f64.powi(d);
            if d == hi && m > 1 {
                break;
            }
            if m == 1 || (few && (m == 2 || m == 5)) {
                bold.push(v);
            } else {
                light.push(v);
            }
        }
    }
    (bold, light)
}

/// Decade exponents around the positive values `v` (a 1.6× margin), at least one decade.
fn decades(v: impl Iterator<Item = f64> + Clone) -> (i32, i32) {
    let lo = v.clone().fold(f64::MAX, f64::min);
    let hi = v.fold(f64::MIN, f64::max);
    if lo > hi {
        return (0, 1);
    }
    let (a, b) = (
        (lo / 1.6).log10().floor() as i32,
        (hi * 1.6).log10().ceil() as i32,
    );
    (a, b.max(a + 1))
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
    let ok: Vec<&Point> = points
        .iter()
        .filter(|p| p.x > 0.0 && p.y > 0.0 && p.x.is_finite() && p.y.is_finite())
        .collect();
    let (x0, x1) = decades(ok.iter().map(|p| p.x));
    let (y0, y1) = decades(ok.iter().map(|p| p.y));
    plot(960, 640, |root| {
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (plot, foot) = root.split_vertically(640 - 30);
        let (xb, xl) = log_ticks(x0, x1);
        let (yb, yl) = log_ticks(y0, y1);
        let xr = (10f64.powi(x0)..10f64.powi(x1))
            .log_scale()
            .with_key_points(xb)
            .with_light_points(xl);
        let yr = (10f64.powi(y0)..10f64.powi(y1))
            .log_scale()
            .with_key_points(yb)
            .with_light_points(yl);
        let mut chart = ChartBuilder::on(&plot)
            .caption(title, font(26))
            .margin(16)
            .x_label_area_size(56)
            .y_label_area_size(76)
            .build_cartesian_2d(xr, yr)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style(font(16))
            .axis_desc_style(font(18))
            .x_label_formatter(&|v| decade_label(*v))
            .y_label_formatter(&|v| decade_label(*v))
            .bold_line_style(RGBColor(190, 190, 190))
            .light_line_style(RGBColor(232, 232, 232))
            .axis_style(RGBColor(40, 40, 40).stroke_width(2))
            .draw()
            .map_err(|e| e.to_string())?;
        let mut front: Vec<&&Point> = ok.iter().filter(|p| p.front).collect();
        front.sort_by(|a, b| a.x.total_cmp(&b.x));
        if front.len() > 1 {
            chart
                .draw_series(LineSeries::new(
                    front.iter().map(|p| (p.x, p.y)),
                    RGBColor(150, 150, 150).stroke_width(2),
                ))
                .map_err(|e| e.to_string())?
                .label("Pareto front")
                .legend(|(x, y)| {
                    PathElement::new(
                        [(x - 8, y), (x + 8, y)],
                        RGBColor(150, 150, 150).stroke_width(2),
                    )
                });
        }
        for (k, name) in legend.iter().enumerate() {
            let c = colour(k);
            let mine = ok.iter().filter(|p| p.series.min(COLOURS.len() - 1) == k);
            chart
                .draw_series(mine.map(|p| {
                    EmptyElement::at((p.x, p.y))
                        + Circle::new((0, 0), if p.front { 6 } else { 4 }, c.filled())
                        + Text::new(p.label.clone(), (8, -16), font(13).color(&c))
                }))
                .map_err(|e| e.to_string())?
                .label(*name)
                .legend(move |(x, y)| Circle::new((x, y), 5, c.filled()));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.9))
            .border_style(RGBColor(160, 160, 160))
            .label_font(font(15))
            .draw()
            .map_err(|e| e.to_string())?;
        foot.draw(&Text::new(footnote, (16, 4), font(14).color(&NOTE)))
            .map_err(|e| e.to_string())?;
        Ok(())
    })
}

/// Horizontal bars (value ≥ 0), one per label in the given order top to bottom, with the
/// value printed after the bar.
pub fn bars(title: &str, unit: &str, items: &[(String, f64, usize)]) -> Image {
    let n = items.len().max(1) as u32;
    let (w, h) = (960u32, 110 + 24 * n);
    let max = items.iter().map(|i| i.1).fold(0.0f64, f64::max).max(1e-12);
    plot(w, h, |root| {
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        // The label area as wide as the longest label needs.
        let label_w = items
            .iter()
            .map(|i| root.estimate_text_size(&i.0, &font(14)).map_or(0, |s| s.0))
            .max()
            .unwrap_or(0)
            + 16;
        let rows = items.len() as u32;
        let mut chart = ChartBuilder::on(root)
            .caption(title, font(24))
            .margin(14)
            .margin_right(24)
            .x_label_area_size(40)
            .y_label_area_size(label_w.clamp(60, 480))
            // Room after the longest bar for its value.
            .build_cartesian_2d(0.0..max * 1.22, (0..rows.max(1)).into_segmented())
            .map_err(|e| e.to_string())?;
        // Row k of the chart (bottom up) holds item rows-1-k, so the first is at the top.
        let label_of = |v: &SegmentValue<u32>| match v {
            SegmentValue::CenterOf(k) if *k < rows => items[(rows - 1 - k) as usize].0.clone(),
            _ => String::new(),
        };
        chart
            .configure_mesh()
            .disable_y_mesh()
            .y_labels(rows.max(1) as usize)
            .y_label_formatter(&label_of)
            .x_desc(unit)
            .label_style(font(14))
            .axis_desc_style(font(15))
            .bold_line_style(RGBColor(215, 215, 215))
            .light_line_style(RGBColor(240, 240, 240))
            .draw()
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(items.iter().enumerate().map(|(i, (_, v, s))| {
                let k = rows - 1 - i as u32;
                let mut bar = Rectangle::new(
                    [
                        (0.0, SegmentValue::Exact(k)),
                        (v.max(0.0), SegmentValue::Exact(k + 1)),
                    ],
                    colour(*s).filled(),
                );
                bar.set_margin(3, 3, 0, 0);
                bar
            }))
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(items.iter().enumerate().map(|(i, (_, v, _))| {
                let k = rows - 1 - i as u32;
                EmptyElement::at((v.max(0.0), SegmentValue::CenterOf(k)))
                    + Text::new(
                        format!("{v:.3} {unit}"),
                        (6, -7),
                        ("monospace", 13).into_font().color(&TEXT),
                    )
            }))
            .map_err(|e| e.to_string())?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn non_white(img: &Image) -> usize {
        img.rgba
            .chunks(4)
            .filter(|p| p[..3] != [255, 255, 255])
            .count()
    }

    fn has_colour(img: &Image, c: [u8; 3]) -> bool {
        img.rgba.chunks(4).any(|p| p[..3] == c)
    }

    #[test]
    fn decade_labels_print_the_value_without_float_noise() {
        assert_eq!(decade_label(100.0), "100");
        assert_eq!(decade_label(1.0), "1");
        assert_eq!(decade_label(0.1), "0.1");
        assert_eq!(decade_label(0.02), "0.02");
        assert_eq!(decade_label(5e-3), "0.005");
    }

    #[test]
    fn a_short_log_axis_has_two_and_five_as_bold_ticks_and_a_long_one_only_decades() {
        let (bold, light) = log_ticks(0, 1);
        assert_eq!(bold, [1.0, 2.0, 5.0, 10.0]);
        assert_eq!(light.len(), 6);
        let (bold, _) = log_ticks(-1, 3);
        assert_eq!(bold, [0.1, 1.0, 10.0, 100.0, 1000.0]);
    }

    #[test]
    fn the_scatter_plot_draws_every_series_in_its_colour_and_writes_a_png() {
        let pts: Vec<Point> = [
            (0.5, 3.0, 0, true),
            (2.0, 1.0, 0, true),
            (8.0, 0.2, 1, false),
        ]
        .iter()
        .map(|&(x, y, series, front)| Point {
            x,
            y,
            label: format!("run {x}"),
            series,
            front,
        })
        .chain(std::iter::once(Point {
            x: 1.0,
            y: 0.0, // left out: a log axis has no zero
            label: "zero".into(),
            series: 2,
            front: false,
        }))
        .collect();
        let img = scatter_loglog(
            "error against run time",
            "ms per frame",
            "RMS error, mm",
            &pts,
            &["tryon", "peer", "reference"],
            "not drawn (zero error): zero",
        );
        assert_eq!((img.width, img.height), (960, 640));
        assert!(has_colour(&img, COLOURS[0]) && has_colour(&img, COLOURS[1]));
        assert!(non_white(&img) > 20_000, "{} pixels drawn", non_white(&img));
        let dir = tempfile::tempdir().unwrap();
        let path = std::env::var("TRYON_PLOT_OUT")
            .map(|d| std::path::PathBuf::from(d).join("scatter.png"))
            .unwrap_or_else(|_| dir.path().join("scatter.png"));
        crate::render::write_png(&path, &img).unwrap();
        assert_eq!(crate::render::read_png(&path).unwrap(), img);
    }

    #[test]
    fn bars_are_as_long_as_their_values_in_their_series_colours() {
        let items = vec![
            ("pass control".to_string(), 10.0, 2),
            ("FAIL drop".to_string(), 5.0, 1),
        ];
        let img = bars("peak kinetic energy", "mJ", &items);
        assert_eq!((img.width, img.height), (960, 110 + 48));
        let run = |c: [u8; 3]| {
            (0..img.height)
                .map(|y| {
                    (0..img.width)
                        .filter(|&x| img.pixel(x, y)[..3] == c)
                        .count()
                })
                .max()
                .unwrap()
        };
        let (long, short) = (run(COLOURS[2]), run(COLOURS[1]));
        assert!(long > 300, "{long}");
        let ratio = short as f64 / long as f64;
        assert!((ratio - 0.5).abs() < 0.02, "{short} / {long}");
        if let Ok(d) = std::env::var("TRYON_PLOT_OUT") {
            crate::render::write_png(&std::path::Path::new(&d).join("bars.png"), &img).unwrap();
        }
    }
}
