//! The benchmark plots, drawn with `plotters` into an RGBA [`Image`]: the Pareto plot of
//! error against run time (log-log) and horizontal bar charts. Text is Ubuntu Light, the
//! printed values Hack (`render::plotting`).

use plotters::prelude::*;

use crate::render::plotting::plot;
use crate::render::text::Face;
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

/// The values 1, 2 and 5 × 10ⁿ around `lo..hi`: the round numbers of a log axis.
fn round_values(lo: f64, hi: f64) -> impl Iterator<Item = f64> {
    let (a, b) = (lo.log10().floor() as i32 - 1, hi.log10().ceil() as i32 + 1);
    (a..=b).flat_map(|d| [1.0, 2.0, 5.0].map(|m| m * 10f64.powi(d)))
}

/// Axis bounds around the positive values `v`: the round values (1, 2, 5 × 10ⁿ) just past
/// a 1.25× margin on each side, so the points neither touch the frame nor sit in a corner
/// of empty decades. (1, 10) when there are none.
fn log_bounds(v: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let lo = v.clone().fold(f64::MAX, f64::min);
    let hi = v.fold(f64::MIN, f64::max);
    if lo > hi {
        return (1.0, 10.0);
    }
    let a = round_values(lo, hi)
        .filter(|&r| r <= lo / 1.25)
        .fold(f64::MIN, f64::max);
    let b = round_values(lo, hi)
        .filter(|&r| r >= hi * 1.25)
        .fold(f64::MAX, f64::min);
    (a, b)
}

fn same(a: f64, b: f64) -> bool {
    (a / b - 1.0).abs() < 1e-9
}

/// Ticks of a log axis over `lo..=hi`: labelled (bold) at every round value when it spans
/// at most 2.5 decades, else at the decades and the two ends; light lines at 1..9 × 10ⁿ.
fn log_ticks(lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
    let inside = |v: f64| v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9);
    let few = (hi / lo).log10() <= 2.5;
    let decade = |v: f64| same(v, 10f64.powf(v.log10().round()));
    let mut bold: Vec<f64> = round_values(lo, hi)
        .filter(|&v| inside(v) && (few || decade(v)))
        .collect();
    for end in [lo, hi] {
        if !bold.iter().any(|&b| same(b, end)) {
            bold.push(end);
        }
    }
    bold.sort_by(f64::total_cmp);
    let (a, b) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let light = (a..=b)
        .flat_map(|d| (1..10).map(move |m| m as f64 * 10f64.powi(d)))
        .filter(|&v| inside(v) && !bold.iter().any(|&b| same(b, v)))
        .collect();
    (bold, light)
}

