//! Summaries of a sample: the numbers every table of episodes prints.

/// Mean, spread and quantiles of a sample of values (e.g. IoU_30 over
/// episodes). An empty sample has `n = 0` and NaN everywhere else.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Summary {
    /// Values summarised.
    pub n: usize,
    /// Arithmetic mean.
    #[serde(deserialize_with = "nan_if_null")]
    pub mean: f64,
    /// Population standard deviation (numpy's default, as the thesis's tables).
    #[serde(deserialize_with = "nan_if_null")]
    pub std: f64,
    /// Standard error of the mean, √(s² / n) with the sample variance s²
    /// (divided by n − 1; by 1 for a single value).
    #[serde(deserialize_with = "nan_if_null")]
    pub sem: f64,
    /// Smallest value.
    #[serde(deserialize_with = "nan_if_null")]
    pub min: f64,
    /// 5th percentile (nearest rank, [`quantile`]).
    #[serde(deserialize_with = "nan_if_null")]
    pub p05: f64,
    /// Median (nearest rank).
    #[serde(deserialize_with = "nan_if_null")]
    pub median: f64,
    /// 95th percentile (nearest rank).
    #[serde(deserialize_with = "nan_if_null")]
    pub p95: f64,
    /// Largest value.
    #[serde(deserialize_with = "nan_if_null")]
    pub max: f64,
}

/// An f64 that JSON wrote as `null` (serde_json's NaN, as an empty
/// sample's summary has) read back as NaN.
fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let v: Option<f64> = serde::Deserialize::deserialize(d)?;
    Ok(v.unwrap_or(f64::NAN))
}

impl Summary {
    /// The summary of `values`.
    pub fn of(values: &[f64]) -> Summary {
        let (mean, std) = mean_std(values);
        let n = values.len();
        let mut sorted = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        let q = |p: f64| quantile_sorted(&sorted, p);
        let nan_if_empty = |x: f64| if n == 0 { f64::NAN } else { x };
        Summary {
            n,
            mean: nan_if_empty(mean),
            std: nan_if_empty(std),
            sem: nan_if_empty(standard_error(values)),
            min: q(0.0),
            p05: q(0.05),
            median: q(0.5),
            p95: q(0.95),
            max: q(1.0),
        }
    }
}

/// Two policies compared on the same episodes: the differences
/// d_e = b_e − a_e of a metric (e.g. IoU_30) on each episode e both ran.
/// Pairing removes what the episodes share (their rocks and goal), so the
/// standard error of the mean difference is usually well below that of two
/// independent means.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Paired {
    /// Episodes compared.
    pub n: usize,
    /// Mean of b − a.
    pub mean: f64,
    /// Standard error of that mean ([`standard_error`] of the differences).
    pub sem: f64,
    /// Episodes where b is above a.
    pub wins: usize,
    /// Episodes where b is below a.
    pub losses: usize,
}

impl Paired {
    /// The paired differences `b[e] − a[e]`; `a` and `b` hold the same
    /// episodes in the same order (the caller pairs them). NaN mean and
    /// standard error when empty.
    ///
    /// # Panics
    /// If the slices differ in length.
    pub fn of(a: &[f64], b: &[f64]) -> Paired {
        assert_eq!(a.len(), b.len(), "paired samples differ in length");
        let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| y - x).collect();
        let nan_if_empty = |x: f64| if d.is_empty() { f64::NAN } else { x };
        Paired {
            n: d.len(),
            mean: nan_if_empty(mean_std(&d).0),
            sem: nan_if_empty(standard_error(&d)),
            wins: d.iter().filter(|&&x| x > 0.0).count(),
            losses: d.iter().filter(|&&x| x < 0.0).count(),
        }
    }

    /// The mean difference in standard errors (the paired t statistic);
    /// infinite when every difference is the same non-zero value.
    pub fn t(&self) -> f64 {
        self.mean / self.sem
    }
}

/// Mean and population standard deviation; (0, 0) for an empty slice.
pub fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    let s = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt();
    (m, s)
}

/// Standard error of the mean, √(s² / n) with s² = Σ(x − m)² / (n − 1).
pub fn standard_error(v: &[f64]) -> f64 {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    (var / n).sqrt()
}

/// The `q` quantile of `v` (0 ≤ q ≤ 1) by nearest rank: the value at
/// index round((n − 1)·q) of the sorted sample; NaN when `v` is empty.
pub fn quantile(v: &[f64], q: f64) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    quantile_sorted(&v, q)
}

fn quantile_sorted(sorted: &[f64], q: f64) -> f64 {
    sorted
        .get(((sorted.len().max(1) - 1) as f64 * q).round() as usize)
        .copied()
        .unwrap_or(f64::NAN)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_of_a_small_sample() {
        let s = Summary::of(&[4.0, 1.0, 3.0, 2.0]);
        assert_eq!(s.n, 4);
        assert_eq!(s.mean, 2.5);
        assert!((s.std - 1.25f64.sqrt()).abs() < 1e-15);
        assert!((s.sem - (5.0f64 / 3.0 / 4.0).sqrt()).abs() < 1e-15);
        assert_eq!((s.min, s.median, s.max), (1.0, 3.0, 4.0));
        assert_eq!(quantile(&[3.0, 1.0, 2.0], 0.5), 2.0);
    }

    #[test]
    fn paired_differences() {
        let p = Paired::of(&[1.0, 2.0, 3.0, 4.0], &[1.5, 2.0, 3.5, 5.0]);
        assert_eq!((p.n, p.wins, p.losses), (4, 3, 0));
        assert_eq!(p.mean, 0.5);
        // Differences 0.5, 0, 0.5, 1: sample variance 1/6.
        assert!((p.sem - (1.0f64 / 6.0 / 4.0).sqrt()).abs() < 1e-15);
        assert!((p.t() - 0.5 / (1.0f64 / 24.0).sqrt()).abs() < 1e-12);
        // A constant offset is paired away entirely: the unpaired SEs would not be.
        let q = Paired::of(&[0.1, 0.5, 0.9], &[0.2, 0.6, 1.0]);
        assert!(q.sem < 1e-15 && q.mean > 0.099);
        assert!(Paired::of(&[], &[]).mean.is_nan());
    }

    #[test]
    fn empty_sample_is_nan() {
        let s = Summary::of(&[]);
        assert_eq!(s.n, 0);
        assert!(s.mean.is_nan() && s.sem.is_nan() && s.median.is_nan());
        assert_eq!(mean_std(&[]), (0.0, 0.0));
    }
}
