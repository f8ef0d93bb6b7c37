//! `arcgen simulate --plot DIR`: the run's figures, each as PNG and SVG (plotters): tracking
//! error per joint and its norm for the three controllers, torques, the adaptive controller's
//! estimates of the last link's parameters (where the payload sits), and `V(t)` with the
//! torque-prediction error.
//!
//! Layout rules: legends sit outside the data (one strip under the title when every panel has
//! the same curves, else a column beside each panel); axes end on a labelled tick (the time
//! axis labels the run's end); log axes are labelled by decades, or by 1–9 multiples when the
//! data span less than a decade; in the per-joint tracking-error panels the adaptive
//! controller has its own axis on the right, since its error is orders of magnitude below the
//! fixed models'. The PNG text is rasterised here ([`text`]) rather than by plotters.

mod text;

use std::ops::Range;
use std::path::{Path, PathBuf};

use crate::gantt::nice_step;
use arcgen_controller::atomic_file::write_atomically;
use arcgen_controller::inertia::{PARAM_NAMES, PARAMS_PER_LINK};
use arcgen_controller::simulate::Trace;
use plotters::coord::Shift;
use plotters::coord::ranged1d::{KeyPointHint, NoDefaultFormatting, Ranged, ValueFormatter};
use plotters::prelude::*;

/// Why the plots could not be written.
#[derive(Debug, thiserror::Error)]
#[error("{file}: cannot write plot: {reason}")]
pub struct PlotError {
    /// The file or folder.
    file: String,
    /// What failed.
    reason: String,
}

/// One curve: label, samples (one per trace time), colour, dashed.
type Curve = (String, Vec<f64>, RGBColor, bool);

/// Colours of the three controllers, in [`Trace::controllers`] order.
const CONTROLLER_COLOURS: [RGBColor; 3] = [RGBColor(31, 119, 180), RGBColor(214, 39, 40), RGBColor(44, 160, 44)];

/// Image size of every figure (pixels).
const SIZE: (u32, u32) = (1400, 900);

/// Width of the legend column beside a panel whose curves are its own (pixels).
const LEGEND_WIDTH: u32 = 150;

/// One panel of a figure.
struct Panel {
    title: String,
    /// The y axis' description.
    unit: String,
    log: bool,
    curves: Vec<Curve>,
    /// Curves on their own axis on the right, with that axis' description.
    right: Option<(String, Vec<Curve>)>,
}

impl Panel {
    fn new(title: impl Into<String>, unit: impl Into<String>, log: bool, curves: Vec<Curve>) -> Panel {
        Panel { title: title.into(), unit: unit.into(), log, curves, right: None }
    }

    /// Every curve, left axis first.
    fn all_curves(&self) -> impl Iterator<Item = &Curve> {
        self.curves.iter().chain(self.right.iter().flat_map(|(_, c)| c))
    }
}

/// A figure: file name, title and panels.
struct Figure {
    name: &'static str,
    title: String,
    panels: Vec<Panel>,
}

/// One axis with its ticks: linear or logarithmic, from `lo` to `hi`, each tick labelled.
#[derive(Clone, Debug)]
struct Axis {
    lo: f64,
    hi: f64,
    log: bool,
    /// Labelled ticks (bold grid lines), with their labels.
    ticks: Vec<(f64, String)>,
    /// Unlabelled ticks between them (light grid lines).
    minor: Vec<f64>,
}

impl Axis {
    /// A linear axis over `lo..hi` widened to whole steps of 1, 2 or 5 × 10^k, so both ends
    /// carry a label; at most about `max` labels.
    fn linear(lo: f64, hi: f64, max: usize) -> Axis {
        let (lo, hi) = if lo < hi { (lo, hi) } else { (lo.min(0.0) - 1.0, hi.max(0.0) + 1.0) };
        let step = nice_step(hi - lo, max);
        let (first, last) = ((lo / step + 1e-9).floor() as i64, (hi / step - 1e-9).ceil() as i64);
        let decimals = (-step.log10().floor()).max(0.0) as usize;
        let ticks = (first..=last)
            .map(|k| {
                let v = k as f64 * step;
                (v, format!("{:.*}", decimals, if v == 0.0 { 0.0 } else { v }))
            })
            .collect();
        let minor = (first * 5..=last * 5).map(|k| k as f64 * step / 5.0).collect();
        Axis { lo: first as f64 * step, hi: last as f64 * step, log: false, ticks, minor }
    }

