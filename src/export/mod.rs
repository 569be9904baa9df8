//! Writing tables as Parquet (arrow + parquet crates): typed columns,
//! key-value metadata, and atomic files (written under a temporary name and
//! renamed when complete, so no half-written file is ever left behind).

pub mod cell;
pub mod columns;

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::{ArrayRef, BooleanArray, Float64Array, Int64Array, RecordBatch, StringArray, UInt32Array};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::basic::Compression;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;

pub use cell::{Cell, ColumnKind, ColumnSpec};

/// One typed column. Floats that are NaN are written as null ("undefined").
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    F64(Vec<f64>),
    I64(Vec<i64>),
    U32(Vec<u32>),
    Bool(Vec<bool>),
    Str(Vec<String>),
    /// Nullable integers and booleans.
    OptI64(Vec<Option<i64>>),
    OptU32(Vec<Option<u32>>),
    OptBool(Vec<Option<bool>>),
}

impl Column {
    pub fn len(&self) -> usize {
        match self {
            Column::F64(v) => v.len(),
            Column::I64(v) => v.len(),
            Column::U32(v) => v.len(),
            Column::Bool(v) => v.len(),
            Column::Str(v) => v.len(),
            Column::OptI64(v) => v.len(),
            Column::OptU32(v) => v.len(),
            Column::OptBool(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The kind of its values.
    pub fn kind(&self) -> ColumnKind {
        match self {
            Column::F64(_) => ColumnKind::F64,
            Column::I64(_) | Column::OptI64(_) => ColumnKind::I64,
            Column::U32(_) | Column::OptU32(_) => ColumnKind::U32,
            Column::Bool(_) | Column::OptBool(_) => ColumnKind::Bool,
            Column::Str(_) => ColumnKind::Str,
        }
    }

    /// Its Arrow type, as written: its kind's.
    pub fn data_type(&self) -> DataType {
        self.kind().data_type()
    }

    fn to_array(&self) -> ArrayRef {
        match self {
            Column::F64(v) => Arc::new(Float64Array::from_iter(v.iter().map(|x| (!x.is_nan()).then_some(*x)))),
            Column::I64(v) => Arc::new(Int64Array::from(v.clone())),
            Column::U32(v) => Arc::new(UInt32Array::from(v.clone())),
            Column::Bool(v) => Arc::new(BooleanArray::from(v.clone())),
            Column::Str(v) => Arc::new(StringArray::from_iter_values(v.iter())),
            Column::OptI64(v) => Arc::new(Int64Array::from(v.clone())),
            Column::OptU32(v) => Arc::new(UInt32Array::from(v.clone())),
            Column::OptBool(v) => Arc::new(BooleanArray::from(v.clone())),
        }
    }
}

/// Named columns of equal length.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    pub columns: Vec<(String, Column)>,
}

impl Table {
    pub fn push(&mut self, name: impl Into<String>, column: Column) {
        self.columns.push((name.into(), column));
    }

    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, |(_, c)| c.len())
    }

    /// As an Arrow record batch.
    pub fn to_batch(&self) -> Result<RecordBatch, arrow_schema::ArrowError> {
        let fields: Vec<Field> = self
            .columns
            .iter()
            .map(|(n, c)| {
                let nullable = matches!(c, Column::F64(_) | Column::OptI64(_) | Column::OptU32(_) | Column::OptBool(_));
                Field::new(n, c.data_type(), nullable)
            })
            .collect();
        let arrays: Vec<ArrayRef> = self.columns.iter().map(|(_, c)| c.to_array()).collect();
        RecordBatch::try_new(Arc::new(Schema::new(fields)), arrays)
    }
}

/// Writes `table` to `path` as Parquet (uncompressed, deterministic bytes)
/// with `metadata` as key-value metadata, atomically.
pub fn write_parquet(path: &Path, table: &Table, metadata: &[(String, String)]) -> std::io::Result<()> {
    stage_parquet(path, table, metadata)?.commit()
}

