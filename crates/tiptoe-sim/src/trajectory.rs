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

    /// Reads the text of a `trajectory.csv`: a header row of names, then rows of numbers (an empty
    /// cell, `NaN` or `nan` is NaN; `inf` and `-inf` are infinities). The first column must be `t`.
    /// Errors name the line and the column.
    pub fn from_csv(text: &str) -> Result<Trajectory, String> {
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        let (_, header) = lines.next().ok_or("the file is empty")?;
        let columns: Vec<String> = header
            .split(',')
            .map(|c| c.trim().trim_matches('"').to_string())
            .collect();
        if columns.first().map(String::as_str) != Some("t") {
            return Err(format!(
                "line 1: the first column must be `t`, found {:?}",
                columns.first().map(String::as_str).unwrap_or("")
            ));
        }
        let mut traj = Trajectory::new(columns);
        let mut row = Vec::with_capacity(traj.columns.len());
        for (i, line) in lines {
            row.clear();
            for (k, cell) in line.split(',').enumerate() {
                let cell = cell.trim();
                let v = match cell {
                    "" | "NaN" | "nan" => f64::NAN,
                    _ => cell.parse::<f64>().map_err(|_| {
                        format!(
                            "line {}, column `{}`: {cell:?} is not a number",
                            i + 1,
                            traj.columns.get(k).map(String::as_str).unwrap_or("?")
                        )
                    })?,
                };
                row.push(v);
            }
            if row.len() != traj.columns.len() {
                return Err(format!(
                    "line {}: {} values for {} columns",
                    i + 1,
                    row.len(),
                    traj.columns.len()
                ));
            }
            traj.push(&row);
        }
        Ok(traj)
    }

    /// Room for `rows` more rows in every column, so that pushing them does not reallocate.
    pub fn reserve(&mut self, rows: usize) {
        for c in &mut self.data {
            c.reserve(rows);
        }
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
