//! Axes, tick marks, tick labels, grid lines and axis descriptions: plotters'
//! mesh (`configure_mesh`) over two [`Scale`]s, in one style for every figure;
//! and the note of an empty plot.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::canvas::{Canvas, Drawn, OrDraw, text_width};
use super::legend::Chart;
use super::scale::Scale;
use super::style::{AXIS, GRID, GRID_MINOR, LABEL_SIZE, NOTE_TEXT, TEXT, TICK_LEN, TICK_SIZE};
use super::text::Fitted;

/// What the mesh of one chart shows.
pub struct Mesh<'s> {
    pub x: &'s Scale,
    pub y: &'s Scale,
    pub x_desc: Option<&'s Fitted>,
    pub y_desc: Option<&'s Fitted>,
    /// Grid lines at the ticks (and the minor grid).
    pub grid: bool,
    /// Tick labels on the x axis (off for the upper of stacked panels).
    pub x_labels: bool,
    /// The x axis at all (off for a colour bar).
    pub x_axis: bool,
}

/// Draws the mesh of `chart`.
pub fn draw<DB: DrawingBackend>(c: &Canvas<DB>, chart: &mut Chart<'_, DB>, m: &Mesh<'_>) -> Drawn {
    let fx = |u: &f64| if m.x_labels { m.x.label(*u) } else { String::new() };
    let fy = |u: &f64| m.y.label(*u);
    // One description style: the smaller of the two fitted sizes.
    let desc_size = [m.x_desc, m.y_desc].into_iter().flatten().map(|d| d.size).fold(LABEL_SIZE, f64::min);
    let mut mesh = chart.configure_mesh();
    mesh.x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .label_style(c.text(TICK_SIZE, TEXT))
        .axis_desc_style(c.text(desc_size, TEXT))
        .axis_style(AXIS.stroke_width(1))
        .bold_line_style(GRID.stroke_width(1))
        .light_line_style(GRID_MINOR.stroke_width(1))
        .set_all_tick_mark_size(TICK_LEN as i32);
    if !m.x_labels {
        // Tick marks without labels: the backends skip fully transparent text.
        mesh.x_label_style(c.font(TICK_SIZE).color(&TRANSPARENT));
    }
    if let Some(d) = m.x_desc.filter(|d| !d.text.is_empty()) {
        mesh.x_desc(d.text.clone());
    }
    if let Some(d) = m.y_desc.filter(|d| !d.text.is_empty()) {
        mesh.y_desc(d.text.clone());
    }
    if !m.grid {
        mesh.disable_mesh();
    }
    if !m.x_axis {
        mesh.disable_x_axis();
    }
    mesh.draw().or_draw()
}

/// Height of a bottom label area holding tick labels and `desc`, px: plotters
/// puts the labels two tick lengths below the axis and the description at the bottom.
pub fn bottom_area(desc: Option<&Fitted>) -> f64 {
    2.0 * TICK_LEN + TICK_SIZE + 10.0 + desc.map_or(0.0, Fitted::height)
}

/// Width of a left (or right) label area holding tick labels `label_w` px
/// wide and a rotated `desc`, px.
pub fn side_area(label_w: f64, desc: Option<&Fitted>) -> f64 {
    2.0 * TICK_LEN + label_w + 10.0 + desc.map_or(0.0, Fitted::height)
}

/// A "no data" note in the upper middle of an empty plot.
pub fn no_data<DB: DrawingBackend>(c: &Canvas<DB>, chart: &mut Chart<'_, DB>, x: &Scale, y: &Scale) -> Drawn {
    let at = ((x.u0 + x.u1) / 2.0, y.u1 - 0.35 * (y.u1 - y.u0));
    let hw = (text_width("no data", LABEL_SIZE) / 2.0 + 8.0).round() as i32;
    let hh = (0.6 * LABEL_SIZE).round() as i32;
    let style = c.text(LABEL_SIZE, NOTE_TEXT).pos(Pos::new(HPos::Center, VPos::Center));
    let note = EmptyElement::at(at)
        + Rectangle::new([(-hw, -hh), (hw, hh)], WHITE.filled())
        + Text::new("no data", (0, 0), style);
    chart.plotting_area().draw(&note).or_draw()
}