/// As [`write_parquet`], but left under its temporary name until committed
/// (to write several files as one set).
pub fn stage_parquet(path: &Path, table: &Table, metadata: &[(String, String)]) -> std::io::Result<Staged> {
    let batch = table.to_batch().map_err(std::io::Error::other)?;
    let props = table_properties(metadata);
    stage(path, |file| write_batch(file, &batch, props))
}

/// The bytes [`write_parquet`] writes into a file, in memory (for a caller
/// that hands them on: the Python package's `simulate` trace).
pub fn parquet_bytes(table: &Table, metadata: &[(String, String)]) -> std::io::Result<Vec<u8>> {
    let batch = table.to_batch().map_err(std::io::Error::other)?;
    let mut out = Vec::new();
    write_batch(&mut out, &batch, table_properties(metadata))?;
    Ok(out)
}

/// One batch written as a whole Parquet file into `w`.
fn write_batch(w: impl Write + Send, batch: &RecordBatch, props: WriterProperties) -> std::io::Result<()> {
    let mut w = ArrowWriter::try_new(w, batch.schema(), Some(props)).map_err(std::io::Error::other)?;
    w.write(batch).map_err(std::io::Error::other)?;
    w.close().map_err(std::io::Error::other)?;
    Ok(())
}

/// Writes `table` as [`write_parquet`] does, reads it back and writes it
/// again, in memory: the encoding a trace costs a run (its part) and the
/// merge (read, then written into `traces.parquet`), which `plan`'s
/// estimate adds to a traced job's time. Returns the bytes written last.
pub fn parquet_round_trip(table: &Table) -> std::io::Result<usize> {
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    let encode = |batches: &[RecordBatch]| -> std::io::Result<Vec<u8>> {
        let mut out = Vec::new();
        let schema = batches.first().map(|b| b.schema()).ok_or_else(|| std::io::Error::other("no batch"))?;
        let mut w =
            ArrowWriter::try_new(&mut out, schema, Some(table_properties(&[]))).map_err(std::io::Error::other)?;
        for b in batches {
            w.write(b).map_err(std::io::Error::other)?;
        }
        w.close().map_err(std::io::Error::other)?;
        Ok(out)
    };
    let part = encode(&[table.to_batch().map_err(std::io::Error::other)?])?;
    let reader = ParquetRecordBatchReaderBuilder::try_new(bytes::Bytes::from(part))
        .and_then(|b| b.build())
        .map_err(std::io::Error::other)?;
    let read: Vec<RecordBatch> = reader.collect::<Result<_, _>>().map_err(std::io::Error::other)?;
    Ok(encode(&read)?.len())
}

/// How every gaitsweep table is written: uncompressed, the metadata given,
/// the parquet crate's default row groups (1,048,576 rows) and pages.
pub fn table_properties(metadata: &[(String, String)]) -> WriterProperties {
    let kv = metadata.iter().map(|(k, v)| KeyValue::new(k.clone(), v.clone())).collect();
    WriterProperties::builder()
        .set_compression(Compression::UNCOMPRESSED)
        .set_key_value_metadata(Some(kv))
        .set_created_by(format!("gaitsweep {}", env!("CARGO_PKG_VERSION")))
        .build()
}

/// A table written in chunks, staged as [`stage_parquet`] stages a whole
/// one: the same bytes, provided every chunk but the last holds a multiple
/// of [`STREAM_CHUNK_ROWS`] rows (the writer's batch size: pages and row
/// groups then end where they would for the whole table). Holds at most
/// one row group's encoded pages.
pub struct ParquetStream {
    staged: Staged,
    file: Option<File>,
    writer: Option<ArrowWriter<File>>,
    props: WriterProperties,
}

/// Rows per chunk of a [`ParquetStream`] (the parquet writer's default
/// batch size).
pub const STREAM_CHUNK_ROWS: usize = 1024;

