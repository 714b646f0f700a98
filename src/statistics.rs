//! The statistics of a comparison (`compare`'s `summary.md`): interquartile means with 95 %
//! percentile-bootstrap intervals, bootstrap intervals of a difference between two arms, and the
//! exact Mann–Whitney U test.
//!
//! Why these: a comparison has 3–5 seeds an arm. The interquartile mean (rliable's IQM, scipy's
//! `trim_mean(x, 0.25)`: drop ⌊n/4⌋ values at each end, average the rest) is less at the mercy of
//! one lucky seed than the mean and less coarse than the median; the bootstrap interval says how
//! far it could move; with one task the stratified bootstrap is a resampling of seeds within each
//! arm. The U test's p-value is exact (every split of the pooled seeds), since normal
//! approximations are poor at 5 against 5. Resampling draws from one seeded generator, so a
//! report is the same every time it is written.

use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Bootstrap replicates per interval (rliable's README uses 50 000 for aggregates; the arms here
/// have ≤ 10 seeds, where 20 000 resamples pin the 2.5 % and 97.5 % points to well under 1 % of
/// the spread).
pub const REPLICATES: usize = 20_000;

/// A point estimate and its 95 % interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The statistic on the data.
    pub point: f64,
    /// 2.5 % point of the bootstrap distribution.
    pub lo: f64,
    /// 97.5 % point.
    pub hi: f64,
}

impl Estimate {
    /// `0.861 [0.841, 0.894]` with `decimals` digits; the point alone where the interval is not
    /// finite (one seed), `—` where the point is not (no finished run). Every report writes
    /// estimates this way.
    pub fn to_text(&self, decimals: usize) -> String {
        if !self.point.is_finite() {
            return "—".into();
        }
        if self.lo.is_finite() {
            format!("{:.d$} [{:.d$}, {:.d$}]", self.point, self.lo, self.hi, d = decimals)
        } else {
            format!("{:.d$}", self.point, d = decimals)
        }
    }

    /// Whether the interval lies entirely above 0 or entirely below it.
    pub fn excludes_zero(&self) -> bool {
        self.lo > 0.0 || self.hi < 0.0
    }
}

