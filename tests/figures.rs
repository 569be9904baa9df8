//! File-level tests of the figure module: files are written, SVG/PNG are well formed,
//! output is deterministic, and degenerate inputs (NaN, empty, all-equal) do not fail.
use std::path::Path;

use gaitsweep::report::figures::{
    Axes, FigureError, HeatMap, LearningCurves, LineChart, Panel, Phase, RefLine, Series, heat_map, learning_curves,
    line_chart,
};

/// A scratch folder for one test, removed when the test ends (also on panic).
fn tmp(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("gaitsweep-figures-{name}-")).tempdir().unwrap()
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn check_files(stem: &Path) -> (Vec<u8>, Vec<u8>) {
    let svg = read(&stem.with_extension("svg"));
    let png = read(&stem.with_extension("png"));
    let text = String::from_utf8(svg.clone()).expect("SVG is UTF-8");
    assert!(text.starts_with("<svg"), "SVG header");
    assert!(text.trim_end().ends_with("</svg>"), "SVG closed");
    assert!(text.contains("<text"), "SVG has text");
    assert!(svg.len() > 1000);
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    // IHDR: width and height (big endian) at bytes 16..24.
    assert_eq!(u32::from_be_bytes([png[16], png[17], png[18], png[19]]), 1200);
    assert_eq!(u32::from_be_bytes([png[20], png[21], png[22], png[23]]), 800);
    (svg, png)
}

const NOISE: [f64; 8] = [0.0, 0.125, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0];

fn breakdown_series() -> Vec<Series> {
    [1e-5, 5e-5, 1e-4, 5e-4]
        .iter()
        .enumerate()
        .map(|(k, a)| {
            let y: Vec<f64> = NOISE.iter().map(|s| 1.0 / (1.0 + (s / (0.5 + k as f64)).powi(2))).collect();
            Series {
                label: format!("α = {a:e}"),
                x: NOISE.to_vec(),
                y_low: Some(y.iter().map(|v| v - 0.05).collect()),
                y_high: Some(y.iter().map(|v| v + 0.08).collect()),
                y,
                ..Default::default()
            }
        })
        .collect()
}

fn chart(axes: Axes, series: Vec<Series>, h: &[(f64, &str)], v: &[(f64, &str)]) -> LineChart {
    let lines = |l: &[(f64, &str)]| l.iter().map(|(at, label)| RefLine { at: *at, label: label.to_string() }).collect();
    LineChart { axes, series, h_lines: lines(h), v_lines: lines(v), ..Default::default() }
}

fn map(x: &[f64], y: &[f64], z: Vec<Vec<f64>>) -> HeatMap {
    HeatMap {
        title: "t".into(),
        x_label: "x".into(),
        y_label: "y".into(),
        z_label: "z".into(),
        x_values: x.to_vec(),
        y_values: y.to_vec(),
        z,
        ..Default::default()
    }
}

fn curves(top: Vec<Series>, bottom: Vec<Series>, phases: Vec<Phase>) -> LearningCurves {
    LearningCurves {
        title: "t".into(),
        x_label: "stride number".into(),
        top: Panel { y_label: "step length asymmetry".into(), series: top },
        bottom: Panel { y_label: "step time asymmetry".into(), series: bottom },
        phases,
        ..Default::default()
    }
}

fn phase(start: f64, end: f64, label: &str) -> Phase {
    Phase { start, end, label: label.into() }
}

fn axes(log_x: bool) -> Axes {
    Axes {
        title: "Breakdown".into(),
        x_label: "noise / exploration σ".into(),
        y_label: "fraction of noise-free learning".into(),
        log_x,
        log_y: false,
    }
}

