//! Where a report's files go (`<sweep>/report/`), and their writing. Folders
//! are created only when a file is written into them, so a refused report
//! leaves nothing behind.

use std::path::{Path, PathBuf};

use super::error::ReportError;
use super::figures;
use super::plots::{Named, Plot};
use crate::export::{Table, write_atomic, write_parquet};
use crate::sweep::store::Manifest;

/// The report folder of a sweep.
pub struct Output {
    dir: PathBuf,
    /// Key-value metadata of every table.
    metadata: Vec<(String, String)>,
}

impl Output {
    pub fn new(sweep: &Path, manifest: &Manifest) -> Output {
        let metadata = vec![
            ("gaitsweep.report_of".to_string(), manifest.name.clone()),
            ("gaitsweep.sweep_spec".to_string(), manifest.spec.clone()),
            ("gaitsweep.version".to_string(), env!("CARGO_PKG_VERSION").to_string()),
        ];
        Output { dir: sweep.join("report"), metadata }
    }

    fn create(&self, dir: &Path) -> Result<(), ReportError> {
        std::fs::create_dir_all(dir).map_err(|source| ReportError::Write { path: dir.to_path_buf(), source })
    }

    /// Writes `table` as `<name>.parquet` and `<name>.csv`; their paths.
    pub fn table(&self, name: &str, table: &Table) -> Result<[PathBuf; 2], ReportError> {
        self.table_with(name, table, &[])
    }

    /// [`Output::table`] with `extra` key-value metadata after the report's own.
    pub fn table_with(
        &self,
        name: &str,
        table: &Table,
        extra: &[(String, String)],
    ) -> Result<[PathBuf; 2], ReportError> {
        self.create(&self.dir)?;
        let write_err = |path: &Path| {
            let path = path.to_path_buf();
            move |source| ReportError::Write { path, source }
        };
        let (p, c) = (self.dir.join(format!("{name}.parquet")), self.dir.join(format!("{name}.csv")));
        let metadata: Vec<(String, String)> = self.metadata.iter().chain(extra).cloned().collect();
        write_parquet(&p, table, &metadata).map_err(write_err(&p))?;
        table.write_csv(&c).map_err(write_err(&c))?;
        Ok([p, c])
    }

    /// Draws `fig` into `figures/<name>.svg` and `.png`; their paths.
    pub fn figure(&self, fig: &Named) -> Result<[PathBuf; 2], ReportError> {
        let stem = self.dir.join("figures").join(&fig.name);
        let drawn = match &fig.plot {
            Plot::Line(chart) => figures::line_chart(&stem, chart),
            Plot::Heat(map) => figures::heat_map(&stem, map),
            Plot::Curves(curves) => figures::learning_curves(&stem, curves),
            Plot::Tongue(t) => figures::tongue(&stem, t),
        };
        drawn.map_err(|source| ReportError::Figure { stem: stem.clone(), source })?;
        Ok(figures::files(&stem))
    }

    /// Writes `report.md`.
    pub fn notes(&self, text: &str) -> Result<(), ReportError> {
        self.create(&self.dir)?;
        let p = self.dir.join("report.md");
        write_atomic(&p, |f| std::io::Write::write_all(f, text.as_bytes()))
            .map_err(|source| ReportError::Write { path: p.clone(), source })
    }
}
