//! Rank statistics for studies that score measures against each other:
//! Spearman's rank correlation (average ranks for ties) and its
//! percentile bootstrap interval; the partial Spearman ρ given a
//! confounder (both ranks regressed on the confounder's, the residuals
//! correlated), its interval by resampling whole clusters (designs, not
//! rows), its permutation p-value, and Holm's adjustment over a family.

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

/// Pearson's r; None for a constant sample.
pub fn pearson(a: &[f64], b: &[f64]) -> Option<f64> {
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

/// The residuals of `a` after its least-squares line on `z`; None when
/// `z` is constant (nothing to regress on).
fn residuals(a: &[f64], z: &[f64]) -> Option<Vec<f64>> {
    let n = a.len() as f64;
    let (ma, mz) = (a.iter().sum::<f64>() / n, z.iter().sum::<f64>() / n);
    let szz: f64 = z.iter().map(|v| (v - mz).powi(2)).sum();
    if szz <= 0.0 {
        return None;
    }
    let b = a
        .iter()
        .zip(z)
        .map(|(x, w)| (x - ma) * (w - mz))
        .sum::<f64>()
        / szz;
    Some(
        a.iter()
            .zip(z)
            .map(|(x, w)| x - ma - b * (w - mz))
            .collect(),
    )
}

/// The residuals of `x`'s ranks after their least-squares line on `z`'s
/// ranks: what the partial Spearman ρ correlates (and a residual plot
/// draws). None for unequal lengths or a constant `z`.
pub fn rank_residuals(x: &[f64], z: &[f64]) -> Option<Vec<f64>> {
    if x.len() != z.len() || x.is_empty() {
        return None;
    }
    residuals(&ranks(x), &ranks(z))
}

/// The coefficient of variation: the population standard deviation over
/// the mean (the article's objective over the grasps' PGRs). None when
/// empty, non-finite or the mean is 0.
pub fn cv(x: &[f64]) -> Option<f64> {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let s = (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n).sqrt();
    (!x.is_empty() && m != 0.0 && (s / m).is_finite()).then_some(s / m)
}

/// The partial Spearman ρ of `x` and `y` given `z`: the ranks of `x` and
/// of `y` each regressed on the ranks of `z`, the Pearson correlation of
/// the residuals (equal to (ρxy − ρxz ρyz)/√((1 − ρxz²)(1 − ρyz²)),
/// tested). None for fewer than 4 triples, unequal lengths, a non-finite
/// value, a constant sample, or `x` or `y` a function of `z`'s ranks.
pub fn partial_spearman(x: &[f64], y: &[f64], z: &[f64]) -> Option<f64> {
    let n = x.len();
    if y.len() != n || z.len() != n || n < 4 || !x.iter().chain(y).chain(z).all(|v| v.is_finite()) {
        return None;
    }
    let rz = ranks(z);
    let ex = residuals(&ranks(x), &rz)?;
    let ey = residuals(&ranks(y), &rz)?;
    // Residuals at round-off of the ranks: x is z's order, nothing left.
    let tiny = |e: &[f64]| e.iter().all(|v| v.abs() < 1e-9 * n as f64);
    if tiny(&ex) || tiny(&ey) {
        return None;
    }
    pearson(&ex, &ey)
}

/// The splitmix64 stream of `seed`.
fn splitmix(seed: u64) -> impl FnMut() -> u64 {
    let mut state = seed;
    move || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
}

/// The 2.5 % and 97.5 % points of sorted values (None when empty).
fn percentile_95(mut v: Vec<f64>) -> Option<(f64, f64)> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v[((q * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
    Some((at(0.025), at(0.975)))
}

/// The 95 % percentile interval of `stat` over rows, resampling whole
/// clusters with replacement (`cluster[i]` names row i's cluster: its
/// design): rows of one design are not independent draws, and resampling
/// rows as if they were gives intervals too narrow. `stat` gets the row
/// indices of a resample (a row repeats when its cluster is drawn twice);
/// resamples whose statistic is undefined are left out. The same seed, the
/// same interval.
pub fn cluster_bootstrap_ci<C: Ord + Clone>(
    cluster: &[C],
    resamples: usize,
    seed: u64,
    stat: impl Fn(&[usize]) -> Option<f64>,
) -> Option<(f64, f64)> {
    let mut groups: std::collections::BTreeMap<C, Vec<usize>> = Default::default();
    for (i, c) in cluster.iter().enumerate() {
        groups.entry(c.clone()).or_default().push(i);
    }
    let groups: Vec<Vec<usize>> = groups.into_values().collect();
    if groups.is_empty() {
        return None;
    }
    let mut next = splitmix(seed);
    let mut values = Vec::with_capacity(resamples);
    let mut rows = Vec::with_capacity(cluster.len());
    for _ in 0..resamples {
        rows.clear();
        for _ in 0..groups.len() {
            rows.extend(&groups[(next() % groups.len() as u64) as usize]);
        }
        if let Some(v) = stat(&rows) {
            values.push(v);
        }
    }
    percentile_95(values)
}

/// The two-sided permutation p-value of the partial Spearman ρ of `x` and
/// `y` given `z` (plain Spearman when `z` is None): the share of
/// `permutations` shuffles of `y`'s residuals (on `z`'s ranks) whose |ρ|
/// reaches the observed one, counting the observed ((1 + hits)/(1 +
/// permutations), never 0). None when ρ is undefined.
pub fn permutation_p(
    x: &[f64],
    y: &[f64],
    z: Option<&[f64]>,
    permutations: usize,
    seed: u64,
) -> Option<f64> {
    let (ex, ey) = match z {
        Some(z) => {
            partial_spearman(x, y, z)?;
            let rz = ranks(z);
            (residuals(&ranks(x), &rz)?, residuals(&ranks(y), &rz)?)
        }
        None => {
            spearman(x, y)?;
            (ranks(x), ranks(y))
        }
    };
    let observed = pearson(&ex, &ey)?.abs();
    let mut next = splitmix(seed);
    let mut shuffled = ey.clone();
    let mut hits = 0usize;
    for _ in 0..permutations {
        for i in (1..shuffled.len()).rev() {
            shuffled.swap(i, (next() % (i as u64 + 1)) as usize);
        }
        if pearson(&ex, &shuffled).is_some_and(|r| r.abs() >= observed - 1e-12) {
            hits += 1;
        }
    }
    Some((1 + hits) as f64 / (1 + permutations) as f64)
}

/// Holm's step-down adjustment of a family's p-values (in their order):
/// the k-th smallest times (m − k + 1), made monotone, at most 1.
pub fn holm(p: &[f64]) -> Vec<f64> {
    let m = p.len();
    let mut idx: Vec<usize> = (0..m).collect();
    idx.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
    let mut out = vec![0.0; m];
    let mut running = 0.0f64;
    for (k, &i) in idx.iter().enumerate() {
        running = running.max(((m - k) as f64 * p[i]).min(1.0));
        out[i] = running;
    }
    out
}

/// Whether a sample is constant to round-off: its spread (max − min)
/// within [`TIE_RTOL`] of its largest magnitude. Such a measure is
/// reported as constant, never correlated.
pub fn is_constant(x: &[f64]) -> bool {
    let (lo, hi) = x
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    let scale = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    x.is_empty() || hi - lo <= TIE_RTOL * scale
}

/// The 95 % percentile bootstrap interval of Spearman's ρ: `resamples`
/// resamplings of the pairs with replacement, drawn from a splitmix64
/// stream of `seed` (the same seed, the same interval); resamples whose ρ
/// is undefined (a constant resample) are left out. None when ρ itself is.
pub fn spearman_ci(x: &[f64], y: &[f64], resamples: usize, seed: u64) -> Option<(f64, f64)> {
    spearman(x, y)?;
    let n = x.len();
    let mut next = splitmix(seed);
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
    percentile_95(rhos)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rank_residuals_are_what_the_partial_rho_correlates_and_cv_is_the_population_one() {
        let x = [1.0, 4.0, 2.0, 8.0, 5.0, 7.0];
        let y = [2.0, 3.0, 1.0, 9.0, 4.0, 5.0];
        let z = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let (ex, ey) = (
            rank_residuals(&x, &z).unwrap(),
            rank_residuals(&y, &z).unwrap(),
        );
        assert!((pearson(&ex, &ey).unwrap() - partial_spearman(&x, &y, &z).unwrap()).abs() < 1e-12);
        // The residuals sum to 0 and are orthogonal to z's ranks.
        assert!(ex.iter().sum::<f64>().abs() < 1e-12);
        assert!(
            ex.iter()
                .zip(&z)
                .map(|(e, r)| e * (r - 3.5))
                .sum::<f64>()
                .abs()
                < 1e-12
        );
        assert_eq!(rank_residuals(&x, &[1.0; 6]), None);
        assert_eq!(rank_residuals(&x, &z[..3]), None);
        // std of [2, 4] is 1 (population), mean 3.
        assert_eq!(cv(&[2.0, 4.0]), Some(1.0 / 3.0));
        assert_eq!(cv(&[-1.0, 1.0]), None);
        assert_eq!(cv(&[]), None);
    }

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

    /// The residual form equals the closed form of the partial correlation
    /// on ranks; a y that is only z's order shown through x has none left.
    #[test]
    fn the_partial_spearman_removes_the_confounder() {
        let z: Vec<f64> = (0..40).map(|k| k as f64).collect();
        let x: Vec<f64> = z.iter().map(|v| v + 6.0 * (v * 1.3).sin()).collect();
        let y: Vec<f64> = z.iter().map(|v| v + 6.0 * (v * 0.7).cos()).collect();
        let (rxy, rxz, ryz) = (
            spearman(&x, &y).unwrap(),
            spearman(&x, &z).unwrap(),
            spearman(&y, &z).unwrap(),
        );
        let closed = (rxy - rxz * ryz) / ((1.0 - rxz * rxz) * (1.0 - ryz * ryz)).sqrt();
        let r = partial_spearman(&x, &y, &z).unwrap();
        assert!((r - closed).abs() < 1e-12, "{r} {closed}");
        // x and y both track z: large ρ, small partial ρ.
        assert!(rxy > 0.8 && r.abs() < 0.5, "{rxy} {r}");
        // y a monotone function of z: nothing left to correlate.
        let y2: Vec<f64> = z.iter().map(|v| v.powi(3)).collect();
        assert_eq!(partial_spearman(&x, &y2, &z), None);
        assert_eq!(partial_spearman(&x[..3], &y[..3], &z[..3]), None);
    }

    /// Holm on a textbook family: sorted 0.005, 0.01, 0.03, 0.04 times 4,
    /// 3, 2, 1 and made monotone.
    #[test]
    fn holm_adjusts_step_down() {
        let a = holm(&[0.01, 0.04, 0.03, 0.005]);
        let want = [0.03, 0.06, 0.06, 0.02];
        for (g, w) in a.iter().zip(want) {
            assert!((g - w).abs() < 1e-15, "{a:?}");
        }
        assert_eq!(holm(&[0.5, 0.9]), vec![1.0, 1.0]);
        assert!(holm(&[]).is_empty());
    }

    /// Resampling whole clusters: rows that repeat their design's value add
    /// no information, and the interval is wider than the rows' own.
    #[test]
    fn the_cluster_interval_resamples_designs_not_rows() {
        // 12 designs, 5 rows each sharing the design's x and y (plus a
        // row-level wiggle in y).
        let (mut x, mut y, mut c) = (vec![], vec![], vec![]);
        for d in 0..12 {
            let xd = d as f64;
            let yd = xd + 5.0 * (xd * 2.1).sin();
            for r in 0..5 {
                x.push(xd);
                y.push(yd + 0.01 * r as f64);
                c.push(d);
            }
        }
        let stat = |rows: &[usize]| {
            let bx: Vec<f64> = rows.iter().map(|&i| x[i]).collect();
            let by: Vec<f64> = rows.iter().map(|&i| y[i]).collect();
            spearman(&bx, &by)
        };
        let (lo, hi) = cluster_bootstrap_ci(&c, 2000, 3, stat).unwrap();
        let (rlo, rhi) = spearman_ci(&x, &y, 2000, 3).unwrap();
        let r = spearman(&x, &y).unwrap();
        assert!(lo < r && r < hi, "{lo} {r} {hi}");
        assert!(
            hi - lo > 1.5 * (rhi - rlo),
            "clusters {lo}..{hi}, rows {rlo}..{rhi}"
        );
        assert_eq!(cluster_bootstrap_ci(&c, 2000, 3, stat), Some((lo, hi)));
    }

    /// A strong correlation gets a small p, an independent pair a large
    /// one; never 0 (the observed counts).
    #[test]
    fn the_permutation_p_value_tells_signal_from_noise() {
        let z: Vec<f64> = (0..30).map(|k| ((k * 7) % 30) as f64).collect();
        let x: Vec<f64> = (0..30).map(|k| k as f64).collect();
        let y: Vec<f64> = x.iter().map(|v| v + 3.0 * (v * 1.9).sin()).collect();
        let noise: Vec<f64> = (0..30).map(|k| ((k * 11 + 5) % 30) as f64).collect();
        let p = permutation_p(&x, &y, Some(&z), 999, 1).unwrap();
        assert!((1.0 / 1000.0..0.01).contains(&p), "{p}");
        let q = permutation_p(&x, &noise, None, 999, 1).unwrap();
        assert!(q > 0.05, "{q}");
        assert_eq!(permutation_p(&x, &[1.0; 30], None, 99, 1), None);
    }

    #[test]
    fn constant_to_round_off_is_constant() {
        assert!(is_constant(&[
            0.7,
            0.7 * (1.0 + 1.6e-11),
            0.7 * (1.0 - 2e-15)
        ]));
        assert!(!is_constant(&[0.7, 0.7 * (1.0 + 1e-6)]));
        assert!(is_constant(&[]));
        assert!(is_constant(&[0.0, 0.0]));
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
