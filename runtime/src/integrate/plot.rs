//! SVG of integrated coordinates against time (plotters, SVG backend only).

use plotters::prelude::*;

use super::{IntegrateError, Solution};

pub(super) fn svg(sol: &Solution, which: &[usize], names: &[String], title: &str) -> Result<String, IntegrateError> {
    let mut out = String::new();
    draw(sol, which, names, title, &mut out)
        .map_err(|e| IntegrateError::BadInput(format!("drawing the time history failed: {e}")))?;
    Ok(out)
}

fn draw(
    sol: &Solution,
    which: &[usize],
    names: &[String],
    title: &str,
    out: &mut String,
) -> Result<(), Box<dyn std::error::Error>> {
    let (t0, t1) = (sol.t.first().copied().unwrap_or(0.0), sol.t.last().copied().unwrap_or(1.0));
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for x in &sol.x {
        for &i in which {
            lo = lo.min(x[i]);
            hi = hi.max(x[i]);
        }
    }
    if !(lo.is_finite() && hi.is_finite()) {
        (lo, hi) = (-1.0, 1.0);
    }
    let pad = 0.05 * (hi - lo).max(1e-12);
    {
        let root = SVGBackend::with_string(out, (900, 480)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(70)
            .build_cartesian_2d(t0..t1.max(t0 + 1e-12), (lo - pad)..(hi + pad))?;
        chart.configure_mesh().x_desc("t, s").y_desc("q (SI)").draw()?;
        for (k, &i) in which.iter().enumerate() {
            let colour = Palette99::pick(k).to_rgba();
            let pts: Vec<(f64, f64)> = sol.t.iter().zip(&sol.x).map(|(t, x)| (*t, x[i])).collect();
            chart
                .draw_series(LineSeries::new(pts, colour.stroke_width(2)))?
                .label(names.get(k).cloned().unwrap_or_default())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], colour));
        }
        chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
        root.present()?;
    }
    Ok(())
}
