//! Arrow tables into Python (the C stream interface, no copy through files), Parquet files
//! read back, and the small result tables of `simulate` and `ride` built from the runs
//! layout's column definitions.

use std::path::Path;
use std::sync::Arc;

use arrow::array::{
    Array, ArrayRef, BooleanArray, DictionaryArray, Float64Array, Int64Array, StringArray, StringDictionaryBuilder,
    new_empty_array,
};
use arrow::datatypes::{Field, Int32Type, Schema, SchemaRef};
use arrow::record_batch::RecordBatch;
use dhis_study::schema;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3_arrow::PyTable;

/// Batches as a `pyarrow.Table`, handed over through the Arrow C stream interface.
pub(crate) fn to_pyarrow(py: Python<'_>, batches: Vec<RecordBatch>, schema: SchemaRef) -> PyResult<Bound<'_, PyAny>> {
    PyTable::try_new(batches, schema)?.into_pyarrow(py)
}

/// Every batch of a Parquet file with its Arrow schema (the one dhis wrote, metadata included).
pub(crate) fn read_parquet(path: &Path) -> Result<(Vec<RecordBatch>, SchemaRef), String> {
    let (schema, batches) = dhis_study::io::batches(path).map_err(|e| e.to_string())?;
    let batches = batches
        .map(|b| b.map_err(|e| e.to_string()).and_then(|b| empty_null_dictionaries(&b)))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((batches, schema))
}

/// The batch with the dictionary of every all-null category column emptied. Arrow's Parquet
/// reader gives such a column a dictionary of one empty string where the writer (and pyarrow's
/// reader) have none; the values are the same, and the tables then compare equal.
fn empty_null_dictionaries(b: &RecordBatch) -> Result<RecordBatch, String> {
    let mut columns = b.columns().to_vec();
    for c in columns.iter_mut() {
        if c.null_count() != c.len() {
            continue;
        }
        if let Some(d) = c.as_any().downcast_ref::<DictionaryArray<Int32Type>>() {
            let values = new_empty_array(d.values().data_type());
            *c = Arc::new(DictionaryArray::try_new(d.keys().clone(), values).map_err(|e| e.to_string())?);
        }
    }
    RecordBatch::try_new(b.schema(), columns).map_err(|e| e.to_string())
}

/// A column of a small result table.
pub(crate) enum Col {
    /// A category (dictionary of strings).
    Category(Vec<Option<&'static str>>),
    /// Text.
    Text(Vec<Option<String>>),
    /// float64.
    Float(Vec<Option<f64>>),
    /// int64.
    Int(Vec<Option<i64>>),
    /// bool.
    Bool(Vec<Option<bool>>),
}

impl Col {
    fn array(self) -> ArrayRef {
        match self {
            Col::Category(v) => {
                let mut b = StringDictionaryBuilder::<Int32Type>::new();
                for x in v {
                    b.append_option(x);
                }
                Arc::new(b.finish())
            }
            Col::Text(v) => Arc::new(StringArray::from(v)),
            // Values that are not numbers are stored as null, as in every dhis file.
            Col::Float(v) => {
                Arc::new(Float64Array::from(v.into_iter().map(|x| x.filter(|x| x.is_finite())).collect::<Vec<_>>()))
            }
            Col::Int(v) => Arc::new(Int64Array::from(v)),
            Col::Bool(v) => Arc::new(BooleanArray::from(v)),
        }
    }
}

/// A table of runs-layout columns (their types, units and meanings from [`schema::runs`]),
/// with `metadata` on the schema.
pub(crate) fn runs_columns<'py>(
    py: Python<'py>,
    columns: Vec<(&'static str, Col)>,
    metadata: &[(String, String)],
) -> PyResult<Bound<'py, PyAny>> {
    let layout = schema::runs();
    let mut fields = Vec::with_capacity(columns.len());
    let mut arrays = Vec::with_capacity(columns.len());
    for (name, col) in columns {
        let field: Field = match layout.index(name) {
            Some(i) => layout.columns[i].field(),
            None => return Err(PyRuntimeError::new_err(format!("internal error: no runs column `{name}`"))),
        };
        let array = col.array();
        // Nullable where this table needs it (a failed run's metrics), whatever the layout says.
        fields.push(field.with_nullable(true).with_data_type(array.data_type().clone()));
        arrays.push(array);
    }
    let schema = Arc::new(Schema::new_with_metadata(
        fields,
        metadata.iter().cloned().collect::<std::collections::HashMap<String, String>>(),
    ));
    let batch = RecordBatch::try_new(schema.clone(), arrays).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    to_pyarrow(py, vec![batch], schema)
}