    /// A log axis over `lo..hi` (both positive): whole decades labelled when the data span
    /// one or more, else the multiples 1..9 × 10^k around the data (so a range within one
    /// decade still shows several labels).
    fn log(lo: f64, hi: f64) -> Axis {
        let hi = if hi > 0.0 && hi.is_finite() { hi } else { 1.0 };
        let lo = if lo > 0.0 && lo < hi { lo } else { hi / 10.0 };
        let (a, b) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
        let grid: Vec<f64> = (a..=b).flat_map(|k| (1..=9).map(move |m| f64::from(m) * 10f64.powi(k))).collect();
        if (hi / lo).log10() >= 1.0 {
            let every = ((b - a) as usize).div_ceil(8);
            let ticks = (a..=b)
                .filter(|k| ((k - a) as usize).is_multiple_of(every))
                .map(|k| (10f64.powi(k), tick_label(10f64.powi(k), k)))
                .collect();
            let minor = if every == 1 { grid } else { (a..=b).map(|k| 10f64.powi(k)).collect() };
            return Axis { lo: 10f64.powi(a), hi: 10f64.powi(b), log: true, ticks, minor };
        }
        // Within a decade: evenly spaced values (on the log scale) when they stay positive…
        let step = nice_step(hi - lo, 6);
        let (first, last) = ((lo / step + 1e-9).floor() as i64, (hi / step - 1e-9).ceil() as i64);
        if first >= 1 {
            let decimals = (-step.log10().floor()).max(0.0) as usize;
            let ticks =
                (first..=last).map(|k| (k as f64 * step, format!("{:.*}", decimals, k as f64 * step))).collect();
            let minor = (first * 5..=last * 5).map(|k| k as f64 * step / 5.0).collect();
            return Axis { lo: first as f64 * step, hi: last as f64 * step, log: true, ticks, minor };
        }
        // … else the points m × 10^k that bracket the data, every one labelled while there
        // are few, else 1, 2 and 5.
        let start = grid.iter().rposition(|&g| g <= lo * (1.0 + 1e-12)).unwrap_or(0);
        let end = grid.iter().position(|&g| g >= hi * (1.0 - 1e-12)).unwrap_or(grid.len() - 1);
        let inside = &grid[start..=end];
        let label_all = inside.len() <= 8;
        let ticks = inside
            .iter()
            .filter(|&&g| label_all || [1.0, 2.0, 5.0].contains(&(g / 10f64.powf(g.log10().floor())).round()))
            .map(|&g| (g, tick_label(g, g.log10().floor() as i32)))
            .collect();
        Axis { lo: inside[0], hi: inside[inside.len() - 1], log: true, ticks, minor: inside.to_vec() }
    }

    fn scaled(&self, v: f64) -> f64 {
        if self.log { v.max(f64::MIN_POSITIVE).log10() } else { v }
    }
}

/// `m × 10^k` as a tick label: plain decimals from 10⁻³ to 10⁵, else `me±k`.
fn tick_label(v: f64, k: i32) -> String {
    if (-3..=5).contains(&k) {
        format!("{:.*}", (-k).max(0) as usize, v)
    } else {
        format!("{}e{k}", (v / 10f64.powi(k)).round())
    }
}

