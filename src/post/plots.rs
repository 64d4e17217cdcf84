//! Line plots as PNG and SVG (plotters, with an embedded DejaVu font so no system fonts are needed).
//!
//! One general chart — named series of (x, y) points, drawn as lines or markers, over optional
//! shaded x bands — covers every figure the tool makes: W_tip vs stroke phase (paper Fig. 5),
//! force terms vs stroke phase (Fig. 7), peak and harmonics vs frequency (Fig. 6), sweeps.

use super::output::{write_atomic, OutputError};
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    Line,
    Dashed,
    Markers,
    LineMarkers,
}

/// One named series.
#[derive(Debug, Clone)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    pub style: Style,
}

impl Series {
    pub fn new(name: &str, points: Vec<(f64, f64)>, style: Style) -> Series {
        Series {
            name: name.to_string(),
            points,
            style,
        }
    }
}

/// A chart: title, axis labels, series, and shaded x intervals (e.g. downstrokes).
#[derive(Debug, Clone, Default)]
pub struct Chart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub bands: Vec<(f64, f64)>,
    /// Multiply y values by this for display (e.g. 100 for cm) — the label should say so.
    pub y_scale: f64,
}

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

impl Chart {
    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let s = if self.y_scale == 0.0 { 1.0 } else { self.y_scale };
        let mut xr = (f64::INFINITY, f64::NEG_INFINITY);
        let mut yr = (f64::INFINITY, f64::NEG_INFINITY);
        for p in self.series.iter().flat_map(|s| s.points.iter()) {
            if p.0.is_finite() && p.1.is_finite() {
                xr = (xr.0.min(p.0), xr.1.max(p.0));
                yr = (yr.0.min(p.1 * s), yr.1.max(p.1 * s));
            }
        }
        if !xr.0.is_finite() {
            xr = (0.0, 1.0);
            yr = (0.0, 1.0);
        }
        let pad = |r: (f64, f64), f: f64| {
            let d = (r.1 - r.0).abs().max(1e-12 * r.1.abs().max(1e-300)).max(1e-30);
            (r.0 - f * d, r.1 + f * d)
        };
        (pad(xr, 0.02).max_width(), pad(yr, 0.08))
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, plotters::coord::Shift>) -> Result<(), String> {
        let err = |e: &dyn std::fmt::Display| e.to_string();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let s = if self.y_scale == 0.0 { 1.0 } else { self.y_scale };
        let (xr, yr) = self.ranges();
        let mut chart = ChartBuilder::on(&root)
            .caption(&self.title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(|e| err(&e))?;
        for (a, b) in &self.bands {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(a.max(xr.0), yr.0), (b.min(xr.1), yr.1)],
                    RGBColor(215, 215, 215).mix(0.5).filled(),
                )))
                .map_err(|e| err(&e))?;
        }
        for (i, ser) in self.series.iter().enumerate() {
            let color = PALETTE[i % PALETTE.len()];
            let pts: Vec<(f64, f64)> = ser
                .points
                .iter()
                .filter(|p| p.0.is_finite() && p.1.is_finite())
                .map(|p| (p.0, p.1 * s))
                .collect();
            let style = color.stroke_width(2);
            let anno = match ser.style {
                Style::Line | Style::LineMarkers => chart
                    .draw_series(LineSeries::new(pts.clone(), style))
                    .map_err(|e| err(&e))?,
                Style::Dashed => chart
                    .draw_series(DashedLineSeries::new(pts.clone(), 8, 5, style))
                    .map_err(|e| err(&e))?,
                Style::Markers => chart
                    .draw_series(pts.iter().map(|p| Circle::new(*p, 5, color.filled())))
                    .map_err(|e| err(&e))?,
            };
            anno.label(ser.name.clone()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(3))
            });
            if ser.style == Style::LineMarkers {
                chart
                    .draw_series(pts.iter().map(|p| Circle::new(*p, 4, color.filled())))
                    .map_err(|e| err(&e))?;
            }
        }
        if self.series.len() > 1 || self.series.iter().any(|s| !s.name.is_empty()) {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(|e| err(&e))?;
        }
        root.present().map_err(|e| err(&e))?;
        Ok(())
    }

    /// Writes `<stem>.png` and `<stem>.svg` into `dir`, each atomically.
    pub fn save(&self, dir: &Path, stem: &str) -> Result<(), OutputError> {
        register_font();
        let size = (960, 600);
        let png = dir.join(format!("{stem}.png"));
        let tmp = dir.join(format!(".{stem}.tmp{}.png", std::process::id()));
        let encode = |message: String| OutputError::Encode {
            path: png.clone(),
            message,
        };
        {
            let root = BitMapBackend::new(&tmp, size).into_drawing_area();
            self.draw(root).map_err(|m| {
                let _ = std::fs::remove_file(&tmp);
                encode(m)
            })?;
        }
        std::fs::rename(&tmp, &png).map_err(|cause| {
            let _ = std::fs::remove_file(&tmp);
            OutputError::Io {
                path: png.clone(),
                cause,
            }
        })?;
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
            self.draw(root).map_err(encode)?;
        }
        write_atomic(&dir.join(format!("{stem}.svg")), svg.as_bytes())
    }
}

trait MaxWidth {
    fn max_width(self) -> Self;
}

impl MaxWidth for (f64, f64) {
    fn max_width(self) -> Self {
        if self.1 > self.0 {
            self
        } else {
            (self.0 - 0.5, self.1 + 0.5)
        }
    }
}
