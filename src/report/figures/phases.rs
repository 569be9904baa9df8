//! The names of a protocol's phases above learning curves.
//!
//! Written by hand (plotters has no annotation placement): each name is
//! centred over its band, shrunk a little if that makes it fit, moved to a
//! further row if it would overlap another, and joined to a band narrower
//! than the name by a short leader line.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::canvas::{Canvas, Drawn, OrDraw, text_width};
use super::learning_curves::Phase;
use super::scale::Scale;
use super::style::{LEGEND_SIZE, PHASE_LEADER, TEXT};
use super::text::ellipsize;

/// Height of a row of phase names, px.
pub const ROW_H: f64 = LEGEND_SIZE * 1.35;

/// A placed phase name: centre (px from the plot's left edge), row, size,
/// text, and the band's centre when the name is wider than its band.
pub struct PhaseLabel {
    x: f64,
    pub row: usize,
    size: f64,
    text: String,
    leader: Option<f64>,
}

/// Places the phase names over an axis `plot_w` px wide.
pub fn place_names(phases: &[Phase], x: &Scale, plot_w: f64) -> Vec<PhaseLabel> {
    let px = |v: f64| (v - x.u0) / (x.u1 - x.u0) * plot_w;
    let mut placed: Vec<(PhaseLabel, f64, f64)> = Vec::new(); // name, left, right
    for p in phases.iter().filter(|p| !p.label.is_empty() && p.start.is_finite() && p.end.is_finite()) {
        let (l, r) = (px(p.start.min(p.end)).max(0.0), px(p.start.max(p.end)).min(plot_w));
        if r <= l {
            continue;
        }
        // Shrink a little if that makes the name fit its band; otherwise keep the size.
        let band_w = (r - l) - 6.0;
        let size = (17..=20).rev().map(f64::from).find(|&s| text_width(&p.label, s) <= band_w).unwrap_or(LEGEND_SIZE);
        let text = ellipsize(&p.label, size, plot_w.max(20.0));
        let tw = text_width(&text, size);
        let leader = (tw > band_w).then_some((l + r) / 2.0);
        let cx = ((l + r) / 2.0).clamp(tw / 2.0, (plot_w - tw / 2.0).max(tw / 2.0));
        let (tl, tr) = (cx - tw / 2.0, cx + tw / 2.0);
        let row = (0..).find(|&row| !placed.iter().any(|(n, ol, or)| n.row == row && tl < or + 10.0 && tr > ol - 10.0));
        placed.push((PhaseLabel { x: cx, row: row.unwrap_or(0), size, text, leader }, tl, tr));
    }
    placed.into_iter().map(|p| p.0).collect()
}

/// The phase names in the strip above the upper panel; `x0`, `y0`: the
/// upper plot's top left corner in `area`.
pub fn draw_names<DB: DrawingBackend>(
    c: &Canvas<DB>,
    area: &DrawingArea<DB, Shift>,
    names: &[PhaseLabel],
    (x0, y0): (f64, f64),
) -> Drawn {
    let cy = |row: usize| y0 - 6.0 - (row as f64 + 0.5) * ROW_H;
    let boxes: Vec<(f64, f64, f64, f64)> = (names.iter())
        .map(|n| {
            let hw = 0.5 * text_width(&n.text, n.size) + 3.0;
            (n.x - hw, cy(n.row) - 0.6 * n.size, n.x + hw, cy(n.row) + 0.6 * n.size)
        })
        .collect();
    for (i, n) in names.iter().enumerate() {
        let style = c.text(n.size, TEXT).pos(Pos::new(HPos::Center, VPos::Center));
        area.draw(&Text::new(n.text.clone(), px((x0 + n.x, cy(n.row))), style)).or_draw()?;
        let Some(bx) = n.leader else { continue };
        // A leader from just below the name to the panel at the band's
        // centre, left out if it would cross another name.
        let ya = cy(n.row) + 0.45 * n.size;
        let hw = 0.5 * text_width(&n.text, n.size);
        let xa = bx.clamp(n.x - hw, n.x + hw);
        let crosses = (boxes.iter().enumerate())
            .any(|(j, b)| j != i && b.0 <= bx.max(xa) && b.2 >= bx.min(xa) && b.1 <= y0 && b.3 >= ya);
        if !crosses {
            let leader =
                PathElement::new(vec![px((x0 + xa, ya)), px((x0 + bx, y0 - 1.0))], PHASE_LEADER.stroke_width(1));
            area.draw(&leader).or_draw()?;
        }
    }
    Ok(())
}

fn px((x, y): (f64, f64)) -> (i32, i32) {
    (x.round() as i32, y.round() as i32)
}
