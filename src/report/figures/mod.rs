//! Publication figures of a report, drawn with plotters: learning against
//! unresolved noise (docs/model.md §6) and the gait metrics of docs/model.md
//! §8 over strides.
//!
//! One file per figure kind, each taking one spec struct and writing
//! `<stem>.svg` and `<stem>.png` (1200 × 800 px, white background):
//!
//! * [`line_chart`] ([`LineChart`]): breakdown curves, line + markers + 95 %
//!   CI error bars, dashed reference lines, optional log axes;
//! * [`heat_map`] ([`HeatMap`]): a categorical grid coloured by a value, with
//!   a colour bar and hatched cells where there is no data;
//! * [`learning_curves`] ([`LearningCurves`]): two stacked panels sharing the
//!   stride axis, with the protocol's phases as shaded bands;
//! * [`tongue`] ([`Tongue`]): heat-map panels on one colour scale, side by
//!   side or in a grid (the Arnold tongue of entrainment);
//! * [`indices`] ([`Indices`]): sensitivity indices per parameter with
//!   their 95 % ranges.
//!
//! Shared pieces: `canvas` (the two backends, the embedded font, the files),
//! `style` (sizes, palette, markers), `text` (titles and fitted labels),
//! `scale` and `ticks` (axes in scale units and their ticks), `mesh`
//! (plotters' mesh in one style), `legend` (plotters' series labels, their
//! swatches and the series markers), `phases` (phase names over learning
//! curves).
//!
//! plotters' chart layer does the charting: `ChartBuilder` lays out the
//! plotting and label areas, `configure_mesh` draws axes, tick marks, tick
//! labels, grids and axis descriptions, elements (`PathElement`, `ErrorBar`,
//! `Rectangle`, `Polygon`, `Text`) are drawn in data coordinates, and
//! `configure_series_labels` draws every legend entry. What is hand-written,
//! and why, is said in the module that does it: titles that wrap (`text`),
//! the zero slot of log axes and tick sets that do not overlap (`scale`,
//! `ticks`), markers, swatches and the hatch of missing cells as one element
//! and legends in rows (`legend`), the placement of phase names (`phases`).
//!
//! # Conventions
//!
//! * **Numbers** are written by [`crate::report::format`]: one notation rule
//!   (scientific below 1e−3 and from 1e4 on) for every label; tick labels use
//!   a true minus sign (U+2212).
//! * **Robustness.** Non-finite points are skipped and break lines; empty
//!   series, empty inputs and all-equal data are drawn (padded axes, a "no
//!   data" note) instead of failing. Mismatched lengths are
//!   [`FigureError::InvalidInput`], and nothing is written for them. Nothing
//!   here panics on user data.
//! * **What stands behind a figure** is said on it: a footnote strip below
//!   the plot (`Figure::footnote`), and in the SVG an invisible hover layer
//!   (`<g class="gs-hover">`, one `<circle>` or `<rect>` with a `<title>`
//!   per marker or heat-map cell) that shows each value where the pointer
//!   is. Drawing returns a [`Rendered`]: the SVG text, which is the `.svg`
//!   file's bytes, and the number of hover targets.
//! * **Determinism.** The same input gives byte-identical SVG and PNG files
//!   (no timestamps, no hash-map iteration, no randomness).

mod canvas;
mod heat_map;
mod indices;
mod learning_curves;
mod legend;
mod line_chart;
mod mesh;
mod phases;
mod scale;
mod style;
mod text;
mod ticks;
mod tongue;

use std::path::PathBuf;

pub use canvas::{DrawError, Hover, Rendered, files};
pub use heat_map::{HeatMap, heat_map};
pub use indices::{Indices, indices};
pub use learning_curves::{LearningCurves, Palette, Panel, Phase, learning_curves};
pub use line_chart::{LineChart, RefLine, line_chart};
pub use tongue::{Tongue, tongue};

/// One curve with optional confidence bounds.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Series {
    /// Legend entry, e.g. `"α = 1e-4"`.
    pub label: String,
    /// x coordinates (same length as `y`).
    pub x: Vec<f64>,
    /// y coordinates; non-finite values are skipped and break the line.
    pub y: Vec<f64>,
    /// Lower 95 % CI bound per point (same length as `y`), if known.
    pub y_low: Option<Vec<f64>>,
    /// Upper 95 % CI bound per point (same length as `y`), if known.
    pub y_high: Option<Vec<f64>>,
    /// Per point (same length as `y`): whether every replicate behind it
    /// fell, so that it has no value; a line chart marks such points with an
    /// × at the bottom of the plot instead of leaving them out unsaid.
    pub all_fell: Option<Vec<bool>>,
    /// Per point (same length as `y`): the text a pointer over its marker
    /// shows in the SVG ("" for none).
    pub hover: Option<Vec<String>>,
}

