//! Heat maps side by side (or in a grid) on one shared colour scale: the
//! Arnold tongue of entrainment (docs/model.md §7.2), one panel per learner
//! mode, each the share of replicates locked over pulse period (columns) and
//! magnitude (rows).
//!
//! Each panel is a [`HeatMap`] drawn by the heat map's own code into its part
//! of the canvas, under its own title and without a colour bar; the figure
//! draws one colour bar for all of them and, where any panel has hatched
//! cells, one note saying what they mean. Panels go side by side up to three,
//! else in a grid of ⌈√n⌉ columns, filled row by row from the top left.

use std::path::Path;

use plotters::prelude::*;

use super::FigureError;
use super::canvas::{self, Canvas, Drawn, Figure, Rendered};
use super::heat_map::{self, HeatMap, PanelStyle};
use super::legend::{self, Entry, Swatch};
use super::mesh;
use super::style::{LABEL_SIZE, LINE_SPACING, MARGIN, MIN_TEXT_SIZE};
use super::text;

/// Panels on one colour scale: a title, the colour bar's label and range,
/// and the panels (each titled; the panels' own titles name their mode).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Tongue {
    pub title: String,
    /// Label of the shared colour bar.
    pub z_label: String,
    /// The shared colour range, e.g. (0, 1) for a share.
    pub z_range: (f64, f64),
    pub panels: Vec<HeatMap>,
    /// One line below the plot: what stands behind it ("" for none).
    pub footnote: String,
}

/// Writes `tongue` as `<stem>.svg` and `<stem>.png` (parent folders created).
pub fn tongue(stem: &Path, tongue: &Tongue) -> Result<Rendered, FigureError> {
    canvas::render(stem, tongue)
}

/// Space for the note on hatched cells, px.
const NOTE_H: f64 = 40.0;
const MISSING_NOTE: &str = "hatched grey cells (n/a): no job at that period and magnitude";

impl Tongue {
    /// Columns and rows of the panel grid.
    fn grid(&self) -> (usize, usize) {
        let n = self.panels.len().max(1);
        let cols = if n <= 3 { n } else { (n as f64).sqrt().ceil() as usize };
        (cols, n.div_ceil(cols))
    }

    fn has_missing(&self) -> bool {
        self.panels.iter().flat_map(|p| p.z.iter().flatten()).any(|v| !v.is_finite())
    }
}

impl Figure for Tongue {
    fn footnote(&self) -> &str {
        &self.footnote
    }

    fn validate(&self) -> Result<(), FigureError> {
        if self.panels.is_empty() {
            return Err(FigureError::InvalidInput("the tongue figure has no panels".into()));
        }
        let (lo, hi) = self.z_range;
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(FigureError::InvalidInput(format!("the tongue's colour range {lo} .. {hi} is empty")));
        }
        self.panels.iter().try_for_each(Figure::validate)
    }

    fn draw<DB: DrawingBackend>(&self, c: &Canvas<DB>) -> Drawn {
        let body = text::title(c, &self.title)?;
        let (w, h) = body.dim_in_pixel();
        let (w, h) = (f64::from(w), f64::from(h));
        let note_h = if self.has_missing() { NOTE_H } else { 0.0 };
        // The bar spans the plots, from below a one-line panel title to the last row's x axis.
        let title_h = MARGIN + LABEL_SIZE * LINE_SPACING + 10.0;
        let bottom = MARGIN + note_h + mesh::bottom_area(None) + LABEL_SIZE * LINE_SPACING;
        let (cols, rows) = self.grid();
        let bar = heat_map::colour_scale(&self.z_label, self.z_range, h - title_h - heat_map::TOP - bottom);
        let (grid_area, bar_area) = body.split_horizontally((w - bar.2 - MARGIN).round() as i32);
        let panels_area = grid_area.margin(0, note_h.round() as i32, 0, 0);
        let areas = panels_area.split_evenly((rows, cols));
        let style = PanelStyle { z_range: Some(self.z_range), colour_bar: false, missing_note: false };
        for (panel, area) in self.panels.iter().zip(&areas) {
            let sub = text::title_in(c, area, &panel.title, (LABEL_SIZE, MIN_TEXT_SIZE))?;
            panel.draw_in(c, &sub, style)?;
        }
        let bar_area = bar_area.margin(title_h.round() as i32, 0, 0, 0);
        heat_map::draw_bar(c, &bar_area, (&bar.0, &bar.1, bar.2), bottom)?;
        if note_h > 0.0 {
            let entries = [Entry { label: MISSING_NOTE.into(), swatch: Swatch::Missing }];
            let x = (w - legend::width(&entries)) / 2.0;
            let below = body.margin((h - MARGIN - note_h).round() as i32, 0, 0, 0);
            legend::draw(c, &below, &entries, (x.round() as i32, 0))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn panel(title: &str, z: Vec<Vec<f64>>) -> HeatMap {
        HeatMap {
            title: title.into(),
            x_label: "pulse period (s)".into(),
            y_label: "pulse magnitude".into(),
            z_label: String::new(),
            x_values: vec![3.70, 3.71, 3.72],
            y_values: vec![0.05, 0.1],
            z,
            ..Default::default()
        }
    }

    fn tongue_of(n: usize) -> Tongue {
        Tongue {
            title: "share of replicates locked".into(),
            z_label: "share locked".into(),
            z_range: (0.0, 1.0),
            panels: (0..n).map(|i| panel(&format!("mode {i}"), vec![vec![0.0, 0.5, 1.0]; 2])).collect(),
            ..Default::default()
        }
    }

    #[test]
    fn panels_go_side_by_side_up_to_three_then_in_a_grid() {
        let grids: Vec<(usize, usize)> = [1, 2, 3, 4, 5, 7, 10].iter().map(|&n| tongue_of(n).grid()).collect();
        assert_eq!(grids, [(1, 1), (2, 1), (3, 1), (2, 2), (3, 2), (3, 3), (4, 3)]);
    }

    #[test]
    fn invalid_tongues_are_refused_with_what_is_wrong() {
        let msg = |t: &Tongue| t.validate().unwrap_err().to_string();
        assert_eq!(msg(&tongue_of(0)), "invalid figure input: the tongue figure has no panels");
        let mut t = tongue_of(1);
        t.z_range = (1.0, 1.0);
        assert_eq!(msg(&t), "invalid figure input: the tongue's colour range 1 .. 1 is empty");
        let mut t = tongue_of(2);
        t.panels[1].z.pop();
        assert_eq!(msg(&t), "invalid figure input: heat map has 1 rows of z but 2 y values");
    }

    #[test]
    fn drawn_twice_the_same_bytes() {
        let dir = tempfile::tempdir().unwrap();
        let mut t = tongue_of(5);
        t.panels[3].z[1][2] = f64::NAN;
        let bytes = |stem: &str| {
            let stem = dir.path().join(stem);
            tongue(&stem, &t).unwrap();
            canvas::files(&stem).map(|f| std::fs::read(f).unwrap())
        };
        let (a, b) = (bytes("a"), bytes("b"));
        assert!(a[0].starts_with(b"<svg") && a[1].starts_with(b"\x89PNG"));
        assert_eq!(a, b);
    }
}