/// Interquartile mean: drops ⌊n/4⌋ values from each end of the sorted sample and averages the
/// rest (NaN for an empty sample).
pub fn iqm(values: &[f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let cut = v.len() / 4;
    let kept = &v[cut..v.len() - cut];
    kept.iter().sum::<f64>() / kept.len() as f64
}

/// Arithmetic mean (NaN for an empty sample).
pub fn mean(values: &[f64]) -> f64 {
    if values.is_empty() { f64::NAN } else { values.iter().sum::<f64>() / values.len() as f64 }
}

/// The `q` quantile (0–1) of sorted `v` with linear interpolation (numpy's default).
fn quantile(v: &[f64], q: f64) -> f64 {
    let pos = q * (v.len() - 1) as f64;
    let (i, frac) = (pos.floor() as usize, pos - pos.floor());
    if i + 1 < v.len() { v[i] + frac * (v[i + 1] - v[i]) } else { v[i] }
}

fn resample(values: &[f64], rng: &mut ChaCha8Rng, out: &mut Vec<f64>) {
    out.clear();
    out.extend((0..values.len()).map(|_| values[rng.random_range(0..values.len())]));
}

fn interval(point: f64, mut reps: Vec<f64>) -> Estimate {
    reps.retain(|x| x.is_finite());
    if reps.is_empty() {
        return Estimate { point, lo: f64::NAN, hi: f64::NAN };
    }
    reps.sort_by(f64::total_cmp);
    Estimate { point, lo: quantile(&reps, 0.025), hi: quantile(&reps, 0.975) }
}

/// `stat` of one arm's per-seed values with its 95 % percentile-bootstrap interval (seeds
/// redrawn with replacement; `seed` fixes the draws).
pub fn bootstrap(values: &[f64], stat: fn(&[f64]) -> f64, seed: u64) -> Estimate {
    let point = stat(values);
    if values.len() < 2 {
        return Estimate { point, lo: f64::NAN, hi: f64::NAN };
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut buf = Vec::with_capacity(values.len());
    let reps = (0..REPLICATES)
        .map(|_| {
            resample(values, &mut rng, &mut buf);
            stat(&buf)
        })
        .collect();
    interval(point, reps)
}

/// `stat(a) − stat(b)` with its 95 % bootstrap interval, each arm's seeds redrawn on their own
/// (rliable's independent stratified bootstrap).
pub fn bootstrap_difference(a: &[f64], b: &[f64], stat: fn(&[f64]) -> f64, seed: u64) -> Estimate {
    let point = stat(a) - stat(b);
    if a.len() < 2 || b.len() < 2 {
        return Estimate { point, lo: f64::NAN, hi: f64::NAN };
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut ba, mut bb) = (Vec::with_capacity(a.len()), Vec::with_capacity(b.len()));
    let reps = (0..REPLICATES)
        .map(|_| {
            resample(a, &mut rng, &mut ba);
            resample(b, &mut rng, &mut bb);
            stat(&ba) - stat(&bb)
        })
        .collect();
    interval(point, reps)
}

/// Mann–Whitney U of `a` against `b`: the pairs with a > b, ties counted ½.
pub fn mann_whitney_u(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .map(|&x| {
            b.iter()
                .map(|&y| {
                    if x > y {
                        1.0
                    } else if x == y {
                        0.5
                    } else {
                        0.0
                    }
                })
                .sum::<f64>()
        })
        .sum()
}

/// Two-sided exact p-value of the Mann–Whitney U test: the fraction of all C(n+m, n) ways to
/// split the pooled values into groups of `a`'s and `b`'s sizes whose U lies at least as far
/// from n·m/2 as the observed one (ties handled by the permutation itself). `None` when a group
/// is empty or there are more than a million splits.
pub fn mann_whitney_p(a: &[f64], b: &[f64]) -> Option<f64> {
    let (n, m) = (a.len(), b.len());
    if n == 0 || m == 0 {
        return None;
    }
    let total = n + m;
    let splits = binomial(total, n)?;
    if splits > 1_000_000 {
        return None;
    }
    let pooled: Vec<f64> = a.iter().chain(b).copied().collect();
    let centre = (n * m) as f64 / 2.0;
    let observed = (mann_whitney_u(a, b) - centre).abs();
    let (mut extreme, mut count) = (0u64, 0u64);
    let mut pick: Vec<usize> = (0..n).collect();
    let (mut ga, mut gb) = (Vec::with_capacity(n), Vec::with_capacity(m));
    loop {
        ga.clear();
        gb.clear();
        let mut j = 0;
        for (i, &x) in pooled.iter().enumerate() {
            if j < n && pick[j] == i {
                ga.push(x);
                j += 1;
            } else {
                gb.push(x);
            }
        }
        count += 1;
        if (mann_whitney_u(&ga, &gb) - centre).abs() >= observed - 1e-9 {
            extreme += 1;
        }
        // Next n-combination of 0..total in lexicographic order.
        let Some(i) = (0..n).rev().find(|&i| pick[i] < total - n + i) else { break };
        pick[i] += 1;
        for k in i + 1..n {
            pick[k] = pick[k - 1] + 1;
        }
    }
    Some(extreme as f64 / count as f64)
}

fn binomial(n: usize, k: usize) -> Option<u64> {
    let mut r: u64 = 1;
    for i in 0..k.min(n - k) {
        r = r.checked_mul((n - i) as u64)? / (i as u64 + 1);
    }
    Some(r)
}

/// The smallest two-sided p-value the exact U test can give for groups of `n` and `m` (every
/// value of one group above every value of the other): 2 / C(n + m, n). With 5 against 5 it is
/// 0.008, so "p < 0.01" is the strongest statement such a comparison can make.
pub fn mann_whitney_p_floor(n: usize, m: usize) -> Option<f64> {
    if n == 0 || m == 0 {
        return None;
    }
    binomial(n + m, n).map(|c| (2.0 / c as f64).min(1.0))
}

/// Welch's 95 % interval for mean(a) − mean(b) (Student's t with the Welch–Satterthwaite
/// degrees of freedom): the parametric interval beside the percentile bootstrap, which is too
/// narrow with 5 seeds an arm (it resamples only the values seen).
pub fn welch_difference(a: &[f64], b: &[f64]) -> Estimate {
    let point = mean(a) - mean(b);
    if a.len() < 2 || b.len() < 2 {
        return Estimate { point, lo: f64::NAN, hi: f64::NAN };
    }
    let var = |v: &[f64]| {
        let m = mean(v);
        v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64
    };
    let (qa, qb) = (var(a) / a.len() as f64, var(b) / b.len() as f64);
    let se = (qa + qb).sqrt();
    if se == 0.0 {
        return Estimate { point, lo: point, hi: point };
    }
    let df = (qa + qb).powi(2) / (qa * qa / (a.len() - 1) as f64 + qb * qb / (b.len() - 1) as f64);
    let t = student_t_975(df);
    Estimate { point, lo: point - t * se, hi: point + t * se }
}

/// The 97.5 % point of Student's t with `df` degrees of freedom: the table for 1–30 (linear
/// between integers), then the normal's 1.960 approached as 1.960 + 2.4 / df.
fn student_t_975(df: f64) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145, 2.131,
        2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042,
    ];
    if !df.is_finite() || df > 30.0 {
        return 1.960 + 2.4 / df.max(30.0);
    }
    let df = df.max(1.0);
    let (i, frac) = (df.floor() as usize, df - df.floor());
    if i >= 30 { T[29] } else { T[i - 1] + frac * (T[i.min(29)] - T[i - 1]) }
}