impl Series {
    /// The x of each point where every replicate fell (finite x only).
    fn fell_points(&self) -> impl Iterator<Item = f64> + '_ {
        self.fell_indices().map(|i| self.x[i])
    }

    /// The index of each point where every replicate fell (finite x only).
    fn fell_indices(&self) -> impl Iterator<Item = usize> + '_ {
        let fell = self.all_fell.iter().flatten();
        self.x.iter().zip(fell).enumerate().filter(|(_, (x, f))| **f && x.is_finite()).map(|(i, _)| i)
    }

    /// The hover text of point `i` ("" for none).
    fn hover_text(&self, i: usize) -> String {
        self.hover.as_ref().and_then(|h| h.get(i)).cloned().unwrap_or_default()
    }

    fn has_ci(&self) -> bool {
        self.y_low.is_some() || self.y_high.is_some()
    }

    fn validate(&self) -> Result<(), FigureError> {
        let invalid = |what: &str, n: usize| {
            FigureError::InvalidInput(format!(
                "series {:?}: {n} {what} values but {} y values",
                self.label,
                self.y.len()
            ))
        };
        if self.x.len() != self.y.len() {
            return Err(invalid("x", self.x.len()));
        }
        for (name, b) in [("y_low", &self.y_low), ("y_high", &self.y_high)] {
            if let Some(b) = b
                && b.len() != self.y.len()
            {
                return Err(invalid(name, b.len()));
            }
        }
        match (&self.all_fell, &self.hover) {
            (Some(f), _) if f.len() != self.y.len() => Err(invalid("all_fell", f.len())),
            (_, Some(h)) if h.len() != self.y.len() => Err(invalid("hover", h.len())),
            _ => Ok(()),
        }
    }
}

/// The values of the points that can be drawn (x and y both finite): their
/// x, their y, and their finite CI bounds.
fn drawable_values(series: &[Series]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let (mut xs, mut ys, mut bounds) = (Vec::new(), Vec::new(), Vec::new());
    for s in series {
        for (i, (&x, &y)) in s.x.iter().zip(&s.y).enumerate() {
            if !(x.is_finite() && y.is_finite()) {
                continue;
            }
            xs.push(x);
            ys.push(y);
            let b = [&s.y_low, &s.y_high].into_iter().flatten().filter_map(|b| b.get(i).copied());
            bounds.extend(b.filter(|v| v.is_finite()));
        }
    }
    (xs, ys, bounds)
}

/// Title, axis labels and axis scales of a chart.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Axes {
    /// Figure title (wrapped to at most two lines, shrunk if needed).
    pub title: String,
    /// x-axis label including units.
    pub x_label: String,
    /// y-axis label including units.
    pub y_label: String,
    /// Logarithmic x axis (base 10).
    pub log_x: bool,
    /// Logarithmic y axis (base 10).
    pub log_y: bool,
}

/// Errors of the figure functions.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// The input data is inconsistent (e.g. `x` and `y` of different lengths).
    #[error("invalid figure input: {0}")]
    InvalidInput(String),
    /// The embedded font could not be loaded by plotters.
    #[error("font error: the embedded DejaVuSans.ttf could not be parsed")]
    Font,
    /// plotters reported a drawing error.
    #[error("drawing failed: {0}")]
    Draw(DrawError),
    /// A file or folder could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The file or folder that failed.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The PNG encoder failed.
    #[error("PNG encoding failed for {}: {message}", path.display())]
    Png {
        /// The PNG file being written.
        path: PathBuf,
        /// The encoder's message.
        message: String,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_input_messages() {
        let s = Series { label: "a".into(), x: vec![1.0, 2.0], y: vec![1.0], ..Default::default() };
        assert_eq!(
            s.validate().unwrap_err().to_string(),
            "invalid figure input: series \"a\": 2 x values but 1 y values"
        );
        let s = Series {
            label: "b".into(),
            x: vec![1.0],
            y: vec![1.0],
            y_low: Some(vec![]),
            y_high: None,
            ..Default::default()
        };
        assert_eq!(
            s.validate().unwrap_err().to_string(),
            "invalid figure input: series \"b\": 0 y_low values but 1 y values"
        );
        let e = FigureError::Io { path: "f/x.svg".into(), source: std::io::Error::other("denied") };
        assert_eq!(e.to_string(), "cannot write f/x.svg: denied");
    }
}
