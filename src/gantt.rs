//! Gantt charts of schedules as SVG (plotters): one row per processor (P0 at the top), tasks
//! as boxes coloured by the law quantity they compute, each labelled with its name where the
//! name fits inside the box (else its index, else nothing), a time axis in the graph's cost
//! unit with the makespan marked, and a legend of the colours, like the figures of the
//! original work.

use arcgen_controller::schedule::{Schedule, TaskGraph};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// What a task computes, read off its generated name (`qdr_2..3+v_2..4+…`, `f_2^7..10`,
/// `tau_1..3+F_1..2`); tasks of other graphs (STG files) are [`Quantity::Other`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// The upward pass: `q̇_r`, `q̈_r`, `X_k`, `v_k`, `w_k`, `w'_k`, `e_k`.
    Upward,
    /// Regressor columns `f_k^i` with their parameter updates `ȧ_k^i`.
    Columns,
    /// The downward pass: `F_k`, `τ_k`.
    Downward,
    /// A task that is not a generated law task.
    Other,
}

impl Quantity {
    /// Every quantity, in the order of the legend.
    pub const ALL: [Quantity; 4] = [Quantity::Upward, Quantity::Columns, Quantity::Downward, Quantity::Other];

    /// The quantity a task of this name computes: that of the first quantity its name lists
    /// (`qdr_2..3+v_2..4+…` is upward, `f_6^1..4+F_6` columns, `tau_1..3+F_1..2` downward), or
    /// the pass of a whole-link task (`up_3`, `cols_3`, `down_3`).
    pub fn of(name: &str) -> Quantity {
        let family = name.split('+').next().and_then(|first| first.split_once('_')).map_or("", |(f, _)| f);
        match family {
            "qdr" | "qddr" | "s" | "X" | "v" | "w" | "wd" | "e" | "up" => Quantity::Upward,
            "f" | "adot" | "cols" => Quantity::Columns,
            "F" | "tau" | "down" => Quantity::Downward,
            _ => Quantity::Other,
        }
    }

    /// The legend's words.
    pub fn label(self) -> &'static str {
        match self {
            Quantity::Upward => "upward pass (q̇ᵣ, q̈ᵣ, X, v, w, w′, e)",
            Quantity::Columns => "regressor columns f and updates ȧ",
            Quantity::Downward => "downward pass (F, τ)",
            Quantity::Other => "task",
        }
    }

    /// Its colour (a colour-blind-safe set).
    fn colour(self) -> RGBColor {
        match self {
            Quantity::Upward => RGBColor(86, 180, 233),
            Quantity::Columns => RGBColor(230, 159, 0),
            Quantity::Downward => RGBColor(0, 158, 115),
            Quantity::Other => RGBColor(190, 190, 190),
        }
    }
}

/// A step of 1, 2 or 5 times a power of ten that cuts `span` into at most `max` intervals.
pub fn nice_step(span: f64, max: usize) -> f64 {
    if span <= 0.0 || !span.is_finite() {
        return 1.0;
    }
    let raw = span / max.max(1) as f64;
    let decade = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * decade).find(|&s| s >= raw).unwrap_or(10.0 * decade)
}

/// Pixels per processor row, and the chart's width.
const ROW: u32 = 64;
const WIDTH: u32 = 1600;

