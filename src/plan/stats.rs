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
    fn empty_sample_is_nan() {
        let s = Summary::of(&[]);
        assert_eq!(s.n, 0);
        assert!(s.mean.is_nan() && s.sem.is_nan() && s.median.is_nan());
        assert_eq!(mean_std(&[]), (0.0, 0.0));
    }
}