impl Ranged for Axis {
    type FormatOption = NoDefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let (a, b) = (self.scaled(self.lo), self.scaled(self.hi));
        let t = (self.scaled(*value) - a) / (b - a);
        limit.0 + (t * f64::from(limit.1 - limit.0)).round() as i32
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        // plotters draws every key point it is given, inside the range or not.
        let (a, b) = (self.scaled(self.lo), self.scaled(self.hi));
        let slack = 1e-9 * (b - a).abs();
        let inside = |v: &f64| (a - slack..=b + slack).contains(&self.scaled(*v));
        if hint.weight().allow_light_points() {
            self.minor.iter().copied().filter(inside).collect()
        } else {
            self.ticks.iter().map(|t| t.0).filter(inside).collect()
        }
    }

    fn range(&self) -> Range<f64> {
        self.lo..self.hi
    }
}

impl ValueFormatter<f64> for Axis {
    fn format_ext(&self, value: &f64) -> String {
        self.ticks.iter().find(|t| t.0 == *value).map_or_else(|| format!("{value}"), |t| t.1.clone())
    }
}

/// An 8-bit RGB buffer as PNG bytes.
fn encode_png(rgb: &[u8], (w, h): (u32, u32)) -> Result<Vec<u8>, png::EncodingError> {
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.write_header()?.write_image_data(rgb)?;
    Ok(bytes)
}

/// The controllers' names as a reader knows them.
fn controller_name(name: &str) -> &str {
    match name {
        "adaptive" => "adaptive",
        "pd" => "PD + gravity",
        "computed_torque" => "computed torque",
        other => other,
    }
}

/// Every figure of `trace`.
fn figures(trace: &Trace, robot: &str) -> Vec<Figure> {
    let n = trace.desired.first().map_or(0, Vec::len);
    type Pick<'a> = &'a dyn Fn(&arcgen_controller::simulate::trace::Series, usize) -> Vec<f64>;
    let curves_of = |j: usize, pick: Pick, which: &dyn Fn(usize) -> bool| -> Vec<Curve> {
        trace
            .controllers()
            .iter()
            .zip(CONTROLLER_COLOURS)
            .enumerate()
            .filter(|(c, _)| which(*c))
            .map(|(_, ((name, s), colour))| (controller_name(name).to_string(), pick(s, j), colour, false))
            .collect()
    };
    let error_of: Pick = &|s, j| s.error.iter().map(|e| 1e3 * e[j]).collect();
    let error = (0..n)
        .map(|j| {
            let mut p = Panel::new(
                format!("joint {}", j + 1),
                "PD, computed torque (mrad)",
                false,
                curves_of(j, error_of, &|c| c > 0),
            );
            let mut adaptive = curves_of(j, error_of, &|c| c == 0);
            adaptive.iter_mut().for_each(|c| c.0 += " (right-hand axis)");
            p.right = Some(("adaptive (mrad)".into(), adaptive));
            p
        })
        .collect();
    let norms = trace
        .controllers()
        .iter()
        .zip(CONTROLLER_COLOURS)
        .map(|((name, s), colour)| {
            let v = s.error.iter().map(|e| 1e3 * e.iter().map(|x| x * x).sum::<f64>().sqrt()).collect();
            (controller_name(name).to_string(), v, colour, false)
        })
        .collect();
    let torque_of: Pick = &|s, j| s.tau.iter().map(|t| t[j]).collect();
    let torque = (0..n)
        .map(|j| Panel::new(format!("joint {}", j + 1), "τ (N·m)", false, curves_of(j, torque_of, &|_| true)))
        .collect();
    let last = n.saturating_sub(1) * PARAMS_PER_LINK;
    let estimate_panel = |title: &str, unit: &str, params: &[usize]| {
        let mut curves = Vec::new();
        for (c, &i) in params.iter().enumerate() {
            let colour = Palette99::pick(c).to_rgba();
            let colour = RGBColor(colour.0, colour.1, colour.2);
            let j = last + i;
            curves.push((
                PARAM_NAMES[i].to_string(),
                trace.adaptation.estimates.iter().map(|a| a[j]).collect(),
                colour,
                false,
            ));
            curves.push((format!("{} true", PARAM_NAMES[i]), vec![trace.truth[j]; trace.t.len()], colour, true));
        }
        Panel::new(title, unit, false, curves)
    };
    let blue = CONTROLLER_COLOURS[0];
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let estimate_norms = Panel::new(
        "all parameters",
        "",
        false,
        vec![
            ("‖â‖".to_string(), trace.adaptation.estimates.iter().map(|a| norm(a)).collect(), blue, false),
            (
                "‖â − a‖".to_string(),
                trace
                    .adaptation
                    .estimates
                    .iter()
                    .map(|a| {
                        let d: Vec<f64> = a.iter().zip(&trace.truth).map(|(a, t)| a - t).collect();
                        norm(&d)
                    })
                    .collect(),
                CONTROLLER_COLOURS[1],
                false,
            ),
        ],
    );
    vec![
        Figure {
            name: "tracking_error",
            title: format!("{robot}: tracking error per joint (adaptive on the right-hand axis)"),
            panels: error,
        },
        Figure {
            name: "tracking_error_norm",
            title: format!("{robot}: tracking error norm"),
            panels: vec![Panel::new("‖q − q_d‖", "mrad", true, norms)],
        },
        Figure { name: "torques", title: format!("{robot}: commanded torques"), panels: torque },
        Figure {
            name: "estimates",
            title: format!("{robot}: adaptive estimates of link {n} (solid) vs true with payload (dashed), and norms"),
            panels: vec![
                estimate_panel("mass", "kg", &[9]),
                estimate_panel("first moment m·c", "kg·m", &[6, 7, 8]),
                estimate_panel("inertia about the link origin", "kg·m²", &[0, 1, 2, 3, 4, 5]),
                estimate_norms,
            ],
        },
        Figure {
            name: "lyapunov",
            title: format!("{robot}: Lyapunov function and torque-prediction error"),
            panels: vec![
                Panel::new(
                    "V = ½ sᵀHs + ½ ãᵀP⁻¹ã",
                    "V",
                    true,
                    vec![("V".into(), trace.adaptation.lyapunov.clone(), blue, false)],
                ),
                Panel::new(
                    "‖Y (â − a)‖",
                    "N·m",
                    true,
                    vec![("prediction error".into(), trace.adaptation.prediction_error.clone(), blue, false)],
                ),
            ],
        },
    ]
}

