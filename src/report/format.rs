//! Numbers as people read them, in one place: labels, the tables of
//! `report.md`, the command line's summary, and every number in a figure.
//!
//! One notation rule for all: scientific notation below [`SCI_BELOW`] and from
//! [`SCI_FROM`] on (`2.5e-4`, `1.25e4`), plain decimals between (`0.125`),
//! trailing zeros dropped, 0 as `0`. Where a number appears decides only how
//! many digits it keeps: labels and tables four decimals or three significant
//! digits ([`number`]); tick labels share one notation per axis
//! ([`tick_labels`]); heat-map cells share one number of decimals per map
//! ([`cell_label`]). Figures write a true minus sign (U+2212).

/// Magnitudes below this (and not 0) are written in scientific notation.
pub const SCI_BELOW: f64 = 1e-3;
/// Magnitudes from this on are written in scientific notation.
pub const SCI_FROM: f64 = 1e4;

/// Whether `x` is written in scientific notation.
pub fn is_sci(x: f64) -> bool {
    x.is_finite() && x != 0.0 && (x.abs() < SCI_BELOW || x.abs() >= SCI_FROM)
}

/// A label or table number: `0`, `0.0351`, `12.5`, `2.5e-4`, `1.23e4` (at
/// most four decimals, or three significant digits in scientific notation).
pub fn number(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else if is_sci(x) {
        sci(x, 3)
    } else {
        trim(&format!("{x:.4}"))
    }
}

/// Tick labels of one axis, one notation for all of them: scientific if any
/// value needs it, else `decimals` fixed decimals (ticks at even steps) or
/// [`number`]'s form (ticks at data values). True minus signs.
pub fn tick_labels(values: &[f64], decimals: Option<usize>) -> Vec<String> {
    let sci_axis = values.iter().any(|&v| is_sci(v));
    (values.iter())
        .map(|&v| {
            let v = if v == 0.0 { 0.0 } else { v }; // no "-0"
            let s = match decimals {
                _ if sci_axis => sci(v, 3),
                Some(d) => format!("{v:.d$}"),
                None => number(v),
            };
            minus(&s)
        })
        .collect()
}

/// A heat-map cell among `all` the map's values: three significant digits of
/// the largest magnitude as fixed decimals for every cell (`0.97`, `0.05`,
/// `12.3`), or scientific notation when the largest needs it. True minus signs.
pub fn cell_label(v: f64, all: &[f64]) -> String {
    let max = all.iter().map(|x| x.abs()).filter(|x| x.is_finite()).fold(0.0, f64::max);
    if is_sci(max) {
        return minus(&sci(v, 3));
    }
    let mag = if max > 0.0 { max.log10().floor() as i32 } else { 0 };
    let d = (2 - mag).clamp(0, 6) as usize;
    let s = format!("{v:.d$}");
    // "-0.00" for a tiny negative value reads as a sign error: it is 0.
    if s.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') {
        s.trim_start_matches('-').to_string()
    } else {
        minus(&s)
    }
}

/// Decimals needed to print multiples of `step` exactly.
pub fn decimals_for(step: f64) -> usize {
    (0..=12)
        .find(|&d| {
            let s = step * 10f64.powi(d as i32);
            (s - s.round()).abs() < 1e-6 * s.abs().max(1.0)
        })
        .unwrap_or(12)
}

/// Scientific notation with at most `sig` significant digits: `1e-4`, `2.5e-4`.
fn sci(x: f64, sig: usize) -> String {
    if x == 0.0 {
        return "0".into();
    }
    let s = format!("{:.*e}", sig.saturating_sub(1), x);
    match s.split_once('e') {
        Some((m, e)) => format!("{}e{e}", trim(m)),
        None => s,
    }
}

/// Trailing zeros (and a trailing point) of a decimal dropped.
fn trim(s: &str) -> String {
    if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s.to_string() }
}

/// ASCII hyphens as true minus signs, for figures.
fn minus(s: &str) -> String {
    s.replace('-', "\u{2212}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_for_labels_and_tables() {
        let cases = [
            (0.0, "0"),
            (-0.0, "0"),
            (0.125, "0.125"),
            (0.035123, "0.0351"),
            (12.5, "12.5"),
            (10.0, "10"),
            (2.5e-4, "2.5e-4"),
            (1e-4, "1e-4"),
            (-1.2345e-5, "-1.23e-5"),
            (9999.0, "9999"),
            (1e4, "1e4"),
            (12345.0, "1.23e4"),
            (f64::NAN, "NaN"),
            (f64::INFINITY, "inf"),
        ];
        for (x, s) in cases {
            assert_eq!(number(x), s, "{x}");
        }
    }

    #[test]
    fn tick_labels_share_one_notation() {
        assert_eq!(tick_labels(&[1e-4, 2.5e-4, 0.0], None), ["1e\u{2212}4", "2.5e\u{2212}4", "0"]);
        assert_eq!(tick_labels(&[0.0, 0.125, 0.25, 8.0], None), ["0", "0.125", "0.25", "8"]);
        assert_eq!(tick_labels(&[0.0, 1e-4, 0.2], None), ["0", "1e\u{2212}4", "2e\u{2212}1"]);
        assert_eq!(tick_labels(&[0.0, 20000.0, 40000.0], Some(0)), ["0", "2e4", "4e4"]);
        assert_eq!(tick_labels(&[-0.5, 0.0, 0.5], Some(1)), ["\u{2212}0.5", "0.0", "0.5"]);
        // The same cut-off as labels: 1e4 is scientific everywhere.
        assert_eq!(tick_labels(&[10000.0], None), ["1e4"]);
        assert_eq!(tick_labels(&[9000.0], None), ["9000"]);
    }

    #[test]
    fn cells_share_one_number_of_decimals() {
        assert_eq!(cell_label(0.87312, &[1.0]), "0.87");
        assert_eq!(cell_label(-0.0512, &[1.0]), "\u{2212}0.05");
        assert_eq!(cell_label(-0.001, &[1.0]), "0.00");
        assert_eq!(cell_label(12.345, &[50.0]), "12.3");
        assert_eq!(cell_label(2.5e-5, &[5e-4]), "2.5e\u{2212}5");
        assert_eq!(cell_label(1.0, &[2e4]), "1e0");
    }

    #[test]
    fn decimals_of_steps() {
        assert_eq!(decimals_for(0.25), 2);
        assert_eq!(decimals_for(500.0), 0);
        assert_eq!(decimals_for(0.1), 1);
    }
}
