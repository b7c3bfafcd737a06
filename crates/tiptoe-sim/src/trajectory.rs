//! A simulated run as a table of named columns sampled on a time grid (what `trajectory.csv` holds).

use serde::Serialize;
use std::cell::RefCell;

/// The most column buffers a thread keeps for reuse ([`Trajectory::recycle`]).
const MAX_SPARE: usize = 256;

thread_local! {
    /// Column buffers given back on this thread, empty, for the next [`Trajectory::reserve`].
    static SPARE: RefCell<Vec<Vec<f64>>> = const { RefCell::new(Vec::new()) };
}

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

    /// Room for `rows` more rows in every column, so that pushing them does not reallocate. An empty
    /// column takes its buffer from those [`Trajectory::recycle`] gave back on this thread, if any.
    pub fn reserve(&mut self, rows: usize) {
        SPARE.with(|spare| {
            let mut spare = spare.borrow_mut();
            for c in &mut self.data {
                if c.capacity() == 0 {
                    if let Some(buffer) = spare.pop() {
                        *c = buffer;
                    }
                }
                c.reserve(rows);
            }
        });
    }

    /// Gives the columns' buffers back for the next trajectory of this thread to reserve (see
    /// [`Trajectory::reserve`]), for a caller that runs many simulations in turn and keeps only what
    /// it measured of each, as a sweep does. Freed, a run's columns (a megabyte for Fig 10) go back to
    /// the system, and the next run's first writes page-fault them in again: about 5 % of a Fig 10
    /// run (`perf stat`: its system time). The thread keeps the buffers (at most 256: in a sweep, the
    /// columns of its last run) until it ends or a later trajectory takes them.
    pub fn recycle(self) {
        SPARE.with(|spare| {
            let mut spare = spare.borrow_mut();
            for mut c in self.data {
                if spare.len() < MAX_SPARE && c.capacity() > 0 {
                    c.clear();
                    spare.push(c);
                }
            }
        });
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

#[cfg(test)]
mod tests {
    use super::Trajectory;

    fn table(rows: usize) -> Trajectory {
        let mut t = Trajectory::new(vec!["t".into(), "x".into()]);
        t.reserve(rows);
        for k in 0..rows {
            t.push(&[k as f64, -(k as f64)]);
        }
        t
    }

    #[test]
    fn a_recycled_trajectory_lends_its_buffers_to_the_next_and_nothing_of_its_rows() {
        let first = table(1000);
        let buffers: Vec<*const f64> = first.data.iter().map(|c| c.as_ptr()).collect();
        first.recycle();
        // the next table of this thread reuses both buffers, empty, and fills them anew
        let mut next = Trajectory::new(vec!["t".into(), "y".into()]);
        next.reserve(500);
        let mut reused: Vec<*const f64> = next.data.iter().map(|c| c.as_ptr()).collect();
        reused.sort();
        let mut expected = buffers.clone();
        expected.sort();
        assert_eq!(reused, expected);
        assert!(next.is_empty() && next.data.iter().all(|c| c.capacity() >= 1000));
        next.push(&[1.0, 2.0]);
        assert_eq!(next.col("y"), Some(&[2.0][..]));
        // a buffer too small is grown, and the rows are those pushed
        next.recycle();
        let again = table(3000);
        assert_eq!(again.len(), 3000);
        assert_eq!(again.col("x").unwrap()[2999], -2999.0);
    }
}