impl ParquetStream {
    /// Starts the table at `path` (under its temporary name).
    pub fn stage(path: &Path, metadata: &[(String, String)]) -> std::io::Result<ParquetStream> {
        let staged = Staged { tmp: temporary_name(path), path: path.to_path_buf(), committed: false };
        let file = File::create(&staged.tmp)?;
        Ok(ParquetStream { staged, file: Some(file), writer: None, props: table_properties(metadata) })
    }

    /// Appends `chunk`'s rows.
    pub fn write(&mut self, chunk: &Table) -> std::io::Result<()> {
        let batch = chunk.to_batch().map_err(std::io::Error::other)?;
        if self.writer.is_none() {
            let file = self.file.take().expect("a file until the writer takes it");
            let w = ArrowWriter::try_new(file, batch.schema(), Some(self.props.clone()));
            self.writer = Some(w.map_err(std::io::Error::other)?);
        }
        self.writer.as_mut().expect("created").write(&batch).map_err(std::io::Error::other)
    }

    /// Completes the file; `empty` (the table's columns, no rows) is
    /// written if no chunk was.
    pub fn finish(mut self, empty: &Table) -> std::io::Result<Staged> {
        if self.writer.is_none() {
            self.write(empty)?;
        }
        self.writer.take().expect("created").close().map_err(std::io::Error::other)?;
        Ok(self.staged)
    }
}

/// Runs `write` on a temporary file beside `path` and renames it into place
/// once complete and synced to the disk; on any error the temporary file is
/// removed. The rename makes the file appear whole or not at all to any
/// reader and after any process crash (kill -9); the sync before it, after
/// a machine crash too (the rename itself may then be lost: the old file,
/// or none, is there).
pub fn write_atomic(path: &Path, write: impl FnOnce(&mut File) -> std::io::Result<()>) -> std::io::Result<()> {
    stage(path, write)?.commit()
}

/// A complete file under its temporary name, waiting to be renamed into
/// place by [`Staged::commit`]; dropped uncommitted, it is removed.
#[derive(Debug)]
pub struct Staged {
    tmp: PathBuf,
    path: PathBuf,
    committed: bool,
}

/// Writes a file beside `path` under its temporary name (see [`Staged`]).
pub fn stage(path: &Path, write: impl FnOnce(&mut File) -> std::io::Result<()>) -> std::io::Result<Staged> {
    let staged = Staged { tmp: temporary_name(path), path: path.to_path_buf(), committed: false };
    let mut f = File::create(&staged.tmp)?;
    write(&mut f)?;
    f.flush()?;
    Ok(staged)
}

impl Staged {
    /// Syncs the file to the disk and renames it into place.
    pub fn commit(mut self) -> std::io::Result<()> {
        File::open(&self.tmp)?.sync_all()?;
        std::fs::rename(&self.tmp, &self.path)?;
        self.committed = true;
        Ok(())
    }

    /// Where the file goes.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Where it is until committed.
    pub fn temporary(&self) -> &Path {
        &self.tmp
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// The temporary name used while `path` is being written: `.NAME.tmp-TAG`,
/// with this process's [`process_tag`], so that no two processes (on one
/// machine or several sharing a folder) ever write one temporary file.
pub fn temporary_name(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}", process_tag()))
}

/// A tag of this process: its id and 64 random bits, made once. Names a
/// process writes with it are its own, on any machine.
pub fn process_tag() -> &'static str {
    static TAG: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    TAG.get_or_init(|| format!("p{}-{:016x}", std::process::id(), rand::random::<u64>()))
}

/// Syncs a folder, so that the names renamed or linked into it last
/// through a machine crash. Only an I/O error is an error: file systems
/// that cannot sync a folder (`EINVAL`, ...) keep their names durable, or
/// never.
pub fn sync_folder(dir: &Path) -> std::io::Result<()> {
    match File::open(dir).and_then(|f| f.sync_all()) {
        #[cfg(unix)]
        Err(e) if e.raw_os_error() == Some(libc::EIO) => Err(e),
        _ => Ok(()),
    }
}

