//! Columnar tables with a unit on every numeric column, written to Parquet atomically.

use std::collections::{BTreeMap, HashMap};
use std::fs::{self, File};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow::array::{ArrayRef, BooleanArray, Float64Array, StringArray, UInt64Array};
use arrow::datatypes::{DataType, Field, Schema};
use arrow::record_batch::RecordBatch;
use parquet::arrow::ArrowWriter;
use parquet::basic::Compression;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use thiserror::Error;

/// Why a table could not be built or written.
#[derive(Debug, Error)]
pub enum TableError {
    /// File-system failure on `path`.
    #[error("{path}: {source}")]
    Io {
        /// File concerned.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// Parquet encoding failure on `path`.
    #[error("{path}: {source}")]
    Parquet {
        /// File concerned.
        path: PathBuf,
        /// Cause.
        source: parquet::errors::ParquetError,
    },
    /// Columns of different lengths, or another Arrow-level inconsistency.
    #[error("building the Arrow batch: {0}")]
    Arrow(#[from] arrow::error::ArrowError),
}

/// A table under construction: named columns, each numeric column carrying its unit both in
/// the column name (`roll_deg`) and in the Arrow field metadata key `unit`.
#[derive(Default)]
pub struct Table {
    fields: Vec<Field>,
    columns: Vec<ArrayRef>,
}

fn with_meta(field: Field, unit: Option<&str>, description: &str) -> Field {
    let mut meta = HashMap::from([("description".to_string(), description.to_string())]);
    if let Some(u) = unit {
        meta.insert("unit".to_string(), u.to_string());
    }
    field.with_metadata(meta)
}

impl Table {
    /// An empty table.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a float column; NaN values are stored as nulls.
    pub fn f64(
        &mut self,
        name: &str,
        unit: &str,
        description: &str,
        values: impl IntoIterator<Item = f64>,
    ) -> &mut Self {
        let array: Float64Array = values.into_iter().map(|v| (!v.is_nan()).then_some(v)).collect();
        self.push(with_meta(Field::new(name, DataType::Float64, true), Some(unit), description), Arc::new(array))
    }

    /// Adds an unsigned integer column.
    pub fn u64(&mut self, name: &str, description: &str, values: impl IntoIterator<Item = u64>) -> &mut Self {
        let array: UInt64Array = values.into_iter().map(Some).collect();
        self.push(with_meta(Field::new(name, DataType::UInt64, false), None, description), Arc::new(array))
    }

    /// Adds a nullable unsigned integer column.
    pub fn opt_u64(
        &mut self,
        name: &str,
        description: &str,
        values: impl IntoIterator<Item = Option<u64>>,
    ) -> &mut Self {
        let array: UInt64Array = values.into_iter().collect();
        self.push(with_meta(Field::new(name, DataType::UInt64, true), None, description), Arc::new(array))
    }

    /// Adds a string column.
    pub fn str<S: AsRef<str>>(
        &mut self,
        name: &str,
        description: &str,
        values: impl IntoIterator<Item = S>,
    ) -> &mut Self {
        let array: StringArray = values.into_iter().map(|s| Some(s.as_ref().to_string())).collect();
        self.push(with_meta(Field::new(name, DataType::Utf8, false), None, description), Arc::new(array))
    }

    /// Adds a nullable string column.
    pub fn opt_str<S: AsRef<str>>(
        &mut self,
        name: &str,
        description: &str,
        values: impl IntoIterator<Item = Option<S>>,
    ) -> &mut Self {
        let array: StringArray = values.into_iter().map(|s| s.map(|s| s.as_ref().to_string())).collect();
        self.push(with_meta(Field::new(name, DataType::Utf8, true), None, description), Arc::new(array))
    }

    /// Adds a nullable boolean column.
    pub fn opt_bool(
        &mut self,
        name: &str,
        description: &str,
        values: impl IntoIterator<Item = Option<bool>>,
    ) -> &mut Self {
        let array: BooleanArray = values.into_iter().collect();
        self.push(with_meta(Field::new(name, DataType::Boolean, true), None, description), Arc::new(array))
    }

    /// Adds a boolean column.
    pub fn bool(&mut self, name: &str, description: &str, values: impl IntoIterator<Item = bool>) -> &mut Self {
        let array: BooleanArray = values.into_iter().map(Some).collect();
        self.push(with_meta(Field::new(name, DataType::Boolean, false), None, description), Arc::new(array))
    }

    fn push(&mut self, field: Field, column: ArrayRef) -> &mut Self {
        self.fields.push(field);
        self.columns.push(column);
        self
    }

    /// The table as one Arrow record batch.
    pub fn into_batch(self) -> Result<RecordBatch, TableError> {
        Ok(RecordBatch::try_new(Arc::new(Schema::new(self.fields)), self.columns)?)
    }
}

/// Writer settings of every dhis Parquet file: Snappy pages and the file key-value metadata.
pub fn writer_properties(metadata: &[(&str, String)]) -> WriterProperties {
    WriterProperties::builder()
        .set_compression(Compression::SNAPPY)
        .set_key_value_metadata(Some(
            metadata.iter().map(|(k, v)| KeyValue::new((*k).to_string(), v.clone())).collect(),
        ))
        .build()
}

/// Writes `batch` to `path` as Parquet with file key-value `metadata`. The file is written
/// beside its final path and renamed into place once complete, so a reader never sees a
/// partial file.
pub fn write_parquet(path: &Path, batch: &RecordBatch, metadata: &[(&str, String)]) -> Result<(), TableError> {
    let io = |source| TableError::Io { path: path.to_path_buf(), source };
    let pq = |source| TableError::Parquet { path: path.to_path_buf(), source };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        fs::create_dir_all(dir).map_err(io)?;
    }
    let tmp = partial_path(path);
    let props = writer_properties(metadata);
    let file = File::create(&tmp).map_err(io)?;
    let result = (|| {
        let mut writer = ArrowWriter::try_new(file, batch.schema(), Some(props)).map_err(pq)?;
        writer.write(batch).map_err(pq)?;
        writer.close().map_err(pq)?;
        fs::rename(&tmp, path).map_err(io)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// The file key-value metadata of a Parquet file (the counterpart of `metadata` in
/// [`write_parquet`]); keys without a value are left out.
pub fn read_metadata(path: &Path) -> Result<BTreeMap<String, String>, TableError> {
    let file = File::open(path).map_err(|source| TableError::Io { path: path.to_path_buf(), source })?;
    let reader = parquet::file::serialized_reader::SerializedFileReader::new(file)
        .map_err(|source| TableError::Parquet { path: path.to_path_buf(), source })?;
    Ok(parquet::file::reader::FileReader::metadata(&reader)
        .file_metadata()
        .key_value_metadata()
        .into_iter()
        .flatten()
        .filter_map(|kv| Some((kv.key.clone(), kv.value.clone()?)))
        .collect())
}

/// Where a file is written before it is renamed to `path`.
pub fn partial_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(".partial");
    path.with_file_name(name)
}
