//! The figures of `launcher experiment`: mean ± std of the EMA of returns
//! against episodes, one band per configuration, with a legend (plotters,
//! PNG). Text is drawn with the system's DejaVu Sans when it is there
//! (`RL_FONT` names another TTF); without a font the figure has no text.

use anyhow::Context;
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

/// Colours of the bands, in order (matplotlib's tab10: ten before one repeats).
const COLOURS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Register a TTF font as "sans-serif" once; whether one is available.
fn font() -> bool {
    static FONT: OnceLock<bool> = OnceLock::new();
    *FONT.get_or_init(|| {
        let candidates = [
            std::env::var("RL_FONT").unwrap_or_default(),
            "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf".into(),
            "/usr/share/fonts/TTF/DejaVuSans.ttf".into(),
        ];
        candidates.iter().filter(|p| !p.is_empty()).find_map(|p| std::fs::read(p).ok()).is_some_and(|bytes| {
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok()
        })
    })
}

use rlcore::stats::mean_std as stats;

/// Per episode, the mean and std of the runs that got that far.
pub fn mean_std(runs: &[Vec<f64>]) -> Vec<(f64, f64)> {
    let longest = runs.iter().map(Vec::len).max().unwrap_or(0);
    (0..longest).map(|e| stats(&runs.iter().filter_map(|r| r.get(e).copied()).collect::<Vec<_>>())).collect()
}

/// Mean and std over runs of each run's last EMA.
pub fn final_mean_std(runs: &[Vec<f64>]) -> (f64, f64) {
    stats(&runs.iter().filter_map(|r| r.last().copied()).collect::<Vec<_>>())
}

/// Draw `bands` (legend, EMA series of each run) to `png`.
///
/// # Errors
/// The file cannot be written.
pub fn draw(png: &Path, title: &str, bands: &[(String, Vec<Vec<f64>>)]) -> anyhow::Result<()> {
    let text = font();
    let episodes = bands.iter().flat_map(|(_, r)| r.iter().map(Vec::len)).max().unwrap_or(1).max(2);
    let root = BitMapBackend::new(png, (1000, 620)).into_drawing_area();
    let fail = |e: &dyn std::fmt::Debug| anyhow::anyhow!("cannot draw {}: {e:?}", png.display());
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let mut builder = ChartBuilder::on(&root);
    builder.margin(16).x_label_area_size(if text { 44 } else { 8 }).y_label_area_size(if text { 60 } else { 8 });
    if text {
        builder.caption(title, ("sans-serif", 24));
    }
    let mut chart = builder.build_cartesian_2d(0usize..episodes, -500f64..0f64).map_err(|e| fail(&e))?;
    let mut mesh = chart.configure_mesh();
    if text {
        mesh.x_desc("episode")
            .y_desc("EMA of return (mean ± std over runs)")
            .label_style(("sans-serif", 15))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .light_line_style(WHITE.mix(0.0));
    } else {
        mesh.disable_x_axis().disable_y_axis();
    }
    mesh.draw().map_err(|e| fail(&e))?;
    for (i, (name, runs)) in bands.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let stats = mean_std(runs);
        let upper: Vec<(usize, f64)> = stats.iter().enumerate().map(|(e, (m, s))| (e + 1, (m + s).min(0.0))).collect();
        let lower: Vec<(usize, f64)> =
            stats.iter().enumerate().map(|(e, (m, s))| (e + 1, (m - s).max(-500.0))).collect();
        let polygon: Vec<(usize, f64)> = upper.iter().copied().chain(lower.iter().rev().copied()).collect();
        chart.draw_series(std::iter::once(Polygon::new(polygon, colour.mix(0.2)))).map_err(|e| fail(&e))?;
        let series = chart
            .draw_series(LineSeries::new(
                stats.iter().enumerate().map(|(e, (m, _))| (e + 1, *m)),
                colour.stroke_width(2),
            ))
            .map_err(|e| fail(&e))?;
        if text {
            series
                .label(format!("{name} ({} runs)", runs.len()))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(3)));
        }
    }
    if text {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .draw()
            .map_err(|e| fail(&e))?;
    }
    root.present().map_err(|e| fail(&e)).context("writing the PNG")?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bands_average_the_runs_that_got_that_far() {
        let runs = vec![vec![-500.0, -300.0, -100.0], vec![-500.0, -100.0]];
        let s = mean_std(&runs);
        assert_eq!(s, vec![(-500.0, 0.0), (-200.0, 100.0), (-100.0, 0.0)]);
        assert_eq!(final_mean_std(&runs), (-100.0, 0.0));
    }

    #[test]
    fn a_figure_is_written() {
        let png = std::env::temp_dir().join(format!("fig-test-{}.png", std::process::id()));
        let runs = vec![
            (0..50).map(|e| -500.0 + 8.0 * e as f64).collect(),
            (0..40).map(|e| -490.0 + 9.0 * e as f64).collect(),
        ];
        draw(&png, "test", &[("a".into(), runs)]).unwrap();
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        std::fs::remove_file(&png).unwrap();
    }
}