/// Fisher's exact test (two-sided) on a 2 × 2 table: `a` of `n` in one group and `b` of `m` in
/// the other have the property (e.g. seeds reaching eval success 0.5 by the budget). The p-value
/// sums the hypergeometric probabilities of every table with the same margins that is no more
/// likely than the observed one (R's `fisher.test`, with its 1e-7 relative tolerance).
pub fn fisher_exact(a: usize, n: usize, b: usize, m: usize) -> f64 {
    let k = a + b;
    let ln_choose = |n: usize, k: usize| -> f64 { ln_factorial(n) - ln_factorial(k) - ln_factorial(n - k) };
    let ln_total = ln_choose(n + m, k);
    let prob = |x: usize| (ln_choose(n, x) + ln_choose(m, k - x) - ln_total).exp();
    let observed = prob(a);
    let (lo, hi) = (k.saturating_sub(m), k.min(n));
    (lo..=hi).map(prob).filter(|&p| p <= observed * (1.0 + 1e-7)).sum::<f64>().min(1.0)
}

fn ln_factorial(n: usize) -> f64 {
    (2..=n).map(|i| (i as f64).ln()).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn estimates_are_written_one_way() {
        let e = Estimate { point: 0.8612, lo: 0.8407, hi: 0.8941 };
        assert_eq!(e.to_text(3), "0.861 [0.841, 0.894]");
        assert_eq!(e.to_text(2), "0.86 [0.84, 0.89]");
        assert_eq!(Estimate { point: 1.5, lo: f64::NAN, hi: f64::NAN }.to_text(2), "1.50");
        assert_eq!(Estimate { point: f64::NAN, lo: 0.0, hi: 1.0 }.to_text(3), "—");
    }

    #[test]
    fn welch_fisher_and_the_p_floor_match_their_textbook_values() {
        // 5 against 5: the exact test cannot go below 2 / 252.
        assert!((mann_whitney_p_floor(5, 5).unwrap() - 2.0 / 252.0).abs() < 1e-15);
        assert!((mann_whitney_p_floor(10, 10).unwrap() - 2.0 / 184_756.0).abs() < 1e-18);
        // Welch on [1..5] against [2..6] + 3: difference −4, var 2.5 each, se = 1, df = 8,
        // t(8) = 2.306 (scipy.stats.ttest_ind(equal_var=False) gives the same).
        let e = welch_difference(&[1.0, 2.0, 3.0, 4.0, 5.0], &[5.0, 6.0, 7.0, 8.0, 9.0]);
        assert!((e.point + 4.0).abs() < 1e-12 && (e.hi - (-4.0 + 2.306)).abs() < 1e-9, "{e:?}");
        // Fisher: 5 of 5 against 0 of 5 is 2 / 252 (R: fisher.test(matrix(c(5,0,0,5),2))).
        assert!((fisher_exact(5, 5, 0, 5) - 2.0 / 252.0).abs() < 1e-12);
        // 5 of 5 against 2 of 5: p = 0.1667 (R gives 0.1667).
        assert!((fisher_exact(5, 5, 2, 5) - 1.0 / 6.0).abs() < 1e-9, "{}", fisher_exact(5, 5, 2, 5));
        assert!((fisher_exact(2, 5, 2, 5) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn iqm_drops_a_quarter_at_each_end_without_interpolation() {
        // scipy.stats.trim_mean([1, 2, 3, 4, 100], 0.25) == 3.0 (drops 1 and 100).
        assert_eq!(iqm(&[100.0, 2.0, 3.0, 1.0, 4.0]), 3.0);
        // n = 3: ⌊3/4⌋ = 0, the plain mean.
        assert_eq!(iqm(&[1.0, 2.0, 6.0]), 3.0);
        // n = 8: drops two at each end.
        assert_eq!(iqm(&[0.0, 0.0, 1.0, 2.0, 3.0, 4.0, 9.0, 9.0]), 2.5);
        assert!(iqm(&[]).is_nan());
    }

    #[test]
    fn bootstrap_interval_brackets_the_estimate_and_is_reproducible() {
        let v = [0.1, 0.4, 0.35, 0.2, 0.5];
        let e = bootstrap(&v, iqm, 7);
        assert!(e.lo <= e.point && e.point <= e.hi, "{e:?}");
        assert!(e.lo >= 0.1 && e.hi <= 0.5, "{e:?}");
        assert_eq!(e, bootstrap(&v, iqm, 7));
        let constant = bootstrap(&[0.3; 5], iqm, 1);
        assert!((constant.lo - 0.3).abs() < 1e-12 && (constant.hi - 0.3).abs() < 1e-12);
    }

    #[test]
    fn a_clear_difference_excludes_zero_and_no_difference_does_not() {
        let a = [0.6, 0.7, 0.65, 0.8, 0.75];
        let b = [0.1, 0.2, 0.15, 0.05, 0.2];
        let d = bootstrap_difference(&a, &b, mean, 3);
        assert!(d.excludes_zero() && d.point > 0.4, "{d:?}");
        let same = bootstrap_difference(&a, &a, mean, 3);
        assert!(!same.excludes_zero(), "{same:?}");
    }

    #[test]
    fn mann_whitney_matches_its_exact_tables() {
        // Complete separation of 5 against 5: U = 25, two-sided p = 2 / C(10, 5) = 2/252.
        let a = [6.0, 7.0, 8.0, 9.0, 10.0];
        let b = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(mann_whitney_u(&a, &b), 25.0);
        let p = mann_whitney_p(&a, &b).expect("p");
        assert!((p - 2.0 / 252.0).abs() < 1e-12, "{p}");
        // Identical samples: U = n·m/2 and p = 1.
        assert_eq!(mann_whitney_u(&[1.0, 1.0], &[1.0, 1.0]), 2.0);
        assert_eq!(mann_whitney_p(&[1.0, 2.0, 3.0], &[1.0, 2.0, 3.0]), Some(1.0));
        // 3 against 3, separated: p = 2 / 20 (the smallest two-sided p at that size).
        assert_eq!(mann_whitney_p(&[4.0, 5.0, 6.0], &[1.0, 2.0, 3.0]), Some(0.1));
        assert_eq!(mann_whitney_p(&[], &[1.0]), None);
    }
}
