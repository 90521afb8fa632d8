//! The demo's figure: the flown path over the reference (top view) and the altitude over time.

use crate::truth::TruthSample;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

static FONT: Once = Once::new();

/// Register the embedded DejaVu Sans as plotters' "sans-serif" (no system font library needed).
pub fn register_font() {
    FONT.call_once(|| {
        // The bytes are a valid TTF shipped in the repository; failure would mean a corrupt checkout.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            include_bytes!("../../assets/fonts/DejaVuSans.ttf"),
        );
    });
}

/// Why the figure could not be written.
#[derive(Debug, thiserror::Error)]
#[error("plotting {0}: {1}")]
pub struct PlotError(String, String);

fn span(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    if lo.is_finite() {
        let pad = ((hi - lo) * 0.08).max(0.1);
        (lo - pad, hi + pad)
    } else {
        (0.0, 1.0)
    }
}

/// Write a PNG with the top view (flown vs reference) and altitude over time.
pub fn path_figure(
    path: &Path,
    title: &str,
    reference: &[[f64; 3]],
    flown: &[TruthSample],
) -> Result<(), PlotError> {
    register_font();
    let err = |e: &dyn std::fmt::Display| PlotError(path.display().to_string(), e.to_string());
    let root = BitMapBackend::new(path, (1400, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let root = root
        .titled(title, ("sans-serif", 24))
        .map_err(|e| err(&e))?;
    let (left, right) = root.split_horizontally(800);

    let xs = span(
        reference
            .iter()
            .map(|p| p[0])
            .chain(flown.iter().map(|s| s.pos_enu_m[0])),
    );
    let ys = span(
        reference
            .iter()
            .map(|p| p[1])
            .chain(flown.iter().map(|s| s.pos_enu_m[1])),
    );
    let mut top = ChartBuilder::on(&left)
        .caption("top view (ENU)", ("sans-serif", 18))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(xs.0..xs.1, ys.0..ys.1)
        .map_err(|e| err(&e))?;
    top.configure_mesh()
        .x_desc("east [m]")
        .y_desc("north [m]")
        .draw()
        .map_err(|e| err(&e))?;
    top.draw_series(LineSeries::new(
        reference.iter().map(|p| (p[0], p[1])),
        RGBColor(150, 150, 150).stroke_width(4),
    ))
    .map_err(|e| err(&e))?
    .label("reference")
    .legend(|(x, y)| {
        PathElement::new(
            vec![(x, y), (x + 20, y)],
            RGBColor(150, 150, 150).stroke_width(4),
        )
    });
    top.draw_series(LineSeries::new(
        flown.iter().map(|s| (s.pos_enu_m[0], s.pos_enu_m[1])),
        BLUE.stroke_width(2),
    ))
    .map_err(|e| err(&e))?
    .label("flown (truth)")
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
    top.draw_series(
        reference
            .iter()
            .map(|p| Circle::new((p[0], p[1]), 4, RED.filled())),
    )
    .map_err(|e| err(&e))?;
    top.configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| err(&e))?;

    let ts = span(flown.iter().map(|s| s.t_s));
    let zs = span(
        flown
            .iter()
            .map(|s| s.pos_enu_m[2])
            .chain(reference.iter().map(|p| p[2])),
    );
    let mut alt = ChartBuilder::on(&right)
        .caption("altitude", ("sans-serif", 18))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(ts.0..ts.1, zs.0..zs.1)
        .map_err(|e| err(&e))?;
    alt.configure_mesh()
        .x_desc("simulated time [s]")
        .y_desc("up [m]")
        .draw()
        .map_err(|e| err(&e))?;
    alt.draw_series(LineSeries::new(
        flown.iter().map(|s| (s.t_s, s.pos_enu_m[2])),
        BLUE.stroke_width(2),
    ))
    .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_a_png() {
        let dir = std::env::temp_dir().join(format!("mpc-sitl-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("path.png");
        let reference = [[0.0, 0.0, 2.0], [1.0, 1.0, 3.0]];
        let flown: Vec<TruthSample> = (0..50)
            .map(|i| TruthSample {
                t_s: i as f64 * 0.1,
                pos_enu_m: [i as f64 / 50.0, i as f64 / 50.0, 2.0 + i as f64 / 50.0],
                roll_pitch_rad: [0.0; 2],
                u: [0.7; 4],
                extra_mass_kg: 0.0,
                landed: false,
            })
            .collect();
        path_figure(&file, "test", &reference, &flown).unwrap();
        let bytes = std::fs::read(&file).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        assert!(
            bytes.len() > 10_000,
            "a real picture, not an empty canvas: {} bytes",
            bytes.len()
        );
    }
}