/// Where each point's label goes, as an offset from the point (pixels): the first of a few
/// spots around it whose box overlaps neither a label placed before nor a point, else the
/// spot overlapping least. `points` are (x, y, label width); labels are `h` high; `avoid`
/// are boxes (x, y, w, h) already drawn on, such as the legend.
fn place_labels(points: &[(i32, i32, i32)], h: i32, avoid: &[[i32; 4]]) -> Vec<(i32, i32)> {
    let overlap = |a: [i32; 4], b: [i32; 4]| {
        let w = (a[0] + a[2]).min(b[0] + b[2]) - a[0].max(b[0]);
        let v = (a[1] + a[3]).min(b[1] + b[3]) - a[1].max(b[1]);
        w.max(0) * v.max(0)
    };
    let mut taken: Vec<[i32; 4]> = points
        .iter()
        .map(|&(x, y, _)| [x - 7, y - 7, 14, 14])
        .chain(avoid.iter().copied())
        .collect();
    let mut out = Vec::new();
    for &(x, y, w) in points {
        let spots = [
            (8, -h - 2),
            (8, 2),
            (-8 - w, -h - 2),
            (-8 - w, 2),
            (8, -2 * h - 4),
            (8, h + 4),
            (-8 - w, -2 * h - 4),
            (-8 - w, h + 4),
        ];
        let cost = |&(dx, dy): &(i32, i32)| {
            let b = [x + dx, y + dy, w, h];
            taken.iter().map(|&t| overlap(b, t)).sum::<i32>()
        };
        let best = spots
            .iter()
            .copied()
            .find(|s| cost(s) == 0)
            .or_else(|| spots.iter().copied().min_by_key(cost))
            .expect("there are spots");
        taken.push([x + best.0, y + best.1, w, h]);
        out.push(best);
    }
    out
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
    let (x0, x1) = log_bounds(ok.iter().map(|p| p.x));
    let (y0, y1) = log_bounds(ok.iter().map(|p| p.y));
    plot(960, 640, |root| {
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (plot, foot) = root.split_vertically(640 - 30);
        let (xb, xl) = log_ticks(x0, x1);
        let (yb, yl) = log_ticks(y0, y1);
        let xr = (x0..x1)
            .log_scale()
            .with_key_points(xb)
            .with_light_points(xl);
        let yr = (y0..y1)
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
                .draw_series(
                    mine.map(|p| Circle::new((p.x, p.y), if p.front { 6 } else { 4 }, c.filled())),
                )
                .map_err(|e| e.to_string())?
                .label(*name)
                .legend(move |(x, y)| Circle::new((x, y), 5, c.filled()));
        }
        // Labels after every point, placed so that points close together keep readable
        // labels.
        const LABEL_PX: u32 = 13;
        let at: Vec<(i32, i32, i32)> = ok
            .iter()
            .map(|p| {
                let (x, y) = chart.backend_coord(&(p.x, p.y));
                let w = Face::Sans.width(&p.label, LABEL_PX as f32).ceil() as i32;
                (x, y, w)
            })
            .collect();
        // The legend goes in the corner with the fewest points under it (its box is
        // estimated here: plotters lays it out only when drawing it).
        let (lw, lh) = (
            ["Pareto front"]
                .iter()
                .chain(legend)
                .map(|l| Face::Sans.width(l, 15.0))
                .fold(0.0, f32::max) as i32
                + 60,
            20 * (legend.len() as i32 + 1) + 30,
        );
        let (xs, ys) = chart.plotting_area().get_pixel_range();
        let (left, right) = (xs.start + 5, xs.end - lw - 5);
        let (top, bottom) = (ys.start + 5, ys.end - lh - 5);
        let (legend_at, legend_box) = [
            (SeriesLabelPosition::UpperRight, [right, top, lw, lh]),
            (SeriesLabelPosition::LowerLeft, [left, bottom, lw, lh]),
            (SeriesLabelPosition::LowerRight, [right, bottom, lw, lh]),
            (SeriesLabelPosition::UpperLeft, [left, top, lw, lh]),
        ]
        .into_iter()
        .min_by_key(|(_, b)| {
            at.iter()
                .filter(|&&(x, y, _)| {
                    x + 7 >= b[0] && x - 7 <= b[0] + b[2] && y + 7 >= b[1] && y - 7 <= b[1] + b[3]
                })
                .count()
        })
        .expect("four corners");
        let spots = place_labels(&at, LABEL_PX as i32, &[legend_box]);
        let palette: Vec<RGBColor> = (0..COLOURS.len()).map(colour).collect();
        chart
            .draw_series(ok.iter().zip(spots).map(|(p, d)| {
                let c = &palette[p.series.min(COLOURS.len() - 1)];
                EmptyElement::at((p.x, p.y))
                    + Text::new(p.label.clone(), d, font(LABEL_PX).color(c))
            }))
            .map_err(|e| e.to_string())?;
        chart
            .configure_series_labels()
            .position(legend_at)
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

/// A linear axis' tick value without trailing zeros: "10000", "2.5", "0.25".
fn tick_label(v: f64) -> String {
    let s = format!("{v:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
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
            // An integer range's end is one of its values: 0..rows-1 is `rows` segments.
            .build_cartesian_2d(
                0.0..max * 1.22,
                (0..rows.saturating_sub(1)).into_segmented(),
            )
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
            .x_label_formatter(&|v| tick_label(*v))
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
    fn tick_labels_drop_trailing_zeros() {
        assert_eq!(tick_label(10000.0), "10000");
        assert_eq!(tick_label(2.5), "2.5");
        assert_eq!(tick_label(0.25), "0.25");
        assert_eq!(tick_label(0.0), "0");
    }

    #[test]
    fn log_bounds_are_round_values_just_past_the_data() {
        assert_eq!(log_bounds([35.0, 79.0].into_iter()), (20.0, 100.0));
        assert_eq!(log_bounds([1.1, 46.0].into_iter()), (0.5, 100.0));
        assert_eq!(log_bounds(std::iter::empty()), (1.0, 10.0));
    }

    #[test]
    fn a_short_log_axis_labels_one_two_five_and_a_long_one_the_decades_and_ends() {
        let (bold, light) = log_ticks(20.0, 100.0);
        assert_eq!(bold, [20.0, 50.0, 100.0]);
        assert_eq!(light, [30.0, 40.0, 60.0, 70.0, 80.0, 90.0]);
        let (bold, _) = log_ticks(0.5, 2000.0);
        assert_eq!(bold, [0.5, 1.0, 10.0, 100.0, 1000.0, 2000.0]);
    }

    #[test]
    fn labels_of_points_close_together_are_placed_apart_and_off_the_legend() {
        let pts = [(100, 100, 60), (104, 101, 60), (98, 103, 60)];
        let spots = place_labels(&pts, 13, &[[150, 80, 50, 50]]);
        let mut boxes: Vec<[i32; 4]> = pts
            .iter()
            .zip(&spots)
            .map(|(&(x, y, w), &(dx, dy))| [x + dx, y + dy, w, 13])
            .collect();
        boxes.push([150, 80, 50, 50]); // something drawn there before
        for (i, a) in boxes.iter().enumerate() {
            for b in &boxes[i + 1..] {
                let apart = a[0] + a[2] <= b[0]
                    || b[0] + b[2] <= a[0]
                    || a[1] + a[3] <= b[1]
                    || b[1] + b[3] <= a[1];
                assert!(apart, "{a:?} and {b:?} overlap");
            }
        }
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
