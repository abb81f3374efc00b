//! Dense row-major matrix of design points.

use crate::error::{GsaError, invalid};

/// Dense row-major `f64` matrix: one row per model run, one column per factor.
#[derive(Debug, Clone, PartialEq)]
pub struct Matrix {
    rows: usize,
    cols: usize,
    data: Vec<f64>,
}

impl Matrix {
    /// Wraps row-major `data` of `rows × cols` values; `cols` must be at least 1.
    pub fn from_row_major(rows: usize, cols: usize, data: Vec<f64>) -> Result<Self, GsaError> {
        if cols == 0 {
            return Err(invalid("cols", cols, "at least 1"));
        }
        let expected = rows.checked_mul(cols).ok_or_else(|| invalid("rows", rows, "rows × cols to fit in memory"))?;
        if data.len() != expected {
            return Err(GsaError::LengthMismatch { what: "data", expected, actual: data.len() });
        }
        Ok(Self { rows, cols, data })
    }

    /// A `rows × cols` matrix of zeros (`cols >= 1` is the caller's invariant).
    pub(crate) fn zeros(rows: usize, cols: usize) -> Self {
        debug_assert!(cols > 0);
        Self { rows, cols, data: vec![0.0; rows * cols] }
    }

    /// Number of rows (model runs).
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns (factors).
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Row `i` as a slice.
    ///
    /// # Panics
    /// If `i >= self.rows()`.
    pub fn row(&self, i: usize) -> &[f64] {
        &self.data[i * self.cols..(i + 1) * self.cols]
    }

    /// Mutable row `i`.
    pub(crate) fn row_mut(&mut self, i: usize) -> &mut [f64] {
        &mut self.data[i * self.cols..(i + 1) * self.cols]
    }

    /// Element at row `i`, column `j`.
    ///
    /// # Panics
    /// If the position is out of range.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        assert!(j < self.cols, "column {j} out of range for {} columns", self.cols);
        self.data[i * self.cols + j]
    }

    /// Iterates over the rows in order.
    pub fn iter_rows(&self) -> impl ExactSizeIterator<Item = &[f64]> {
        self.data.chunks_exact(self.cols)
    }

    /// All values, row-major.
    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }

    /// Consumes the matrix and returns its row-major values.
    pub fn into_vec(self) -> Vec<f64> {
        self.data
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn from_row_major_checks_shape() {
        let m = Matrix::from_row_major(2, 3, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]).unwrap();
        assert_eq!(m.row(1), &[4.0, 5.0, 6.0]);
        assert_eq!(m.get(0, 2), 3.0);
        assert_eq!(m.iter_rows().len(), 2);
        assert_eq!(
            Matrix::from_row_major(2, 3, vec![0.0; 5]),
            Err(GsaError::LengthMismatch { what: "data", expected: 6, actual: 5 })
        );
        assert!(matches!(Matrix::from_row_major(0, 0, vec![]), Err(GsaError::InvalidArgument { name: "cols", .. })));
    }
}