#[test]
fn line_chart_writes_both_files_and_is_deterministic() {
    let scratch = tmp("line");
    let dir = scratch.path();
    let stem = dir.join("nested/folder/breakdown");
    let c =
        chart(axes(true), breakdown_series(), &[(0.5, "half of noise-free learning")], &[(1.0, "noise = exploration")]);
    line_chart(&stem, &c).expect("first render");
    let (svg1, png1) = check_files(&stem);
    let svg_text = String::from_utf8(svg1.clone()).unwrap();
    assert!(svg_text.contains("half of noise-free learning"));
    assert!(svg_text.contains("DejaVu Sans"));
    // The noise-free cell is labelled "0" on the log axis.
    assert!(svg_text.contains(">\n0\n</text>"), "zero tick on log axis");
    line_chart(&stem, &c).expect("second render");
    let (svg2, png2) = check_files(&stem);
    assert_eq!(svg1, svg2, "SVG deterministic");
    assert_eq!(png1, png2, "PNG deterministic");
}

#[test]
fn stem_with_dot_keeps_its_name() {
    let scratch = tmp("dot");
    let dir = scratch.path();
    let stem = dir.join("fig_0.5");
    line_chart(&stem, &chart(axes(false), breakdown_series(), &[], &[])).unwrap();
    assert!(dir.join("fig_0.5.svg").is_file());
    assert!(dir.join("fig_0.5.png").is_file());
}

#[test]
fn nan_empty_and_equal_data_do_not_fail() {
    let scratch = tmp("degenerate");
    let dir = scratch.path();
    let nan = f64::NAN;
    let cases: Vec<(&str, Vec<Series>, bool)> = vec![
        ("none", vec![], true),
        ("empty_series", vec![Series { label: "empty".into(), ..Default::default() }], true),
        (
            "nan",
            vec![Series {
                label: "nan".into(),
                x: vec![0.0, 1.0, nan, 3.0, 4.0],
                y: vec![1.0, nan, 2.0, f64::INFINITY, 3.0],
                y_low: Some(vec![nan; 5]),
                y_high: Some(vec![0.5, 1.0, nan, 2.0, 4.0]),
                ..Default::default()
            }],
            true,
        ),
        ("all_nan", vec![Series { label: "x".into(), x: vec![nan; 3], y: vec![nan; 3], ..Default::default() }], false),
        ("equal", vec![Series { label: "c".into(), x: vec![2.0; 4], y: vec![7.0; 4], ..Default::default() }], false),
        (
            "equal_log",
            vec![Series { label: "c".into(), x: vec![0.0, 0.0], y: vec![0.0, 0.0], ..Default::default() }],
            true,
        ),
    ];
    for (name, series, log) in cases {
        let stem = dir.join(name);
        let mut ax = axes(log);
        ax.log_y = log;
        line_chart(&stem, &chart(ax, series, &[(nan, "nan line")], &[(-1.0, "negative")]))
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        check_files(&stem);
    }
    // Heat maps: NaN cell, all NaN, empty, constant.
    let z = vec![vec![0.1, nan, 0.3], vec![0.4, 0.5, 0.6]];
    heat_map(&dir.join("heat_nan"), &map(&[0.0, 0.5, 1.0], &[1e-4, 2.5e-4], z)).unwrap();
    let (svg, _) = check_files(&dir.join("heat_nan"));
    let svg = String::from_utf8(svg).unwrap();
    assert!(svg.contains("no data"), "NaN note present");
    assert!(svg.contains("2.5e\u{2212}4"), "compact scientific tick label");
    heat_map(&dir.join("heat_all_nan"), &map(&[1.0], &[1.0], vec![vec![nan]])).unwrap();
    heat_map(&dir.join("heat_empty"), &map(&[], &[], vec![])).unwrap();
    heat_map(&dir.join("heat_const"), &map(&[1.0, 2.0], &[1.0], vec![vec![3.0, 3.0]])).unwrap();
    check_files(&dir.join("heat_empty"));
    // Learning curves: empty panels, NaN gaps.
    learning_curves(&dir.join("lc_empty"), &LearningCurves::default()).unwrap();
    let s =
        Series { label: "s".into(), x: vec![0.0, 1.0, 2.0, 3.0], y: vec![0.1, nan, 0.2, 0.3], ..Default::default() };
    learning_curves(&dir.join("lc_nan"), &curves(vec![s.clone()], vec![s], vec![phase(1.0, 1.0, "zero width")]))
        .unwrap();
    check_files(&dir.join("lc_nan"));
}