/// What an entry of a folder is, told without following a link.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EntryKind {
    File,
    Folder,
    /// Anything else, in words: "a symbolic link", "a FIFO (named pipe)", ...
    Other(&'static str),
}

impl EntryKind {
    pub fn of(t: std::fs::FileType) -> EntryKind {
        #[cfg(unix)]
        use std::os::unix::fs::FileTypeExt;
        if t.is_symlink() {
            return EntryKind::Other("a symbolic link");
        }
        if t.is_file() {
            return EntryKind::File;
        }
        if t.is_dir() {
            return EntryKind::Folder;
        }
        #[cfg(unix)]
        {
            if t.is_fifo() {
                return EntryKind::Other("a FIFO (named pipe)");
            }
            if t.is_socket() {
                return EntryKind::Other("a socket");
            }
            if t.is_block_device() || t.is_char_device() {
                return EntryKind::Other("a device");
            }
        }
        EntryKind::Other("not a regular file or folder")
    }
}

/// Opens a file for reading, never blocking and never following a link:
/// a FIFO, a device, a socket, a folder or a symbolic link in its place is
/// an error of kind `InvalidInput` whose message says what it is (the file
/// is opened non-blocking and checked with `fstat`, so that nothing swapped
/// in after an earlier check can make a read wait).
pub fn open_regular(path: &Path) -> std::io::Result<File> {
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK | libc::O_NOFOLLOW);
    }
    let not_regular = |what: &str| std::io::Error::new(std::io::ErrorKind::InvalidInput, what.to_string());
    let f = match options.open(path) {
        Ok(f) => f,
        // O_NOFOLLOW on a link.
        #[cfg(unix)]
        Err(e) if e.raw_os_error() == Some(libc::ELOOP) => return Err(not_regular("a symbolic link")),
        Err(e) => return Err(e),
    };
    match EntryKind::of(f.metadata()?.file_type()) {
        EntryKind::File => Ok(f),
        EntryKind::Folder => Err(not_regular("a folder")),
        EntryKind::Other(what) => Err(not_regular(what)),
    }
}

/// Reads a whole file as [`open_regular`] opens it.
pub fn read_regular(path: &Path) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let mut out = Vec::new();
    open_regular(path)?.read_to_end(&mut out)?;
    Ok(out)
}

/// Reads a Parquet table written by gaitsweep (float, integer, boolean and
/// string columns) back into typed columns; float nulls become NaN.
pub fn read_parquet(path: &Path) -> std::io::Result<(Table, Vec<(String, String)>)> {
    use arrow_array::Array;
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    let file = open_regular(path)?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(std::io::Error::other)?;
    let meta: Vec<(String, String)> = builder
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .map(|kv| kv.iter().map(|e| (e.key.clone(), e.value.clone().unwrap_or_default())).collect())
        .unwrap_or_default();
    let schema = builder.schema().clone();
    let mut cols: Vec<Column> = schema
        .fields()
        .iter()
        .map(|f| match f.data_type() {
            DataType::Float64 => Ok(Column::F64(Vec::new())),
            DataType::Int64 => Ok(Column::OptI64(Vec::new())),
            DataType::UInt32 => Ok(Column::OptI64(Vec::new())),
            DataType::Boolean => Ok(Column::OptBool(Vec::new())),
            DataType::Utf8 => Ok(Column::Str(Vec::new())),
            other => Err(std::io::Error::other(format!("column {}: unsupported type {other}", f.name()))),
        })
        .collect::<Result<_, _>>()?;
    for batch in builder.build().map_err(std::io::Error::other)? {
        let batch = batch.map_err(std::io::Error::other)?;
        for (col, arr) in cols.iter_mut().zip(batch.columns()) {
            let a = arr.as_any();
            let n = arr.len();
            match col {
                Column::F64(v) => {
                    let x = a.downcast_ref::<Float64Array>().expect("typed by schema");
                    v.extend((0..n).map(|i| if x.is_null(i) { f64::NAN } else { x.value(i) }));
                }
                Column::OptI64(v) => {
                    if let Some(x) = a.downcast_ref::<Int64Array>() {
                        v.extend((0..n).map(|i| (!x.is_null(i)).then(|| x.value(i))));
                    } else {
                        let x = a.downcast_ref::<UInt32Array>().expect("typed by schema");
                        v.extend((0..n).map(|i| (!x.is_null(i)).then(|| x.value(i) as i64)));
                    }
                }
                Column::OptBool(v) => {
                    let x = a.downcast_ref::<BooleanArray>().expect("typed by schema");
                    v.extend((0..n).map(|i| (!x.is_null(i)).then(|| x.value(i))));
                }
                Column::Str(v) => {
                    let x = a.downcast_ref::<StringArray>().expect("typed by schema");
                    v.extend((0..n).map(|i| x.value(i).to_string()));
                }
                _ => unreachable!("only the readable kinds are created"),
            }
        }
    }
    let columns = schema.fields().iter().map(|f| f.name().clone()).zip(cols).collect();
    Ok((Table { columns }, meta))
}

