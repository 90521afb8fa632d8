//! PNG figures with an embedded font (DejaVu Sans, see assets/fonts/DejaVu-LICENSE), so no system
//! font library is needed.
//!
//! One small model: a [`Figure`] is a grid of [`Chart`]s; a chart overlays line [`Series`]
//! (time series or x-y paths) and filled [`Polygon`]s on linear axes fitted to the data.
//! [`line_chart`], [`xy_paths`] and [`polygon_chart`] are one-chart shortcuts.

use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};
use std::path::Path;
use std::sync::Once;

/// The embedded font, registered with plotters as its default family.
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// Errors writing a figure.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Drawing or encoding failed (message from plotters).
    #[error("plotting failed: {0}")]
    Draw(String),
    /// Nothing to draw or non-finite data only.
    #[error("chart {0:?} has no finite data")]
    Empty(String),
}

fn draw_err<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Draw(e.to_string())
}

/// A qualitative palette (colour-blind friendly), used when a series has no colour.
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(150, 150, 150),
];

/// One polyline: a time series or an x-y path.
#[derive(Clone, Debug, Default)]
pub struct Series {
    /// Legend text (empty: no legend entry).
    pub label: String,
    /// Points in data coordinates.
    pub points: Vec<(f64, f64)>,
    /// Colour (palette by position when `None`).
    pub color: Option<RGBColor>,
    /// Line width in pixels (2 when 0).
    pub width: u32,
    /// Draw markers at the points instead of a line.
    pub markers: bool,
}

impl Series {
    /// A labelled line.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            ..Self::default()
        }
    }

    /// Same, with a colour.
    pub fn color(mut self, c: RGBColor) -> Self {
        self.color = Some(c);
        self
    }

    /// Same, with a line width.
    pub fn width(mut self, w: u32) -> Self {
        self.width = w;
        self
    }

    /// Same, drawn as markers.
    pub fn markers(mut self) -> Self {
        self.markers = true;
        self
    }
}

/// A filled polygon (vertices in order, closed implicitly).
#[derive(Clone, Debug, Default)]
pub struct Polygon {
    /// Legend text (empty: none).
    pub label: String,
    /// Vertices.
    pub vertices: Vec<(f64, f64)>,
    /// Colour (palette by position when `None`); filled translucent with a solid outline.
    pub color: Option<RGBColor>,
}

/// One panel.
#[derive(Clone, Debug, Default)]
pub struct Chart {
    /// Panel title.
    pub title: String,
    /// Axis labels.
    pub x_label: String,
    /// Axis labels.
    pub y_label: String,
    /// Lines on top.
    pub series: Vec<Series>,
    /// Filled areas underneath.
    pub polygons: Vec<Polygon>,
    /// Same scale on both axes (paths, sets).
    pub equal_aspect: bool,
}

/// A grid of panels written as one PNG.
#[derive(Clone, Debug)]
pub struct Figure {
    /// Title over the whole figure (empty: none).
    pub title: String,
    /// Panels, row by row.
    pub charts: Vec<Chart>,
    /// Panels per row.
    pub columns: usize,
    /// Size of one panel in pixels.
    pub panel_px: (u32, u32),
}

impl Figure {
    /// Panels in `columns` per row, 640×400 each.
    pub fn new(title: impl Into<String>, charts: Vec<Chart>, columns: usize) -> Self {
        Self {
            title: title.into(),
            charts,
            columns: columns.max(1),
            panel_px: (640, 400),
        }
    }
}

fn ensure_font() {
    REGISTER.call_once(|| {
        // the bytes are the DejaVu font shipped in the repository; registration cannot fail
        for family in ["sans-serif", "DejaVu Sans"] {
            let _ = register_font(family, FontStyle::Normal, FONT);
            let _ = register_font(family, FontStyle::Bold, FONT);
        }
    });
}

/// Write the figure as PNG.
pub fn render(path: &Path, fig: &Figure) -> Result<(), PlotError> {
    ensure_font();
    let rows = fig.charts.len().div_ceil(fig.columns).max(1);
    let title_px = if fig.title.is_empty() { 0 } else { 40 };
    let size = (
        fig.panel_px.0 * fig.columns as u32,
        fig.panel_px.1 * rows as u32 + title_px,
    );
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err)?;
    let body = if fig.title.is_empty() {
        root.clone()
    } else {
        root.titled(&fig.title, ("sans-serif", 26))
            .map_err(draw_err)?
    };
    let areas = body.split_evenly((rows, fig.columns));
    for (chart, area) in fig.charts.iter().zip(areas.iter()) {
        draw_chart(area, chart)?;
    }
    root.present().map_err(draw_err)
}