/// Converts a drawing error to text.
fn text_of<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// The y axis for `curves`.
fn y_axis(curves: &[Curve], log: bool) -> Axis {
    let finite = curves.iter().flat_map(|c| c.1.iter().copied()).filter(|x| x.is_finite());
    if log {
        let hi = finite.clone().fold(f64::MIN_POSITIVE, f64::max);
        let lo = finite.filter(|&x| x > 0.0).fold(hi, f64::min).max(hi * 1e-12);
        Axis::log(lo, hi)
    } else {
        let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
        Axis::linear(lo, hi, 6)
    }
}

/// The points of a curve, values clamped to the axis' range where it is a log axis.
fn points(t: &[f64], v: &[f64], axis: &Axis) -> Vec<(f64, f64)> {
    let floor = if axis.log { axis.lo } else { f64::NEG_INFINITY };
    t.iter().zip(v).map(|(&t, &y)| (t, y.max(floor))).collect()
}

fn style(colour: RGBColor, dashed: bool) -> ShapeStyle {
    ShapeStyle::from(colour).stroke_width(if dashed { 1 } else { 2 })
}

/// Draws one panel; its legend goes into `legend` when given.
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    legend: Option<&DrawingArea<DB, Shift>>,
    t: &[f64],
    p: &Panel,
) -> Result<(), String> {
    let t_end = t.last().copied().unwrap_or(1.0).max(1e-9);
    let x = Axis::linear(0.0, t_end, 10);
    let y = y_axis(&p.curves, p.log);
    let mut builder = ChartBuilder::on(area);
    builder
        .caption(&p.title, ("sans-serif", 18))
        .margin(8)
        .margin_right(16)
        .x_label_area_size(34)
        .y_label_area_size(72);
    if p.right.is_some() {
        builder.right_y_label_area_size(72);
    }
    let chart = builder.build_cartesian_2d(x.clone(), y.clone()).map_err(text_of)?;
    let mut chart =
        chart.set_secondary_coord(x.clone(), p.right.as_ref().map_or_else(|| y.clone(), |(_, c)| y_axis(c, p.log)));
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc(p.unit.as_str())
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 14))
        .draw()
        .map_err(text_of)?;
    for (_, v, colour, dashed) in &p.curves {
        let s = style(*colour, *dashed);
        if *dashed {
            chart.draw_series(DashedLineSeries::new(points(t, v, &y), 6, 4, s)).map_err(text_of)?;
        } else {
            chart.draw_series(LineSeries::new(points(t, v, &y), s)).map_err(text_of)?;
        }
    }
    if let Some((unit, curves)) = &p.right {
        let y2 = y_axis(curves, p.log);
        chart
            .configure_secondary_axes()
            .y_desc(unit.as_str())
            .label_style(("sans-serif", 13).into_font().color(&curves.first().map_or(BLACK, |c| c.2)))
            .axis_desc_style(("sans-serif", 14))
            .draw()
            .map_err(text_of)?;
        for (_, v, colour, dashed) in curves {
            chart
                .draw_secondary_series(LineSeries::new(points(t, v, &y2), style(*colour, *dashed)))
                .map_err(text_of)?;
        }
    }
    if let Some(legend) = legend {
        draw_legend(legend, &p.all_curves().collect::<Vec<_>>(), false)?;
    }
    Ok(())
}