impl Table {
    /// A column by name.
    pub fn get(&self, name: &str) -> Option<&Column> {
        self.columns.iter().find(|(n, _)| n == name).map(|(_, c)| c)
    }

    /// A column's values as floats (integers converted, nulls NaN), if numeric.
    pub fn numbers(&self, name: &str) -> Option<Vec<f64>> {
        Some(match self.get(name)? {
            Column::F64(v) => v.clone(),
            Column::I64(v) => v.iter().map(|x| *x as f64).collect(),
            Column::U32(v) => v.iter().map(|x| *x as f64).collect(),
            Column::OptI64(v) => v.iter().map(|x| x.map_or(f64::NAN, |x| x as f64)).collect(),
            Column::OptU32(v) => v.iter().map(|x| x.map_or(f64::NAN, f64::from)).collect(),
            Column::Bool(v) => v.iter().map(|x| if *x { 1.0 } else { 0.0 }).collect(),
            Column::OptBool(v) => v.iter().map(|x| x.map_or(f64::NAN, |x| if x { 1.0 } else { 0.0 })).collect(),
            Column::Str(_) => return None,
        })
    }

    /// Writes the table as CSV (header, then rows; NaN as empty).
    pub fn write_csv(&self, path: &Path) -> std::io::Result<()> {
        write_atomic(path, |f| {
            let mut w = csv::Writer::from_writer(f);
            w.write_record(self.columns.iter().map(|(n, _)| n.as_str())).map_err(std::io::Error::other)?;
            for i in 0..self.rows() {
                let row: Vec<String> = self
                    .columns
                    .iter()
                    .map(|(_, c)| match c {
                        Column::F64(v) => {
                            if v[i].is_nan() {
                                String::new()
                            } else {
                                format!("{:?}", v[i])
                            }
                        }
                        Column::I64(v) => v[i].to_string(),
                        Column::U32(v) => v[i].to_string(),
                        Column::Bool(v) => v[i].to_string(),
                        Column::Str(v) => v[i].clone(),
                        Column::OptI64(v) => v[i].map_or(String::new(), |x| x.to_string()),
                        Column::OptU32(v) => v[i].map_or(String::new(), |x| x.to_string()),
                        Column::OptBool(v) => v[i].map_or(String::new(), |x| x.to_string()),
                    })
                    .collect();
                w.write_record(&row).map_err(std::io::Error::other)?;
            }
            w.flush()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use parquet::file::reader::{FileReader, SerializedFileReader};

    #[test]
    fn a_round_trip_writes_what_a_single_write_does() {
        let dir = tempfile::Builder::new().prefix("gaitsweep-export-").tempdir().unwrap();
        let path = dir.path().join("t.parquet");
        let mut t = Table::default();
        t.push("x", Column::F64((0..5000).map(|i| i as f64 * 0.37).collect()));
        t.push("n", Column::U32((0..5000).collect()));
        write_parquet(&path, &t, &[]).unwrap();
        // Read back and written again, the trace is the same file: the
        // estimate times the work the run and the merge do.
        assert_eq!(parquet_round_trip(&t).unwrap() as u64, std::fs::metadata(&path).unwrap().len());
    }

    #[test]
    fn every_column_is_written_with_its_kinds_arrow_type_nulls_where_it_may_hold_them() {
        let mut t = Table::default();
        t.push("a", Column::OptU32(vec![Some(3), None]));
        t.push("b", Column::U32(vec![1, 2]));
        t.push("c", Column::OptI64(vec![None, Some(-1)]));
        t.push("d", Column::Bool(vec![true, false]));
        let batch = t.to_batch().unwrap();
        let schema = batch.schema();
        for (f, (_, c)) in schema.fields().iter().zip(&t.columns) {
            assert_eq!(f.data_type(), &c.kind().data_type(), "{}", f.name());
        }
        let nullable: Vec<bool> = schema.fields().iter().map(|f| f.is_nullable()).collect();
        assert_eq!(nullable, [true, false, true, false]);
        assert_eq!(arrow_array::Array::null_count(batch.column(0).as_ref()), 1);
        assert_eq!(t.numbers("a").unwrap()[0], 3.0);
        assert!(t.numbers("a").unwrap()[1].is_nan());
    }

    #[test]
    fn parquet_bytes_are_the_bytes_of_the_file() {
        let dir = tempfile::Builder::new().prefix("gaitsweep-export-").tempdir().unwrap();
        let path = dir.path().join("t.parquet");
        let mut t = Table::default();
        t.push("x", Column::F64(vec![0.5, f64::NAN, 3.0]));
        t.push("s", Column::Str(vec!["a".into(), "b".into(), "c".into()]));
        let meta = [("gaitsweep.seed".to_string(), "3".to_string())];
        write_parquet(&path, &t, &meta).unwrap();
        assert_eq!(parquet_bytes(&t, &meta).unwrap(), std::fs::read(&path).unwrap());
        assert_ne!(parquet_bytes(&t, &[]).unwrap(), std::fs::read(&path).unwrap(), "the metadata is written");
    }

    #[test]
    fn writes_typed_columns_and_metadata() {
        let dir = tempfile::Builder::new().prefix("gaitsweep-export-").tempdir().unwrap();
        let path = dir.path().join("t.parquet");
        let mut t = Table::default();
        t.push("x", Column::F64(vec![1.0, f64::NAN]));
        t.push("n", Column::U32(vec![1, 2]));
        t.push("ok", Column::Bool(vec![true, false]));
        t.push("s", Column::Str(vec!["a".into(), "b".into()]));
        write_parquet(&path, &t, &[("k".into(), "v".into())]).unwrap();
        let r = SerializedFileReader::new(File::open(&path).unwrap()).unwrap();
        let md = r.metadata().file_metadata();
        assert_eq!(md.num_rows(), 2);
        let kv = md.key_value_metadata().unwrap();
        assert!(kv.iter().any(|e| e.key == "k" && e.value.as_deref() == Some("v")));
        // Same table, same bytes.
        let first = std::fs::read(&path).unwrap();
        write_parquet(&path, &t, &[("k".into(), "v".into())]).unwrap();
        assert_eq!(first, std::fs::read(&path).unwrap());
        assert!(!temporary_name(&path).exists());
        // A staged file appears only when committed, and not at all if dropped.
        let other = dir.path().join("u.parquet");
        let staged = stage_parquet(&other, &t, &[]).unwrap();
        assert!(!other.exists() && temporary_name(&other).exists());
        drop(staged);
        assert!(!other.exists() && !temporary_name(&other).exists());
        stage_parquet(&other, &t, &[]).unwrap().commit().unwrap();
        assert!(other.exists() && !temporary_name(&other).exists());
    }
}
