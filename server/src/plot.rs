//! PNG figures in the papers' style with plotters: curves per iteration, image trajectories,
//! the camera's 3-D trajectory and robustness envelopes, as PNG bytes (files for `reproduce`, responses for the web page).
//! Text uses the embedded DejaVu Sans (no system fonts needed).

use plotters::coord::Shift;
use plotters::prelude::*;
use std::sync::Once;

const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
const SIZE: (u32, u32) = (640, 420);
const COLOURS: [RGBColor; 6] = [
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
];

type Result<T> = std::result::Result<T, Box<dyn std::error::Error>>;

fn font() -> Result<()> {
    static REGISTER: Once = Once::new();
    let mut ok = true;
    REGISTER.call_once(|| ok = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_ok());
    if ok {
        Ok(())
    } else {
        Err("cannot load the embedded font".into())
    }
}

/// Draws a figure into an RGB buffer and encodes it as PNG.
fn png(draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<()>) -> Result<Vec<u8>> {
    font()?;
    let mut rgb = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area();
        root.fill(&WHITE)?;
        draw(&root)?;
        root.present()?;
    }
    let mut out = Vec::new();
    image::ImageEncoder::write_image(
        image::codecs::png::PngEncoder::new(&mut out),
        &rgb,
        SIZE.0,
        SIZE.1,
        image::ColorType::Rgb8,
    )?;
    Ok(out)
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-9);
    (lo - pad, hi + pad)
}

/// Curves against the iteration number, one colour per series (e.g. the six components of v).
pub fn curves(title: &str, y_label: &str, series: &[(String, Vec<f64>)], log: bool) -> Result<Vec<u8>> {
    png(|root| {
        let n = series.iter().map(|(_, v)| v.len()).max().unwrap_or(1).max(2);
        let value = |v: f64| if log { v.max(1e-12).log10() } else { v };
        let (lo, hi) = range(series.iter().flat_map(|(_, v)| v.iter().map(|x| value(*x))));
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(34)
            .y_label_area_size(56)
            .build_cartesian_2d(0f64..(n - 1) as f64, lo..hi)?;
        chart
            .configure_mesh()
            .x_desc("iteration")
            .y_desc(if log {
                format!("log10 {y_label}")
            } else {
                y_label.to_string()
            })
            .light_line_style(WHITE.mix(0.0))
            .draw()?;
        for (k, (name, v)) in series.iter().enumerate() {
            let colour = COLOURS[k % COLOURS.len()];
            chart
                .draw_series(LineSeries::new(
                    v.iter().enumerate().map(|(i, x)| (i as f64, value(*x))),
                    colour.stroke_width(2),
                ))?
                .label(name.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()?;
        Ok(())
    })
}

/// The target's points in the image (pixels, v downwards), one track per point and run.
pub fn image_tracks(title: &str, size: (f64, f64), runs: &[(String, Vec<Vec<[f64; 2]>>)]) -> Result<Vec<u8>> {
    png(|root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(34)
            .y_label_area_size(48)
            .build_cartesian_2d(0f64..size.0, size.1..0f64)?;
        chart.configure_mesh().x_desc("u (px)").y_desc("v (px)").draw()?;
        for (k, (name, tracks)) in runs.iter().enumerate() {
            let colour = COLOURS[k % COLOURS.len()];
            for (i, track) in tracks.iter().enumerate() {
                let line = chart.draw_series(LineSeries::new(
                    track.iter().map(|p| (p[0], p[1])),
                    colour.stroke_width(2),
                ))?;
                if i == 0 {
                    line.label(name.as_str())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
                }
                if let (Some(a), Some(b)) = (track.first(), track.last()) {
                    chart.draw_series([Circle::new((a[0], a[1]), 4, colour.filled())])?;
                    chart.draw_series([Cross::new((b[0], b[1]), 5, BLACK.stroke_width(2))])?;
                }
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
        Ok(())
    })
}

/// The camera centre's trajectory in the desired camera frame (m), one curve per run; a dot at
/// the start, a cross at the desired pose (the origin).
pub fn trajectory(title: &str, runs: &[(String, Vec<[f64; 3]>)]) -> Result<Vec<u8>> {
    png(|root| {
        let all = || {
            runs.iter()
                .flat_map(|(_, p)| p.iter())
                .chain(std::iter::once(&[0.0; 3]))
        };
        let (x0, x1) = range(all().map(|p| p[0]));
        let (y0, y1) = range(all().map(|p| p[1]));
        let (z0, z1) = range(all().map(|p| p[2]));
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .build_cartesian_3d(x0..x1, z0..z1, y0..y1)?;
        chart.with_projection(|mut p| {
            p.pitch = 0.45;
            p.yaw = 0.6;
            p.scale = 0.8;
            p.into_matrix()
        });
        chart
            .configure_axes()
            .light_grid_style(BLACK.mix(0.1))
            .max_light_lines(3)
            .draw()?;
        for (k, (name, points)) in runs.iter().enumerate() {
            let colour = COLOURS[k % COLOURS.len()];
            chart
                .draw_series(LineSeries::new(
                    points.iter().map(|p| (p[0], p[2], p[1])),
                    colour.stroke_width(2),
                ))?
                .label(name.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
            if let Some(a) = points.first() {
                chart.draw_series([Circle::new((a[0], a[2], a[1]), 4, colour.filled())])?;
            }
        }
        chart.draw_series([Cross::new((0.0, 0.0, 0.0), 6, BLACK.stroke_width(2))])?;
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
        Ok(())
    })
}

/// Grouped bars: one group per category (labelled under it), one colour per series, the values
/// rates between 0 and 1 (the legend above them).
pub fn bars(title: &str, y_label: &str, categories: &[String], series: &[(String, Vec<f64>)]) -> Result<Vec<u8>> {
    png(|root| {
        let n = categories.len().max(1) as f64;
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 16))
            .margin(12)
            .x_label_area_size(10)
            .y_label_area_size(56)
            .build_cartesian_2d(0f64..n, -0.1f64..1.3)?;
        chart
            .configure_mesh()
            .y_desc(y_label)
            .x_label_formatter(&|_| String::new())
            .disable_x_mesh()
            .light_line_style(WHITE.mix(0.0))
            .draw()?;
        // The categories under their groups, inside the plot: a plotters axis labels numbers.
        chart.draw_series(categories.iter().enumerate().map(|(i, c)| {
            let style = ("sans-serif", 13)
                .into_font()
                .color(&BLACK)
                .pos(plotters::style::text_anchor::Pos::new(
                    plotters::style::text_anchor::HPos::Center,
                    plotters::style::text_anchor::VPos::Center,
                ));
            Text::new(c.clone(), (i as f64 + 0.5, -0.05), style)
        }))?;
        chart.draw_series([PathElement::new(vec![(0.0, 0.0), (n, 0.0)], BLACK)])?;
        let width = 0.8 / series.len().max(1) as f64;
        for (k, (name, values)) in series.iter().enumerate() {
            let colour = COLOURS[k % COLOURS.len()];
            let left = |i: usize| i as f64 + 0.1 + k as f64 * width;
            chart
                .draw_series(
                    values
                        .iter()
                        .enumerate()
                        .map(|(i, v)| Rectangle::new([(left(i), 0.0), (left(i) + width, *v)], colour.filled())),
                )?
                .label(name.as_str())
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], colour.filled()));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()?;
        Ok(())
    })
}