/// Draws the legend of `curves` (solid ones; one entry for the dashed "true" lines) into
/// `area`: a column, or a row when `row`.
fn draw_legend<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, curves: &[&Curve], row: bool) -> Result<(), String> {
    let font = TextStyle::from(("sans-serif", 14).into_font()).color(&BLACK);
    let mut entries: Vec<(String, RGBColor, bool)> =
        curves.iter().filter(|c| !c.3).map(|c| (c.0.clone(), c.2, false)).collect();
    if curves.iter().any(|c| c.3) {
        entries.push(("true (dashed)".into(), RGBColor(90, 90, 90), true));
    }
    let (mut x, mut y) = if row { (0, 6) } else { (4, 46) };
    let (w, _) = area.dim_in_pixel();
    if row {
        let total: i32 =
            entries.iter().map(|e| 32 + area.estimate_text_size(&e.0, &font).map_or(80, |(w, _)| w as i32) + 28).sum();
        x = ((w as i32 - total) / 2).max(0);
    }
    for (label, colour, dashed) in entries {
        let line = [(x, y + 8), (x + 24, y + 8)];
        if dashed {
            area.draw(&PathElement::new([(x, y + 8), (x + 8, y + 8)], colour.stroke_width(2))).map_err(text_of)?;
            area.draw(&PathElement::new([(x + 14, y + 8), (x + 24, y + 8)], colour.stroke_width(2)))
                .map_err(text_of)?;
        } else {
            area.draw(&PathElement::new(line, colour.stroke_width(3))).map_err(text_of)?;
        }
        area.draw(&Text::new(label.clone(), (x + 32, y), font.clone())).map_err(text_of)?;
        if row {
            x += 32 + area.estimate_text_size(&label, &font).map_or(80, |(w, _)| w as i32) + 28;
        } else {
            y += 22;
        }
    }
    Ok(())
}

