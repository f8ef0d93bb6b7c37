//! `arcgen simulate --plot DIR`: the run's figures, each as PNG and SVG (plotters): tracking
//! error per joint and its norm for the three controllers, torques, the adaptive controller's
//! estimates of the last link's parameters (where the payload sits), and `V(t)` with the
//! torque-prediction error.

use std::path::{Path, PathBuf};

use arcgen_controller::atomic_file::write_atomically;
use arcgen_controller::inertia::{PARAM_NAMES, PARAMS_PER_LINK};
use arcgen_controller::simulate::Trace;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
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

/// The figures of a trace: name, title and panels (title, y label, log scale, curves).
struct Figure {
    name: &'static str,
    title: String,
    panels: Vec<(String, &'static str, bool, Vec<Curve>)>,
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

/// Every figure of `trace`.
fn figures(trace: &Trace, robot: &str) -> Vec<Figure> {
    let n = trace.desired.first().map_or(0, Vec::len);
    let per_joint = |pick: &dyn Fn(&arcgen_controller::simulate::trace::Series, usize) -> Vec<f64>| {
        (0..n)
            .map(|j| {
                let curves = trace
                    .controllers()
                    .iter()
                    .zip(CONTROLLER_COLOURS)
                    .map(|((name, s), colour)| (name.to_string(), pick(s, j), colour, false))
                    .collect();
                (format!("joint {}", j + 1), "", false, curves)
            })
            .collect::<Vec<_>>()
    };
    let mut error = per_joint(&|s, j| s.error.iter().map(|e| 1e3 * e[j]).collect());
    for p in &mut error {
        p.1 = "q − q_d (mrad)";
    }
    let norms = trace
        .controllers()
        .iter()
        .zip(CONTROLLER_COLOURS)
        .map(|((name, s), colour)| {
            let v = s.error.iter().map(|e| 1e3 * e.iter().map(|x| x * x).sum::<f64>().sqrt()).collect();
            (name.to_string(), v, colour, false)
        })
        .collect();
    let mut torque = per_joint(&|s, j| s.tau.iter().map(|t| t[j]).collect());
    for p in &mut torque {
        p.1 = "τ (N·m)";
    }
    let last = n.saturating_sub(1) * PARAMS_PER_LINK;
    let estimate_panel = |title: &str, unit: &'static str, params: &[usize]| {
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
        (title.to_string(), unit, false, curves)
    };
    let blue = CONTROLLER_COLOURS[0];
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let estimate_norms = (
        "all parameters".to_string(),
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
        Figure { name: "tracking_error", title: format!("{robot}: tracking error per joint"), panels: error },
        Figure {
            name: "tracking_error_norm",
            title: format!("{robot}: tracking error norm"),
            panels: vec![("‖q − q_d‖".into(), "mrad", true, norms)],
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
                (
                    "V = ½ sᵀHs + ½ ãᵀP⁻¹ã".into(),
                    "V",
                    true,
                    vec![("V".into(), trace.adaptation.lyapunov.clone(), blue, false)],
                ),
                (
                    "‖Y (â − a)‖".into(),
                    "N·m",
                    true,
                    vec![("prediction error".into(), trace.adaptation.prediction_error.clone(), blue, false)],
                ),
            ],
        },
    ]
}

/// Converts any drawing error to text.
fn text<E: std::fmt::Debug>(e: E) -> String {
    format!("{e:?}")
}

/// Draws `curves` into a chart already set up.
fn draw_curves<'a, DB: DrawingBackend + 'a, Y: Ranged<ValueType = f64>>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, Y>>,
    t: &[f64],
    curves: &[Curve],
    floor: f64,
) -> Result<(), String> {
    for (label, v, colour, dashed) in curves {
        let points = t.iter().zip(v).map(|(&t, &y)| (t, y.max(floor)));
        let colour = *colour;
        let style = ShapeStyle::from(colour).stroke_width(if *dashed { 1 } else { 2 });
        if *dashed {
            chart.draw_series(DashedLineSeries::new(points, 6, 4, style)).map_err(text)?;
        } else {
            chart
                .draw_series(LineSeries::new(points, style))
                .map_err(text)?
                .label(label.clone())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], colour.stroke_width(2)));
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(text)
}

/// Draws one panel.
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    t: &[f64],
    (title, unit, log, curves): &(String, &'static str, bool, Vec<Curve>),
) -> Result<(), String> {
    let t_end = t.last().copied().unwrap_or(1.0).max(1e-9);
    let finite = curves.iter().flat_map(|c| c.1.iter().copied()).filter(|x| x.is_finite());
    let mut builder = ChartBuilder::on(area);
    builder.caption(title, ("sans-serif", 18)).margin(8).x_label_area_size(30).y_label_area_size(70);
    if *log {
        let hi = finite.clone().fold(f64::MIN_POSITIVE, f64::max);
        let lo = finite.filter(|&x| x > 0.0).fold(hi, f64::min).max(hi * 1e-12);
        let mut chart = builder.build_cartesian_2d(0.0..t_end, (lo..hi * 1.5).log_scale()).map_err(text)?;
        chart.configure_mesh().x_desc("t (s)").y_desc(*unit).draw().map_err(text)?;
        draw_curves(&mut chart, t, curves, lo)
    } else {
        let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
        let (lo, hi) = if lo < hi { (lo, hi) } else { (lo.min(0.0) - 1.0, hi.max(0.0) + 1.0) };
        let pad = 0.05 * (hi - lo);
        let mut chart = builder.build_cartesian_2d(0.0..t_end, lo - pad..hi + pad).map_err(text)?;
        chart.configure_mesh().x_desc("t (s)").y_desc(*unit).draw().map_err(text)?;
        draw_curves(&mut chart, t, curves, f64::NEG_INFINITY)
    }
}

/// Draws a figure onto a backend's root area.
fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, figure: &Figure, t: &[f64]) -> Result<(), String> {
    root.fill(&WHITE).map_err(text)?;
    let body = root.titled(&figure.title, ("sans-serif", 24)).map_err(text)?;
    let count = figure.panels.len();
    let cols = if count > 3 { 2 } else { 1 };
    let rows = count.div_ceil(cols);
    for (area, p) in body.split_evenly((rows, cols)).iter().zip(&figure.panels) {
        panel(area, t, p)?;
    }
    root.present().map_err(text)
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
        draw(BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area(), &figure, &trace.t)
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
