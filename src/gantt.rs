//! Gantt charts of schedules as SVG (plotters): one row per processor, tasks as labelled
//! boxes, idle time left blank, like the figures of the original work.

use arcgen_controller::schedule::{Schedule, TaskGraph};
use plotters::prelude::*;

/// Renders `schedule` of `graph` to SVG text.
pub fn svg(graph: &TaskGraph, schedule: &Schedule, title: &str) -> Result<String, Box<dyn std::error::Error>> {
    let mut text = String::new();
    {
        let width = 1200u32;
        let height = 120 + 60 * schedule.procs as u32;
        let root = SVGBackend::with_string(&mut text, (width, height)).into_drawing_area();
        root.fill(&WHITE)?;
        let (length, procs) = (schedule.length.max(1) as f64, schedule.procs as f64);
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(60)
            .build_cartesian_2d(0f64..length, 0f64..procs)?;
        chart
            .configure_mesh()
            .disable_y_mesh()
            .y_labels(schedule.procs + 1)
            .y_label_formatter(&|p| if p.fract() == 0.0 && *p < procs { format!("P{p}") } else { String::new() })
            .x_desc("time")
            .draw()?;
        for slot in &schedule.slots {
            if slot.finish == slot.start {
                continue;
            }
            let color = Palette99::pick(slot.task).mix(0.55);
            let (x0, x1, y) = (slot.start as f64, slot.finish as f64, slot.proc as f64);
            let corners = [(x0, y + 0.1), (x1, y + 0.9)];
            chart.draw_series(std::iter::once(Rectangle::new(corners, color.filled())))?;
            chart.draw_series(std::iter::once(Rectangle::new(corners, BLACK.stroke_width(1))))?;
            let label = graph.tasks()[slot.task].name.clone();
            let label = if label.len() > 14 { format!("{}", slot.task) } else { label };
            chart.draw_series(std::iter::once(Text::new(
                label,
                (x0 + 0.1 * (x1 - x0), y + 0.6),
                ("sans-serif", 11).into_font().color(&BLACK),
            )))?;
        }
        root.present()?;
    }
    Ok(text)
}
