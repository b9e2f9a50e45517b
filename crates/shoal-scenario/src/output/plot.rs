//! PNG line plots with plotters' bitmap backend. Text uses a TTF loaded at run time (Debian's
//! fonts-dejavu-core); without one the plots are drawn without text and a warning is logged.

use std::path::Path;
use std::sync::OnceLock;

use plotters::prelude::*;

/// Where the font is looked for, in order.
pub const FONT_PATHS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

/// Registers the font once; returns whether text can be drawn.
pub fn fonts_available() -> bool {
    static FONT: OnceLock<bool> = OnceLock::new();
    *FONT.get_or_init(|| {
        let env = std::env::var("SHOAL_PLOT_FONT").ok();
        let candidates = env.iter().map(String::as_str).chain(FONT_PATHS.iter().copied());
        for path in candidates {
            if let Ok(bytes) = std::fs::read(path) {
                // plotters keeps fonts for the life of the process.
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return true;
                }
            }
        }
        tracing::warn!(
            "no TTF font found (install fonts-dejavu-core or set SHOAL_PLOT_FONT): plots have no text"
        );
        false
    })
}

/// One line of a plot.
pub struct Series<'a> {
    pub label: &'a str,
    pub color: RGBColor,
    pub points: Vec<(f64, f64)>,
    /// Dashed reference lines are drawn thinner.
    pub thin: bool,
}

/// The paper's colours: reference blue, Super-Twisting red, Backstepping green; PID orange.
pub const REFERENCE: RGBColor = RGBColor(30, 80, 220);
pub const GSTA: RGBColor = RGBColor(220, 30, 30);
pub const BBSC: RGBColor = RGBColor(20, 150, 40);
pub const PID: RGBColor = RGBColor(240, 140, 0);
pub const OTHER: RGBColor = RGBColor(110, 110, 110);

/// A panel of an image: title, axis labels and lines.
pub struct Panel<'a> {
    pub title: String,
    pub x_label: &'a str,
    pub y_label: String,
    pub series: Vec<Series<'a>>,
}

fn range(series: &[Series<'_>], pick: impl Fn(&(f64, f64)) -> f64) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for p in series.iter().flat_map(|s| s.points.iter()) {
        let v = pick(p);
        if v.is_finite() {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-9 {
        return (lo - 0.5, hi + 0.5);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

/// Draws panels stacked vertically into one PNG.
pub fn draw(path: &Path, panels: &[Panel<'_>]) -> Result<(), String> {
    let text = fonts_available();
    let height = 360 * panels.len().max(1) as u32;
    let root = BitMapBackend::new(path, (960, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let areas = root.split_evenly((panels.len().max(1), 1));
    for (panel, area) in panels.iter().zip(areas.iter()) {
        let (x0, x1) = range(&panel.series, |p| p.0);
        let (y0, y1) = range(&panel.series, |p| p.1);
        let mut builder = ChartBuilder::on(area);
        builder.margin(12);
        if text {
            builder
                .caption(&panel.title, ("sans-serif", 22))
                .x_label_area_size(40)
                .y_label_area_size(70);
        } else {
            builder.x_label_area_size(8).y_label_area_size(8);
        }
        let mut chart = builder
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| e.to_string())?;
        let mut mesh = chart.configure_mesh();
        mesh.light_line_style(RGBColor(235, 235, 235));
        if text {
            mesh.x_desc(panel.x_label)
                .y_desc(panel.y_label.as_str())
                .label_style(("sans-serif", 15));
        } else {
            mesh.x_labels(0).y_labels(0);
        }
        mesh.draw().map_err(|e| e.to_string())?;
        for s in &panel.series {
            let width = if s.thin { 1 } else { 2 };
            let style = s.color.stroke_width(width);
            let drawn = chart
                .draw_series(LineSeries::new(s.points.iter().copied(), style))
                .map_err(|e| e.to_string())?;
            if text {
                let c = s.color;
                drawn.label(s.label).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
            }
        }
        if text {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK.mix(0.3))
                .label_font(("sans-serif", 15))
                .draw()
                .map_err(|e| e.to_string())?;
        }
    }
    root.present().map_err(|e| e.to_string())?;
    Ok(())
}