fn bounds(chart: &Chart) -> Option<((f64, f64), (f64, f64))> {
    let pts = chart
        .series
        .iter()
        .flat_map(|s| s.points.iter())
        .chain(chart.polygons.iter().flat_map(|p| p.vertices.iter()))
        .filter(|(x, y)| x.is_finite() && y.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    let mut any = false;
    for &(x, y) in pts {
        any = true;
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !any {
        return None;
    }
    let pad = |a: f64, b: f64| {
        let span = (b - a).abs().max(1e-9 * a.abs().max(1.0)).max(1e-12);
        (a - 0.05 * span, b + 0.05 * span)
    };
    Some((pad(x0, x1), pad(y0, y1)))
}

fn draw_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    chart: &Chart,
) -> Result<(), PlotError> {
    let ((mut x0, mut x1), (mut y0, mut y1)) =
        bounds(chart).ok_or_else(|| PlotError::Empty(chart.title.clone()))?;
    if chart.equal_aspect {
        let (w, h) = area.dim_in_pixel();
        let (pw, ph) = ((w as f64 - 90.0).max(10.0), (h as f64 - 80.0).max(10.0));
        let scale = ((x1 - x0) / pw).max((y1 - y0) / ph);
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        (x0, x1) = (cx - 0.5 * scale * pw, cx + 0.5 * scale * pw);
        (y0, y1) = (cy - 0.5 * scale * ph, cy + 0.5 * scale * ph);
    }
    let mut ctx = ChartBuilder::on(area)
        .caption(&chart.title, ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(draw_err)?;
    ctx.configure_mesh()
        .x_desc(&chart.x_label)
        .y_desc(&chart.y_label)
        .label_style(("sans-serif", 13))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(draw_err)?;
    let mut legend = false;
    for (i, p) in chart.polygons.iter().enumerate() {
        let c = p.color.unwrap_or(PALETTE[i % PALETTE.len()]);
        let mut closed = p.vertices.clone();
        if let Some(&first) = p.vertices.first() {
            closed.push(first);
        }
        ctx.draw_series(std::iter::once(plotters::element::Polygon::new(
            p.vertices.clone(),
            c.mix(0.25).filled(),
        )))
        .map_err(draw_err)?;
        let outline = ctx
            .draw_series(LineSeries::new(closed, c.stroke_width(2)))
            .map_err(draw_err)?;
        if !p.label.is_empty() {
            legend = true;
            outline.label(&p.label).legend(move |(x, y)| {
                Rectangle::new([(x, y - 5), (x + 16, y + 5)], c.mix(0.5).filled())
            });
        }
    }
    for (i, s) in chart.series.iter().enumerate() {
        let c = s.color.unwrap_or(PALETTE[i % PALETTE.len()]);
        let w = if s.width == 0 { 2 } else { s.width };
        let pts = s
            .points
            .iter()
            .copied()
            .filter(|(x, y)| x.is_finite() && y.is_finite());
        let drawn = if s.markers {
            ctx.draw_series(pts.map(|p| Circle::new(p, w + 2, c.filled())))
                .map_err(draw_err)?
        } else {
            ctx.draw_series(LineSeries::new(pts, c.stroke_width(w)))
                .map_err(draw_err)?
        };
        if !s.label.is_empty() {
            legend = true;
            drawn
                .label(&s.label)
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], c.stroke_width(2)));
        }
    }
    if legend {
        ctx.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .label_font(("sans-serif", 13))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(draw_err)?;
    }
    Ok(())
}

/// One chart of several time series.
pub fn line_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: Vec<Series>,
) -> Result<(), PlotError> {
    let chart = Chart {
        title: title.into(),
        x_label: x_label.into(),
        y_label: y_label.into(),
        series,
        ..Chart::default()
    };
    render(path, &Figure::new("", vec![chart], 1))
}

/// x-y paths overlaid at equal scale (flown path against the reference, say).
pub fn xy_paths(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: Vec<Series>,
) -> Result<(), PlotError> {
    let chart = Chart {
        title: title.into(),
        x_label: x_label.into(),
        y_label: y_label.into(),
        series,
        equal_aspect: true,
        ..Chart::default()
    };
    let mut fig = Figure::new("", vec![chart], 1);
    fig.panel_px = (900, 500);
    render(path, &fig)
}

/// Filled 2-D polygons (sets, regions) on one chart.
pub fn polygon_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    polygons: Vec<Polygon>,
) -> Result<(), PlotError> {
    let chart = Chart {
        title: title.into(),
        x_label: x_label.into(),
        y_label: y_label.into(),
        polygons,
        ..Chart::default()
    };
    render(path, &Figure::new("", vec![chart], 1))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> std::path::PathBuf {
        std::env::temp_dir().join(format!("quad-plots-{}-{name}.png", std::process::id()))
    }

    fn is_png(path: &Path) -> bool {
        let bytes = std::fs::read(path).unwrap();
        bytes.len() > 1000 && bytes.starts_with(&[0x89, b'P', b'N', b'G'])
    }

    #[test]
    fn writes_a_line_chart_with_text() {
        let p = tmp("line");
        let sine: Vec<_> = (0..100)
            .map(|i| (i as f64 * 0.1, (i as f64 * 0.1).sin()))
            .collect();
        line_chart(&p, "sine", "t [s]", "y", vec![Series::new("sin", sine)]).unwrap();
        assert!(is_png(&p));
        std::fs::remove_file(p).ok();
    }

    #[test]
    fn writes_paths_polygons_and_a_grid() {
        let p = tmp("grid");
        let square = Polygon {
            label: "set".into(),
            vertices: vec![(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)],
            color: None,
        };
        let charts = vec![
            Chart {
                title: "path".into(),
                series: vec![Series::new(
                    "flown",
                    vec![(0.0, 0.0), (1.0, 2.0), (3.0, 1.0)],
                )],
                equal_aspect: true,
                ..Chart::default()
            },
            Chart {
                title: "set".into(),
                polygons: vec![square],
                ..Chart::default()
            },
        ];
        render(&p, &Figure::new("two panels", charts, 2)).unwrap();
        assert!(is_png(&p));
        if std::env::var_os("KEEP_PLOTS").is_none() {
            std::fs::remove_file(p).ok();
        }
    }

    #[test]
    fn empty_chart_is_an_error_not_a_panic() {
        let p = tmp("empty");
        let err = line_chart(
            &p,
            "nothing",
            "",
            "",
            vec![Series::new("nan", vec![(f64::NAN, 1.0)])],
        );
        assert!(matches!(err, Err(PlotError::Empty(_))));
    }
}
