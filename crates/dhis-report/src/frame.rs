//! A whole Parquet file in memory, column by column: the result files dhis writes are small
//! enough (a paper study is at most a few thousand rows) that a report can hold them.

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};

use arrow::array::{Array, BooleanArray, Float64Array, StringArray, UInt64Array};
use arrow::datatypes::DataType;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

use crate::ReportError;

/// One column; nulls are `None`.
#[derive(Clone, Debug, PartialEq)]
pub enum Column {
    /// float64 column.
    F64(Vec<Option<f64>>),
    /// uint64 column.
    U64(Vec<Option<u64>>),
    /// string column.
    Str(Vec<Option<String>>),
    /// boolean column.
    Bool(Vec<Option<bool>>),
}

/// The columns of one Parquet file, by name.
#[derive(Clone, Debug)]
pub struct Frame {
    /// File the frame was read from (named in errors).
    pub path: PathBuf,
    rows: usize,
    columns: BTreeMap<String, Column>,
}

impl Frame {
    /// Reads every row group of `path`; columns of types dhis never writes are skipped.
    pub fn read(path: &Path) -> Result<Self, ReportError> {
        let pq = |e: parquet::errors::ParquetError| ReportError::Parquet {
            path: path.to_path_buf(),
            message: e.to_string(),
        };
        let file = File::open(path).map_err(|source| ReportError::Io { path: path.to_path_buf(), source })?;
        let reader = ParquetRecordBatchReaderBuilder::try_new(file).map_err(pq)?.build().map_err(pq)?;
        let mut columns: BTreeMap<String, Column> = BTreeMap::new();
        let mut rows = 0;
        for batch in reader {
            let batch = batch.map_err(|e| ReportError::Parquet { path: path.to_path_buf(), message: e.to_string() })?;
            rows += batch.num_rows();
            for (field, array) in batch.schema().fields().iter().zip(batch.columns()) {
                let any = array.as_any();
                let name = field.name().clone();
                match field.data_type() {
                    DataType::Float64 => {
                        let a = any.downcast_ref::<Float64Array>().expect("float64 column");
                        let v = a.iter();
                        match columns.entry(name).or_insert_with(|| Column::F64(Vec::new())) {
                            Column::F64(c) => c.extend(v),
                            _ => unreachable!("one type per column"),
                        }
                    }
                    DataType::UInt64 => {
                        let a = any.downcast_ref::<UInt64Array>().expect("uint64 column");
                        match columns.entry(name).or_insert_with(|| Column::U64(Vec::new())) {
                            Column::U64(c) => c.extend(a.iter()),
                            _ => unreachable!("one type per column"),
                        }
                    }
                    DataType::Utf8 => {
                        let a = any.downcast_ref::<StringArray>().expect("utf8 column");
                        match columns.entry(name).or_insert_with(|| Column::Str(Vec::new())) {
                            Column::Str(c) => c.extend(a.iter().map(|s| s.map(str::to_string))),
                            _ => unreachable!("one type per column"),
                        }
                    }
                    DataType::Boolean => {
                        let a = any.downcast_ref::<BooleanArray>().expect("boolean column");
                        match columns.entry(name).or_insert_with(|| Column::Bool(Vec::new())) {
                            Column::Bool(c) => c.extend(a.iter()),
                            _ => unreachable!("one type per column"),
                        }
                    }
                    _ => {}
                }
            }
        }
        Ok(Self { path: path.to_path_buf(), rows, columns })
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.rows
    }

    /// Whether the file has no rows.
    pub fn is_empty(&self) -> bool {
        self.rows == 0
    }

    /// Whether a column of that name exists.
    pub fn has(&self, name: &str) -> bool {
        self.columns.contains_key(name)
    }

    fn missing(&self, name: &str, kind: &'static str) -> ReportError {
        ReportError::Column { path: self.path.clone(), column: name.to_string(), expected: kind }
    }

    /// A float64 column.
    pub fn f64(&self, name: &str) -> Result<&[Option<f64>], ReportError> {
        match self.columns.get(name) {
            Some(Column::F64(c)) => Ok(c),
            _ => Err(self.missing(name, "float64")),
        }
    }

    /// A string column.
    pub fn str(&self, name: &str) -> Result<&[Option<String>], ReportError> {
        match self.columns.get(name) {
            Some(Column::Str(c)) => Ok(c),
            _ => Err(self.missing(name, "string")),
        }
    }
}