/// Success rate against an error's magnitude, one curve per controller, with the 90% line an
/// envelope is read at. With `highlight`, that controller is drawn bold in colour and the others
/// thin in grey; else each has a colour, and the legend names the first twelve.
pub fn envelope(
    title: &str,
    x_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
    kept: f64,
    highlight: Option<&str>,
) -> Result<Vec<u8>> {
    png(|root| {
        let (lo, hi) = range(series.iter().flat_map(|(_, v)| v.iter().map(|p| p.0)));
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 16))
            .margin(12)
            .x_label_area_size(34)
            .y_label_area_size(56)
            .build_cartesian_2d(lo..hi, -0.02f64..1.05)?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc("success rate")
            .light_line_style(WHITE.mix(0.0))
            .draw()?;
        let grey = RGBColor(190, 194, 202);
        chart.draw_series(DashedLineSeries::new(
            [(lo, kept), (hi, kept)],
            6,
            4,
            BLACK.stroke_width(1),
        ))?;
        // The highlighted curve last, over the others.
        let mut order: Vec<usize> = (0..series.len()).collect();
        order.sort_by_key(|&i| highlight == Some(series[i].0.as_str()));
        let mut named = 0;
        for (k, i) in order.into_iter().enumerate() {
            let (name, points) = &series[i];
            let (colour, width, label) = match highlight {
                Some(h) if h == name => (COLOURS[0], 3, true),
                Some(_) => (grey, 1, false),
                None => (COLOURS[k % COLOURS.len()], 2, named < 12),
            };
            let drawn =
                chart.draw_series(LineSeries::new(points.iter().copied(), colour.stroke_width(width)).point_size(2))?;
            if label {
                named += 1;
                drawn
                    .label(name.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
            }
        }
        if named > 0 {
            chart
                .configure_series_labels()
                .label_font(("sans-serif", 11))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .position(SeriesLabelPosition::LowerLeft)
                .draw()?;
        }
        Ok(())
    })
}
