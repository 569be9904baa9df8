//! Where a report's files go (`<sweep>/report/`), and their writing. A
//! report is written whole into a folder of its own beside the sweep's
//! (`.report.tmp-<tag>`), which then takes the place of `report/`, so that
//! `report/` holds only what this report wrote (no table or figure of an
//! earlier report that this one no longer makes) and a report that fails
//! leaves the earlier one as it was. Folders are created only when a file
//! is written into them, so a refused report leaves nothing behind.

use std::path::{Path, PathBuf};

use super::error::ReportError;
use super::figures;
use super::plots::{Named, Plot};
use crate::export::{Table, write_atomic, write_parquet};
use crate::sweep::store::Manifest;

/// A figure as written: its two files, the text of its SVG file, and how
/// many hover targets that holds.
#[derive(Debug, Clone, PartialEq)]
pub struct Drawn {
    pub files: [PathBuf; 2],
    pub svg: String,
    pub hovers: usize,
}

/// A drawn figure's files, in the order of [`figures::files`].
impl IntoIterator for Drawn {
    type Item = PathBuf;
    type IntoIter = std::array::IntoIter<PathBuf, 2>;
    fn into_iter(self) -> Self::IntoIter {
        self.files.into_iter()
    }
}

/// The report folder of a sweep, being written.
pub struct Output {
    /// Where the files are written until [`Output::publish`].
    dir: PathBuf,
    /// The sweep's `report/`.
    published: PathBuf,
    /// Key-value metadata of every table.
    metadata: Vec<(String, String)>,
    done: bool,
}

impl Output {
    pub fn new(sweep: &Path, manifest: &Manifest) -> Output {
        let metadata = vec![
            ("gaitsweep.report_of".to_string(), manifest.name.clone()),
            ("gaitsweep.sweep_spec".to_string(), manifest.spec.clone()),
            ("gaitsweep.version".to_string(), env!("CARGO_PKG_VERSION").to_string()),
        ];
        let dir = sweep.join(format!(".report.tmp-{}", crate::export::process_tag()));
        Output { dir, published: sweep.join("report"), metadata, done: false }
    }

    /// Where a file written at `p` is once published.
    pub fn published(&self, p: &Path) -> PathBuf {
        p.strip_prefix(&self.dir).map_or_else(|_| p.to_path_buf(), |rel| self.published.join(rel))
    }

    /// Puts the report in the place of `report/` (whose earlier report, if
    /// any, is moved aside and removed: it holds only a report's names, as
    /// the folder's listing checked before anything was computed).
    pub fn publish(mut self) -> Result<(), ReportError> {
        let write_err = |path: &Path| {
            let path = path.to_path_buf();
            move |source| ReportError::Write { path, source }
        };
        let sweep = self.published.parent().unwrap_or(Path::new(".")).to_path_buf();
        let old = sweep.join(format!(".report.old-{}", crate::export::process_tag()));
        let had = self.published.symlink_metadata().is_ok();
        if had {
            std::fs::rename(&self.published, &old).map_err(write_err(&self.published))?;
        }
        if let Err(e) = std::fs::rename(&self.dir, &self.published) {
            if had {
                let _ = std::fs::rename(&old, &self.published);
            }
            return Err(write_err(&self.published)(e));
        }
        self.done = true;
        if had {
            remove_report(&old).map_err(write_err(&old))?;
        }
        crate::export::sync_folder(&sweep).map_err(write_err(&sweep))
    }

    fn create(&self, dir: &Path) -> Result<(), ReportError> {
        std::fs::create_dir_all(dir).map_err(|source| ReportError::Write { path: self.published(dir), source })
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
            let path = self.published(path);
            move |source| ReportError::Write { path, source }
        };
        let (p, c) = (self.dir.join(format!("{name}.parquet")), self.dir.join(format!("{name}.csv")));
        let metadata: Vec<(String, String)> = self.metadata.iter().chain(extra).cloned().collect();
        write_parquet(&p, table, &metadata).map_err(write_err(&p))?;
        table.write_csv(&c).map_err(write_err(&c))?;
        Ok([p, c])
    }

    /// Draws `fig` into `figures/<name>.svg` and `.png`: their paths, the
    /// SVG's text and its hover targets.
    pub fn figure(&self, fig: &Named) -> Result<Drawn, ReportError> {
        let stem = self.dir.join("figures").join(&fig.name);
        let drawn = match &fig.plot {
            Plot::Line(chart) => figures::line_chart(&stem, chart),
            Plot::Heat(map) => figures::heat_map(&stem, map),
            Plot::Curves(curves) => figures::learning_curves(&stem, curves),
            Plot::Tongue(t) => figures::tongue(&stem, t),
            Plot::Indices(i) => figures::indices(&stem, i),
        };
        let r = drawn.map_err(|source| ReportError::Figure { stem: self.published(&stem), source })?;
        Ok(Drawn { files: figures::files(&stem), svg: r.svg, hovers: r.hovers })
    }

    /// Writes `report.md` (the last file of a report).
    pub fn notes(&self, text: &str) -> Result<(), ReportError> {
        self.create(&self.dir)?;
        let p = self.dir.join("report.md");
        write_atomic(&p, |f| std::io::Write::write_all(f, text.as_bytes()))
            .map_err(|source| ReportError::Write { path: self.published(&p), source })
    }
}

impl Drop for Output {
    fn drop(&mut self) {
        if !self.done {
            let _ = remove_report(&self.dir);
        }
    }
}

/// Removes a report folder: the names a report writes, then its folders
/// (anything else in it is left, with the folder).
fn remove_report(dir: &Path) -> std::io::Result<()> {
    use crate::sweep::layout::{Place, Role, role};
    for (place, folder) in [(Place::ReportFigures, dir.join("figures")), (Place::Report, dir.to_path_buf())] {
        let Ok(entries) = std::fs::read_dir(&folder) else { continue };
        for e in entries.filter_map(Result::ok) {
            let name = e.file_name().to_string_lossy().into_owned();
            let is_file = e.file_type().is_ok_and(|t| t.is_file());
            if is_file
                && matches!(role(place, &name, false), Some(Role::ReportFile | Role::ReportFigure | Role::Temporary))
            {
                std::fs::remove_file(e.path())?;
            }
        }
        match std::fs::remove_dir(&folder) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound && e.kind() != std::io::ErrorKind::DirectoryNotEmpty => {
                return Err(e);
            }
            _ => {}
        }
    }
    Ok(())
}
