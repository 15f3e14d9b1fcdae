//! The sample times of a motion at a fixed rate (`deform --emit`, the bindings' `sample`).

use crate::QueryError;

/// Largest number of rows --emit writes (a guard against a mistyped --rate filling the disk).
pub const MAX_EMIT_ROWS: f64 = 10_000_000.0;

/// Upper bound on the bytes of one emitted row: 13 numbers in shortest round-trip form (at
/// most 24 characters each, e.g. `-1.2345678901234567e-300`) with their separators, plus, in
/// JSON, the keys and brackets of one sample object.
pub const MAX_ROW_BYTES: u64 = 13 * 25 + 64;

/// Largest --emit file (1 GiB), checked from the row count before any work: a mistyped --rate
/// must not fill the disk or run for minutes.
pub const MAX_EMIT_BYTES: u64 = 1 << 30;

/// The sample times of --emit as a count and a rule, so that rows stream without a list:
/// k / rate for k = 0..n, the last one replaced by (or followed by) t_h itself.
#[derive(Debug, Clone, Copy)]
pub struct SampleTimes {
    t_h: f64,
    rate: f64,
    /// Index of the last multiple of 1/rate at or before t_h (within rounding).
    n: usize,
    /// Whether t_h follows as a row of its own (not a multiple of 1/rate).
    extra_end: bool,
}

impl SampleTimes {
    /// The rows for motion time `t_h` at `rate` Hz, refused (with the count, the size and the
    /// flag to change) beyond [`MAX_EMIT_ROWS`] rows or [`MAX_EMIT_BYTES`].
    pub fn new(t_h: f64, rate: f64) -> Result<Self, QueryError> {
        let steps = t_h * rate;
        let too_many = |rows: f64| {
            let bytes = rows * MAX_ROW_BYTES as f64;
            let max_rate = (MAX_EMIT_BYTES / MAX_ROW_BYTES).min(MAX_EMIT_ROWS as u64) as f64 / t_h;
            QueryError::input(format!(
                "--rate {}: {} rows over t_h = {} s would make a file of up to {} MiB, above \
                 --emit's limit of {MAX_EMIT_ROWS:.0} rows and {} MiB; lower --rate (at most {max_rate:.0} Hz here)",
                crate::fmt_given(rate),
                if rows < 1e15 {
                    format!("{rows:.0}")
                } else {
                    format!("{rows:e}")
                },
                crate::fmt_given(t_h),
                crate::fmt_num(bytes / 1048576.0, 1),
                MAX_EMIT_BYTES >> 20
            ))
        };
        if !(steps + 2.0 <= MAX_EMIT_ROWS) || !((steps + 2.0) * MAX_ROW_BYTES as f64 <= MAX_EMIT_BYTES as f64)
        {
            return Err(too_many(steps + 2.0));
        }
        // a multiple of 1/rate within rounding counts as the end, so 100 Hz over 1 s gives 101 rows
        let n = (steps + 1e-9 * steps.max(1.0)).floor() as usize;
        let last = (n as f64 / rate).min(t_h);
        Ok(SampleTimes {
            t_h,
            rate,
            n,
            extra_end: t_h - last > 1e-9 * t_h,
        })
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.n + 1 + usize::from(self.extra_end)
    }

    /// Whether there are no rows (never: t = 0 is always one).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The time of row `k`.
    pub fn at(&self, k: usize) -> f64 {
        if k == self.len() - 1 {
            self.t_h
        } else {
            (k as f64 / self.rate).min(self.t_h)
        }
    }
}