/// Renders `schedule` of `graph` to SVG text; `unit` names the time unit of the task costs
/// (`operations`, `ps`, …).
pub fn svg(
    graph: &TaskGraph,
    schedule: &Schedule,
    title: &str,
    unit: &str,
) -> Result<String, Box<dyn std::error::Error>> {
    let procs = schedule.procs.max(1);
    let present: Vec<Quantity> =
        Quantity::ALL.into_iter().filter(|q| graph.tasks().iter().any(|t| Quantity::of(&t.name) == *q)).collect();
    let mut text = String::new();
    {
        let height = 150 + ROW * procs as u32;
        let root = SVGBackend::with_string(&mut text, (WIDTH, height)).into_drawing_area();
        root.fill(&WHITE)?;
        let (chart_area, legend_area) = root.split_vertically(height - 40);
        let length = schedule.length.max(1) as f64;
        let step = nice_step(length, 12);
        let end = (length / step).ceil() * step;
        let rows = procs as f64;
        let mut chart = ChartBuilder::on(&chart_area)
            .caption(title, ("sans-serif", 20))
            .margin(16)
            .x_label_area_size(46)
            .y_label_area_size(44)
            .build_cartesian_2d(0f64..end, -0.5f64..rows - 0.5)?;
        let row_of = |p: usize| (procs - 1 - p) as f64;
        chart
            .configure_mesh()
            .disable_y_mesh()
            .x_labels((end / step).round() as usize + 1)
            .x_label_formatter(&|x| format!("{x}"))
            .y_labels(procs)
            .y_label_formatter(&|y| {
                let r = y.round();
                if (y - r).abs() < 1e-6 && r >= 0.0 && r < rows {
                    format!("P{}", procs - 1 - r as usize)
                } else {
                    String::new()
                }
            })
            .x_desc(format!("time ({unit})"))
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 15))
            .draw()?;
        let font = ("sans-serif", 12).into_font();
        let label_style = TextStyle::from(font.clone()).color(&BLACK).pos(Pos::new(HPos::Center, VPos::Center));
        for slot in &schedule.slots {
            if slot.finish == slot.start {
                continue;
            }
            let task = &graph.tasks()[slot.task];
            let (x0, x1, y) = (slot.start as f64, slot.finish as f64, row_of(slot.proc));
            let corners = [(x0, y - 0.36), (x1, y + 0.36)];
            let colour = Quantity::of(&task.name).colour();
            chart.draw_series(std::iter::once(Rectangle::new(corners, colour.filled())))?;
            chart.draw_series(std::iter::once(Rectangle::new(corners, BLACK.stroke_width(1))))?;
            let (px0, _) = chart.backend_coord(&(x0, y));
            let (px1, _) = chart.backend_coord(&(x1, y));
            let room = (px1 - px0 - 6).max(0) as u32;
            let index = slot.task.to_string();
            let label = [task.name.as_str(), index.as_str()]
                .into_iter()
                .find(|l| root.estimate_text_size(l, &label_style).is_ok_and(|(w, _)| w <= room));
            if let Some(label) = label {
                chart.draw_series(std::iter::once(Text::new(
                    label.to_string(),
                    ((x0 + x1) / 2.0, y),
                    label_style.clone(),
                )))?;
            }
        }
        // The makespan.
        let top = rows - 0.5;
        chart.draw_series(std::iter::once(PathElement::new([(length, -0.5), (length, top)], BLACK.stroke_width(2))))?;
        let (lx, ly) = chart.backend_coord(&(length, top));
        let (right, _) = chart.backend_coord(&(end, top));
        let mark = format!("length {}", schedule.length);
        let style = TextStyle::from(("sans-serif", 13).into_font()).color(&BLACK);
        let (w, _) = root.estimate_text_size(&mark, &style)?;
        // Above the rows, starting at the line where it fits before the axis ends, else ending there.
        let h = if lx + w as i32 <= right { HPos::Left } else { HPos::Right };
        root.draw(&Text::new(mark, (lx, ly - 3), style.pos(Pos::new(h, VPos::Bottom))))?;
        // The legend: one swatch per quantity present.
        let mut x = 60;
        for q in present {
            legend_area.draw(&Rectangle::new([(x, 10), (x + 22, 26)], q.colour().filled()))?;
            legend_area.draw(&Rectangle::new([(x, 10), (x + 22, 26)], BLACK.stroke_width(1)))?;
            let style = TextStyle::from(("sans-serif", 14).into_font()).color(&BLACK);
            legend_area.draw(&Text::new(q.label(), (x + 30, 11), style.clone()))?;
            let (w, _) = root.estimate_text_size(q.label(), &style)?;
            x += 30 + w as i32 + 36;
        }
        root.present()?;
    }
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::{Quantity, nice_step};

    #[test]
    fn task_names_give_their_quantity() {
        assert_eq!(Quantity::of("qdr_2..3+v_2..4+X_4+…"), Quantity::Upward);
        assert_eq!(Quantity::of("wd_4..6+f_4^3,5+F_4"), Quantity::Upward);
        assert_eq!(Quantity::of("f_2^7..10"), Quantity::Columns);
        assert_eq!(Quantity::of("adot_3^1..6+F_3"), Quantity::Columns);
        assert_eq!(Quantity::of("tau_1..3+F_1..2"), Quantity::Downward);
        assert_eq!(Quantity::of("F_4..6.2"), Quantity::Downward);
        // The whole-link cut.
        assert_eq!(Quantity::of("up_3"), Quantity::Upward);
        assert_eq!(Quantity::of("cols_3"), Quantity::Columns);
        assert_eq!(Quantity::of("down_3"), Quantity::Downward);
        assert_eq!(Quantity::of("17"), Quantity::Other);
    }

    #[test]
    fn steps_are_one_two_five() {
        assert_eq!(nice_step(1021.0, 12), 100.0);
        assert_eq!(nice_step(20.0, 10), 2.0);
        assert_eq!(nice_step(4.0, 10), 0.5);
        assert_eq!(nice_step(0.0, 10), 1.0);
    }
}
