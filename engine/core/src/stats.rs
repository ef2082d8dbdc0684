//! Rank statistics for studies that score measures against each other:
//! Spearman's rank correlation (average ranks for ties) and its
//! percentile bootstrap interval.

/// Values closer than this fraction of a sample's largest magnitude are
/// ties: a measure constant to round-off (PGR spread 2e-15 … 1.6e-11 of
/// itself across designs) has no order to correlate, and its ρ is
/// undefined rather than ±1 from its last digits.
pub const TIE_RTOL: f64 = 1e-9;

/// Ranks 1..n, ties (within [`TIE_RTOL`] of the sample's largest
/// magnitude) sharing their average rank.
pub fn ranks(x: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..x.len()).collect();
    idx.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    let tol = TIE_RTOL * x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut r = vec![0.0; x.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && x[idx[j + 1]] - x[idx[i]] <= tol {
            j += 1;
        }
        let avg = (i + j) as f64 / 2.0 + 1.0;
        for &k in &idx[i..=j] {
            r[k] = avg;
        }
        i = j + 1;
    }
    r
}

fn pearson(a: &[f64], b: &[f64]) -> Option<f64> {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma).powi(2);
        sbb += (y - mb).powi(2);
    }
    (saa > 0.0 && sbb > 0.0).then(|| (sab / (saa * sbb).sqrt()).clamp(-1.0, 1.0))
}

/// Spearman's ρ of paired samples (the Pearson correlation of their
/// ranks); None for fewer than 3 pairs, unequal lengths, a non-finite value
/// or a constant sample (ρ undefined).
pub fn spearman(x: &[f64], y: &[f64]) -> Option<f64> {
    if x.len() != y.len() || x.len() < 3 || !x.iter().chain(y).all(|v| v.is_finite()) {
        return None;
    }
    pearson(&ranks(x), &ranks(y))
}

/// The 95 % percentile bootstrap interval of Spearman's ρ: `resamples`
/// resamplings of the pairs with replacement, drawn from a splitmix64
/// stream of `seed` (the same seed, the same interval); resamples whose ρ
/// is undefined (a constant resample) are left out. None when ρ itself is.
pub fn spearman_ci(x: &[f64], y: &[f64], resamples: usize, seed: u64) -> Option<(f64, f64)> {
    spearman(x, y)?;
    let n = x.len();
    let mut state = seed;
    let mut next = move || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    };
    let mut rhos = Vec::with_capacity(resamples);
    let (mut bx, mut by) = (vec![0.0; n], vec![0.0; n]);
    for _ in 0..resamples {
        for k in 0..n {
            let i = (next() % n as u64) as usize;
            bx[k] = x[i];
            by[k] = y[i];
        }
        if let Some(r) = spearman(&bx, &by) {
            rhos.push(r);
        }
    }
    if rhos.is_empty() {
        return None;
    }
    rhos.sort_by(f64::total_cmp);
    let at = |q: f64| rhos[((q * (rhos.len() - 1) as f64).round() as usize).min(rhos.len() - 1)];
    Some((at(0.025), at(0.975)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ties_share_their_average_rank() {
        assert_eq!(ranks(&[3.0, 1.0, 3.0, 2.0]), vec![3.5, 1.0, 3.5, 2.0]);
        // Equal to round-off is equal.
        assert_eq!(
            ranks(&[3.0, 1.0, 3.0 + 1e-14, 2.0]),
            vec![3.5, 1.0, 3.5, 2.0]
        );
    }

    /// A sample constant to 14 digits has no order: ρ undefined, not 1
    /// (found by the hostile round, from `pgr` values equal to round-off).
    #[test]
    fn a_sample_constant_to_round_off_has_no_correlation() {
        let x = [
            0.7,
            0.7 * (1.0 + 2e-15),
            0.7 * (1.0 + 1.6e-11),
            0.7 * (1.0 - 3e-12),
        ];
        let y = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(spearman(&x, &y), None);
        assert_eq!(spearman_ci(&x, &y, 200, 1), None);
        // Distinct at 1e-6: ranked.
        let x = [
            0.7,
            0.7 * (1.0 + 1e-6),
            0.7 * (1.0 + 2e-6),
            0.7 * (1.0 + 3e-6),
        ];
        assert_eq!(spearman(&x, &y), Some(1.0));
    }

    #[test]
    fn spearman_matches_the_hand_computed_value_and_its_limits() {
        // Ranks [1..5] and [1, 2, 3.5, 5, 3.5]: ρ = 8/√95 = 0.82078268166812…
        let r = spearman(&[1.0, 2.0, 3.0, 4.0, 5.0], &[5.0, 6.0, 7.0, 8.0, 7.0]).unwrap();
        assert!((r - 8.0 / 95f64.sqrt()).abs() < 1e-15, "{r}");
        let up = [0.1, 0.5, 0.7, 2.0];
        assert_eq!(spearman(&up, &[1.0, 10.0, 100.0, 1e4]), Some(1.0));
        assert_eq!(spearman(&up, &[4.0, 3.0, 2.0, 1.0]), Some(-1.0));
        assert_eq!(spearman(&up, &[1.0, 1.0, 1.0, 1.0]), None);
        assert_eq!(spearman(&up[..2], &[1.0, 2.0]), None);
        assert_eq!(spearman(&up, &[1.0, f64::NAN, 2.0, 3.0]), None);
    }

    #[test]
    fn the_bootstrap_interval_holds_rho_and_repeats_with_its_seed() {
        let x: Vec<f64> = (0..30).map(|k| k as f64).collect();
        let y: Vec<f64> = x.iter().map(|v| v + 8.0 * (v * 1.7).sin()).collect();
        let r = spearman(&x, &y).unwrap();
        let (lo, hi) = spearman_ci(&x, &y, 2000, 7).unwrap();
        assert!(lo < r && r < hi && hi <= 1.0 && lo > 0.0, "{lo} {r} {hi}");
        assert_eq!(spearman_ci(&x, &y, 2000, 7), Some((lo, hi)));
        assert_ne!(spearman_ci(&x, &y, 2000, 8), Some((lo, hi)));
    }
}
