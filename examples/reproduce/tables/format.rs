//! How the tables write numbers.

/// `x` with `digits` significant digits, in fixed notation ("0.010",
/// "4.1", "123").
pub fn sig(x: f64, digits: usize) -> String {
    if !x.is_finite() {
        return "–".to_string();
    }
    if x == 0.0 {
        return "0".to_string();
    }
    let magnitude = x.abs().log10().floor() as i64;
    let decimals = (digits as i64 - 1 - magnitude).max(0) as usize;
    // Rounding may carry into a new digit (0.0996 -> 0.10): count again.
    let s = format!("{x:.decimals$}");
    let again: f64 = s.parse().unwrap_or(x);
    let m2 = again.abs().log10().floor() as i64;
    if m2 > magnitude && decimals > 0 {
        let d = (digits as i64 - 1 - m2).max(0) as usize;
        return format!("{again:.d$}");
    }
    s
}

/// `x` with `digits` significant digits in scientific notation ("5.98e-5").
pub fn sci(x: f64, digits: usize) -> String {
    if !x.is_finite() { "–".to_string() } else { format!("{:.*e}", digits.saturating_sub(1), x) }
}

/// `x` with `decimals` decimals and a sign ("+0.033").
pub fn fixed_signed(x: f64, decimals: usize) -> String {
    if !x.is_finite() {
        return "–".to_string();
    }
    let s = format!("{x:+.decimals$}");
    // "-0.000" of a tiny negative reads as a change of sign.
    if s.trim_start_matches(['-', '+']).chars().all(|c| c == '0' || c == '.') { format!("+{}", &s[1..]) } else { s }
}

/// A setting's value as a spec writes it: "1e-5", "2e-4", "0.25", "8".
pub fn value(x: f64) -> String {
    if x != 0.0 && x.abs() < 1e-3 { format!("{x:e}") } else { format!("{x}") }
}

/// A share: two decimals ("0.59").
pub fn share(x: f64) -> String {
    format!("{x:.2}")
}

/// A signed percentage, rounded ("+7 %", "-2 %").
pub fn percent(x: f64) -> String {
    format!("{:+.0} %", 100.0 * x)
}

/// A markdown table: header, rule, rows.
pub fn table(header: &[&str], rows: &[Vec<String>]) -> String {
    let line = |cells: Vec<String>| format!("| {} |\n", cells.join(" | "));
    let mut out = line(header.iter().map(|h| h.to_string()).collect());
    out.push_str(&line(header.iter().map(|_| "---".to_string()).collect()));
    for r in rows {
        out.push_str(&line(r.clone()));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_written_as_the_tables_show_them() {
        assert_eq!(
            [sig(0.0102, 2), sig(4.1174, 2), sig(0.0352, 2), sig(0.0996, 2), sig(6.5953, 3)],
            ["0.010", "4.1", "0.035", "0.10", "6.60"]
        );
        assert_eq!(
            [sci(5.98e-5, 3), sig(0.00070, 2), sig(123.4, 2), sci(1.5e-4, 3)],
            ["5.98e-5", "0.00070", "123", "1.50e-4"]
        );
        assert_eq!(
            [fixed_signed(0.0331, 3), fixed_signed(-0.1585, 3), fixed_signed(-0.00001, 3), fixed_signed(0.0892, 4)],
            ["+0.033", "-0.159", "+0.000", "+0.0892"]
        );
        assert_eq!(
            [value(1e-5), value(2e-4), value(0.25), value(8.0), value(1.2e-4)],
            ["1e-5", "2e-4", "0.25", "8", "1.2e-4"]
        );
        assert_eq!(percent(-0.0249), "-2 %");
    }
}
