//! Text that must fit: titles (centred, wrapped at word boundaries onto at
//! most two lines, shrunk if needed) and one-line labels (shrunk, then
//! shortened with "…").
//!
//! Written by hand: plotters' caption is one line that is neither wrapped nor
//! shrunk, and its `MultiLineText` breaks lines inside words and only
//! left-aligns.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::canvas::{Canvas, DrawError, OrDraw, text_width};
use super::style::{LINE_SPACING, MARGIN, MIN_TITLE_SIZE, TEXT, TITLE_SIZE};

/// `s` escaped for XML and HTML text and attributes: `& < > " '`.
pub fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// Greedy word wrap of `text` (explicit '\n' respected) to lines of at most `max_w` px.
pub fn wrap(text: &str, size: f64, max_w: f64) -> Vec<String> {
    let mut out = Vec::new();
    for para in text.split('\n') {
        let mut line = String::new();
        for word in para.split_whitespace() {
            let cand = if line.is_empty() { word.to_string() } else { format!("{line} {word}") };
            if line.is_empty() || text_width(&cand, size) <= max_w {
                line = cand;
            } else {
                out.push(std::mem::take(&mut line));
                line = word.to_string();
            }
        }
        out.push(line);
    }
    out
}

/// Shortens `s` with a trailing "…" until it fits in `max_w` px.
pub fn ellipsize(s: &str, size: f64, max_w: f64) -> String {
    if text_width(s, size) <= max_w {
        return s.to_string();
    }
    let chars: Vec<char> = s.chars().collect();
    for n in (0..chars.len()).rev() {
        let cand: String = chars[..n].iter().collect::<String>() + "…";
        if text_width(&cand, size) <= max_w {
            return cand;
        }
    }
    String::new()
}

/// A font size in `[min, pref]` and a wrapping so that `text` fits in `max_w`
/// px on at most `max_lines` lines; as a last resort lines are ellipsized.
pub fn fit_text(text: &str, pref: f64, min: f64, max_w: f64, max_lines: usize) -> (f64, Vec<String>) {
    if text.trim().is_empty() {
        return (pref, Vec::new());
    }
    let mut size = pref;
    loop {
        let lines = wrap(text, size, max_w);
        if lines.len() <= max_lines && lines.iter().all(|l| text_width(l, size) <= max_w) {
            return (size, lines);
        }
        if size <= min {
            let mut lines = lines;
            if lines.len() > max_lines {
                let rest = lines[max_lines - 1..].join(" ");
                lines.truncate(max_lines - 1);
                lines.push(rest);
            }
            return (size, lines.iter().map(|l| ellipsize(l, size, max_w)).collect());
        }
        size = (size - 1.0).max(min);
    }
}

/// A one-line label that fits in `max_w` px: its size and text.
#[derive(Clone, Debug, PartialEq)]
pub struct Fitted {
    pub size: f64,
    pub text: String,
}

impl Fitted {
    /// `text` (line breaks become spaces) at `pref` px, shrunk down to `min`, then shortened.
    pub fn new(text: &str, pref: f64, min: f64, max_w: f64) -> Fitted {
        let text = text.split_whitespace().collect::<Vec<_>>().join(" ");
        let mut size = pref;
        while size > min && text_width(&text, size) > max_w {
            size = (size - 1.0).max(min);
        }
        Fitted { text: ellipsize(&text, size, max_w), size }
    }

    /// Height of its line box, px (0 when empty).
    pub fn height(&self) -> f64 {
        if self.text.is_empty() { 0.0 } else { self.size * LINE_SPACING }
    }
}

/// Draws `title` centred at the top (at most two lines) and returns the area below it.
pub fn title<DB: DrawingBackend>(c: &Canvas<DB>, title: &str) -> Result<DrawingArea<DB, Shift>, DrawError> {
    title_in(c, &c.root, title, (TITLE_SIZE, MIN_TITLE_SIZE))
}

/// Draws `title` centred at the top of `area` (at most two lines, at a size
/// in `(pref, min)`) and returns the part of `area` below it.
pub fn title_in<DB: DrawingBackend>(
    c: &Canvas<DB>,
    area: &DrawingArea<DB, Shift>,
    title: &str,
    (pref, min): (f64, f64),
) -> Result<DrawingArea<DB, Shift>, DrawError> {
    let (w, _) = area.dim_in_pixel();
    let (size, lines) = fit_text(title, pref, min, f64::from(w) - 2.0 * MARGIN, 2);
    if lines.is_empty() {
        return Ok(area.clone().margin(MARGIN as i32, 0, 0, 0));
    }
    let step = size * LINE_SPACING;
    let style = c.text(size, TEXT).pos(Pos::new(HPos::Center, VPos::Center));
    for (i, line) in lines.iter().enumerate() {
        let y = MARGIN + (i as f64 + 0.5) * step;
        area.draw(&Text::new(line.clone(), (w as i32 / 2, y.round() as i32), style.clone())).or_draw()?;
    }
    let h = MARGIN + lines.len() as f64 * step + 10.0;
    Ok(area.clone().margin(h.round() as i32, 0, 0, 0))
}

#[cfg(test)]
mod tests {
    #[test]
    fn esc_escapes_five_characters() {
        assert_eq!(super::esc(r#"a & b < c > d "e" 'f' α"#), "a &amp; b &lt; c &gt; d &quot;e&quot; &#39;f&#39; α");
    }
}