#[test]
fn mismatched_lengths_are_errors_not_panics() {
    let scratch = tmp("invalid");
    let dir = scratch.path();
    let bad = Series { label: "bad".into(), x: vec![1.0, 2.0], y: vec![1.0], ..Default::default() };
    let e = line_chart(&dir.join("bad"), &chart(axes(false), vec![bad], &[], &[])).unwrap_err();
    assert!(matches!(e, FigureError::InvalidInput(_)), "{e}");
    let bad_ci = Series {
        label: "ci".into(),
        x: vec![1.0],
        y: vec![1.0],
        y_low: Some(vec![]),
        y_high: None,
        ..Default::default()
    };
    assert!(matches!(
        learning_curves(&dir.join("bad2"), &curves(vec![bad_ci], vec![], vec![])),
        Err(FigureError::InvalidInput(_))
    ));
    let e = heat_map(&dir.join("bad3"), &map(&[1.0, 2.0], &[1.0], vec![vec![1.0]])).unwrap_err();
    assert_eq!(e.to_string(), "invalid figure input: heat map row 0 has 1 values but there are 2 x values");
    let e = heat_map(&dir.join("bad4"), &map(&[1.0], &[1.0, 2.0], vec![vec![1.0]])).unwrap_err();
    assert_eq!(e.to_string(), "invalid figure input: heat map has 1 rows of z but 2 y values");
    assert!(!dir.join("bad.svg").exists(), "nothing written for invalid input");
}

#[test]
fn unwritable_path_is_an_io_error() {
    let scratch = tmp("io");
    let dir = scratch.path();
    std::fs::create_dir_all(dir).unwrap();
    let blocker = dir.join("file");
    std::fs::write(&blocker, b"x").unwrap();
    // A parent that is a regular file cannot be created as a folder.
    let e = line_chart(&blocker.join("fig"), &chart(axes(false), breakdown_series(), &[], &[])).unwrap_err();
    assert!(matches!(e, FigureError::Io { .. }), "{e}");
}

#[test]
fn learning_curves_large_series_deterministic() {
    let scratch = tmp("lc");
    let dir = scratch.path();
    let n = 3950;
    let x: Vec<f64> = (0..n).map(|i| i as f64).collect();
    let mk = |k: usize, f: &dyn Fn(f64) -> f64| Series {
        label: format!("series {k}"),
        x: x.clone(),
        y: x.iter().map(|&t| f(t) + 0.01 * ((t * (k + 1) as f64).sin())).collect(),
        y_low: None,
        y_high: None,
        ..Default::default()
    };
    let top: Vec<Series> = (0..3)
        .map(|k| {
            mk(k, &|t| {
                if t < 548.0 { 0.0 } else { -0.16 * (-(t - 548.0) / 300.0).exp() + 0.03 }
            })
        })
        .collect();
    let bottom: Vec<Series> = (0..3)
        .map(|k| {
            mk(k, &|t| {
                if (548.0..=2178.0).contains(&t) { 0.35 } else { 0.0 }
            })
        })
        .collect();
    let phases = vec![phase(0.0, 547.0, "baseline"), phase(548.0, 2178.0, "split"), phase(2179.0, 3950.0, "washout")];
    let stem = dir.join("lc");
    let spec = curves(top, bottom, phases);
    let draw = || learning_curves(&stem, &spec).unwrap();
    draw();
    let (svg1, png1) = check_files(&stem);
    let text = String::from_utf8(svg1.clone()).unwrap();
    for name in ["baseline", "split", "washout", "step length asymmetry", "step time asymmetry"] {
        assert!(text.contains(name), "{name} in SVG");
    }
    draw();
    let (svg2, png2) = check_files(&stem);
    assert_eq!(svg1, svg2);
    assert_eq!(png1, png2);
}
