//! Sizes and colours shared by every figure.
//!
//! Series use the Okabe–Ito colour-blind-safe palette (yellow left out: too
//! little contrast on white) and, in line charts, distinct marker shapes too,
//! so the figures survive grey-scale printing. Heat maps use viridis.

use plotters::style::RGBColor;

/// Free space around the figure, px.
pub const MARGIN: f64 = 22.0;
pub const TITLE_SIZE: f64 = 30.0;
/// Smallest size a title shrinks to before it is wrapped further.
pub const MIN_TITLE_SIZE: f64 = 20.0;
/// Axis descriptions.
pub const LABEL_SIZE: f64 = 25.0;
pub const TICK_SIZE: f64 = 21.0;
pub const LEGEND_SIZE: f64 = 20.0;
/// Smallest size a label shrinks to before it is shortened with "…".
pub const MIN_TEXT_SIZE: f64 = 15.0;
/// Tick marks point outwards by this many px.
pub const TICK_LEN: f64 = 7.0;
/// Line height of multi-line text, in font sizes.
pub const LINE_SPACING: f64 = 1.22;

/// Okabe & Ito (2008) colour-blind-safe palette, without yellow.
const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),   // blue
    RGBColor(213, 94, 0),    // vermillion
    RGBColor(0, 158, 115),   // bluish green
    RGBColor(204, 121, 167), // reddish purple
    RGBColor(230, 159, 0),   // orange
    RGBColor(86, 180, 233),  // sky blue
    RGBColor(0, 0, 0),       // black
];
pub const TEXT: RGBColor = RGBColor(0, 0, 0);
pub const NOTE_TEXT: RGBColor = RGBColor(80, 80, 80);
pub const AXIS: RGBColor = RGBColor(0, 0, 0);
pub const GRID: RGBColor = RGBColor(222, 222, 222);
pub const GRID_MINOR: RGBColor = RGBColor(240, 240, 240);
pub const LEGEND_BORDER: RGBColor = RGBColor(170, 170, 170);
/// Where a log axis breaks between its zero slot and its decades.
pub const BREAK_LINE: RGBColor = RGBColor(190, 190, 190);
pub const MISSING_FILL: RGBColor = RGBColor(214, 214, 214);
pub const MISSING_HATCH: RGBColor = RGBColor(140, 140, 140);
pub const MISSING_TEXT: RGBColor = RGBColor(60, 60, 60);
/// Error-bar and band swatches of the legend.
pub const CI_SWATCH: RGBColor = RGBColor(90, 90, 90);
/// Reference lines: colour and (dash, gap) in px.
pub const REF_STYLES: [(RGBColor, (u32, u32)); 4] = [
    (RGBColor(40, 40, 40), (12, 7)),
    (RGBColor(40, 40, 40), (3, 5)),
    (RGBColor(110, 110, 110), (18, 6)),
    (RGBColor(110, 110, 110), (6, 4)),
];
/// Phase bands of learning curves (alternating), their boundaries and the zero line.
pub const PHASE_FILLS: [RGBColor; 2] = [RGBColor(238, 238, 238), RGBColor(222, 222, 222)];
pub const PHASE_EDGE: RGBColor = RGBColor(150, 150, 150);
pub const PHASE_LEADER: RGBColor = RGBColor(120, 120, 120);
pub const ZERO_LINE: RGBColor = RGBColor(60, 60, 60);

/// Marker shapes of line-chart series, in order of use.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Marker {
    Circle,
    Square,
    TriangleUp,
    Diamond,
    TriangleDown,
    /// An ×: where every replicate of a point fell (not a series marker).
    Cross,
}
const MARKERS: [Marker; 5] =
    [Marker::Circle, Marker::Square, Marker::TriangleUp, Marker::Diamond, Marker::TriangleDown];

/// Colour of the `i`-th series.
pub fn series_color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Marker of the `i`-th series.
pub fn series_marker(i: usize) -> Marker {
    MARKERS[i % MARKERS.len()]
}

/// Relative luminance (0 black, 1 white): which text colour reads on a fill.
pub fn luminance(c: RGBColor) -> f64 {
    (0.2126 * f64::from(c.0) + 0.7152 * f64::from(c.1) + 0.0722 * f64::from(c.2)) / 255.0
}