/// Draws a figure onto a backend's root area.
fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, figure: &Figure, t: &[f64]) -> Result<(), String> {
    root.fill(&WHITE).map_err(text_of)?;
    let body = root.titled(&figure.title, ("sans-serif", 24)).map_err(text_of)?;
    let labels = |p: &Panel| p.all_curves().map(|c| c.0.clone()).collect::<Vec<_>>();
    let shared = figure.panels.windows(2).all(|w| labels(&w[0]) == labels(&w[1]));
    let body = if shared {
        let (strip, rest) = body.split_vertically(30);
        if let Some(first) = figure.panels.first() {
            draw_legend(&strip, &first.all_curves().collect::<Vec<_>>(), true)?;
        }
        rest
    } else {
        body
    };
    let count = figure.panels.len();
    let cols = if count > 3 { 2 } else { 1 };
    let rows = count.div_ceil(cols);
    for (area, p) in body.split_evenly((rows, cols)).iter().zip(&figure.panels) {
        if shared {
            panel(area, None, t, p)?;
        } else {
            let (w, _) = area.dim_in_pixel();
            let (plot, legend) = area.split_horizontally(w.saturating_sub(LEGEND_WIDTH));
            panel(&plot, Some(&legend), t, p)?;
        }
    }
    root.present().map_err(text_of)
}

/// Writes every figure of `trace` as `DIR/NAME.png` and `DIR/NAME.svg`; returns the files.
pub fn write_all(dir: &Path, trace: &Trace, robot: &str) -> Result<Vec<PathBuf>, PlotError> {
    std::fs::create_dir_all(dir).map_err(|e| PlotError { file: dir.display().to_string(), reason: e.to_string() })?;
    let mut files = Vec::new();
    for figure in figures(trace, robot) {
        let png = dir.join(format!("{}.png", figure.name));
        let svg = dir.join(format!("{}.svg", figure.name));
        let fail = |file: &Path, reason: String| PlotError { file: file.display().to_string(), reason };
        let mut rgb = vec![0u8; 3 * SIZE.0 as usize * SIZE.1 as usize];
        draw(text::GlyphText(BitMapBackend::with_buffer(&mut rgb, SIZE)).into_drawing_area(), &figure, &trace.t)
            .map_err(|r| fail(&png, r))?;
        let mut svg_text = String::new();
        draw(SVGBackend::with_string(&mut svg_text, SIZE).into_drawing_area(), &figure, &trace.t)
            .map_err(|r| fail(&svg, r))?;
        let png_bytes = encode_png(&rgb, SIZE).map_err(|e| fail(&png, e.to_string()))?;
        write_atomically(&png, png_bytes).map_err(|e| fail(&png, e.to_string()))?;
        write_atomically(&svg, svg_text).map_err(|e| fail(&svg, e.to_string()))?;
        files.extend([png, svg]);
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::Axis;

    fn labels(a: &Axis) -> Vec<&str> {
        a.ticks.iter().map(|t| t.1.as_str()).collect()
    }

    #[test]
    fn the_time_axis_labels_the_end_of_the_run() {
        let a = Axis::linear(0.0, 19.999, 10);
        assert_eq!(a.hi, 20.0);
        assert_eq!(labels(&a).last(), Some(&"20"));
        assert_eq!(
            labels(&Axis::linear(0.0, 3.999, 10)),
            ["0.0", "0.5", "1.0", "1.5", "2.0", "2.5", "3.0", "3.5", "4.0"]
        );
    }

    #[test]
    fn log_axes_have_several_labels_even_within_a_decade() {
        assert_eq!(labels(&Axis::log(1.6, 2.3)), ["1.6", "1.8", "2.0", "2.2", "2.4"]);
        assert_eq!(labels(&Axis::log(0.86, 1.35)), ["0.8", "0.9", "1.0", "1.1", "1.2", "1.3", "1.4"]);
        assert_eq!(labels(&Axis::log(0.2, 1.9)), ["0.2", "0.5", "1", "2"]);
        assert_eq!(labels(&Axis::log(0.2, 60.0)), ["0.1", "1", "10", "100"]);
        let wide = Axis::log(1e-9, 1e7);
        assert!(wide.ticks.len() <= 9 && wide.ticks.len() >= 5, "{:?}", labels(&wide));
        assert_eq!(labels(&wide).first(), Some(&"1e-9"));
    }
}
