//! A simulated run as a table of named columns sampled on a time grid (what `trajectory.csv` holds).

use serde::Serialize;

/// Named columns of equal length; column 0 is `t`.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Trajectory {
    /// Column names (`t`, `q1`, ..., `qd1`, ..., `tau2`, ..., `y2c`, `qf`, `L`, `Y1`, `Y2`, `Tc`, `sat2`, ...).
    pub columns: Vec<String>,
    /// `data[k]` is column k.
    pub data: Vec<Vec<f64>>,
}

impl Trajectory {
    /// An empty table with these columns.
    pub fn new(columns: Vec<String>) -> Trajectory {
        let data = vec![Vec::new(); columns.len()];
        Trajectory { columns, data }
    }

    /// Append one row (must have one value per column).
    pub fn push(&mut self, row: &[f64]) {
        debug_assert_eq!(row.len(), self.columns.len());
        for (c, v) in self.data.iter_mut().zip(row) {
            c.push(*v);
        }
    }

    /// A column by name.
    pub fn col(&self, name: &str) -> Option<&[f64]> {
        self.columns
            .iter()
            .position(|c| c == name)
            .map(|k| self.data[k].as_slice())
    }

    /// The time column.
    pub fn t(&self) -> &[f64] {
        self.data.first().map(|v| v.as_slice()).unwrap_or(&[])
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.t().len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}
