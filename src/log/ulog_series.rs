//! One ULog topic on the reader's time base: bracketing samples, linear interpolation with a
//! gap tolerance, flags and held states (see [`super::ulog_rows`]).

use super::ulog::{Topic, UlogError, UlogFile};

/// A gap longer than this many median sample intervals of a topic leaves rows without data.
pub const GAP_INTERVALS: f64 = 2.5;

/// A topic on the time base: its times (s, on the log's t axis) and the gap tolerance.
pub struct Series<'a> {
    pub topic: &'a Topic,
    pub name: &'a str,
    pub t: Vec<f64>,
    pub tol: f64,
}

impl<'a> Series<'a> {
    pub fn new(file: &'a UlogFile, name: &'a str, t0_us: u64) -> Option<Series<'a>> {
        let topic = file.topics.get(name).filter(|t| t.len() >= 2)?;
        let t: Vec<f64> = topic
            .t_us
            .iter()
            .map(|&u| (u as f64 - t0_us as f64) * 1e-6)
            .collect();
        let mut dts: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
        dts.sort_by(f64::total_cmp);
        let tol = GAP_INTERVALS * dts[dts.len() / 2].max(1e-4);
        Some(Series {
            topic,
            name,
            t,
            tol,
        })
    }

    pub fn span(&self) -> (f64, f64) {
        (self.t[0], self.t[self.t.len() - 1])
    }

    /// The two samples around `t` and the weight of the second, or `None` if they are too far
    /// apart (or `t` is outside the topic).
    pub fn bracket(&self, t: f64) -> Option<(usize, usize, f64)> {
        let i = self.t.partition_point(|&x| x < t);
        if i < self.t.len() && self.t[i] == t {
            return Some((i, i, 0.0));
        }
        if i == 0 || i >= self.t.len() || self.t[i] - self.t[i - 1] > self.tol {
            return None;
        }
        let w = (t - self.t[i - 1]) / (self.t[i] - self.t[i - 1]);
        Some((i - 1, i, w))
    }

    /// A field the reader needs (an error naming the topic and field if missing).
    pub fn col(&self, name: &str, file: &str) -> Result<&'a [f64], UlogError> {
        self.topic.field(name).ok_or_else(|| UlogError::Topic {
            file: file.to_string(),
            topic: self.name.to_string(),
            why: format!("has no field {name}"),
        })
    }

    /// Linear interpolation of `col` at `t` (NaN when not bracketed).
    pub fn at(&self, col: &[f64], t: f64) -> f64 {
        self.bracket(t)
            .map_or(f64::NAN, |(a, b, w)| col[a] + w * (col[b] - col[a]))
    }

    /// A flag that holds at `t` only if it holds at both samples around it (`None`: no
    /// samples around `t`).
    pub fn flag(&self, col: &[f64], t: f64) -> Option<bool> {
        self.bracket(t)
            .map(|(a, b, _)| col[a] >= 0.5 && col[b] >= 0.5)
    }

    /// The last sample at or before `t` (zero-order hold), for state flags.
    pub fn held(&self, col: &[f64], t: f64) -> Option<f64> {
        let i = self.t.partition_point(|&x| x <= t);
        (i > 0).then(|| col[i - 1])
    }
}
