//! Statistics over arrays of numbers: mean, std, cv, extremes, weighted sums, Spearman's ρ and its bootstrap interval, the partial ρ given a confounder with its cluster-bootstrap interval and permutation p-value, Holm's adjustment.

use super::*;

/// Three arrays of numbers of one length.
fn three(a: &Array, b: &Array, c: &Array, what: &str) -> Rhai<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let (x, y, z) = (numbers(a, what)?, numbers(b, what)?, numbers(c, what)?);
    if x.len() != y.len() || x.len() != z.len() {
        return err(format!(
            "{what}: arrays of one length, got {}, {} and {}",
            x.len(),
            y.len(),
            z.len()
        ));
    }
    Ok((x, y, z))
}

/// Statistics over arrays of numbers.
pub(super) fn module() -> Module {
    let mut t = Topic::default();
    // Statistics.
    fn mean(x: &[f64]) -> Rhai<f64> {
        if x.is_empty() {
            return err("mean of an empty array");
        }
        Ok(x.iter().sum::<f64>() / x.len() as f64)
    }
    fn std(x: &[f64]) -> Rhai<f64> {
        let m = mean(x)?;
        Ok((x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / x.len() as f64).sqrt())
    }
    t.func("mean", |a: Array| mean(&numbers(&a, "mean")?));
    // Spearman's rank correlation and its 95 % bootstrap interval (unit ()
    // where ρ is undefined: fewer than 3 pairs, a constant sample).
    t.func("spearman", |a: Array, b: Array| -> Rhai<Dynamic> {
        let (x, y) = (numbers(&a, "spearman")?, numbers(&b, "spearman")?);
        if x.len() != y.len() {
            return err(format!(
                "spearman: arrays of one length, got {} and {}",
                x.len(),
                y.len()
            ));
        }
        Ok(handopt_core::stats::spearman(&x, &y).map_or(Dynamic::UNIT, Dynamic::from_float))
    });
    t.func(
        "spearman_ci",
        |a: Array, b: Array, resamples: i64, seed: i64| -> Rhai<Dynamic> {
            let (x, y) = (numbers(&a, "spearman_ci")?, numbers(&b, "spearman_ci")?);
            if x.len() != y.len() || !(1..=1_000_000).contains(&resamples) {
                return err("spearman_ci: arrays of one length and 1 to 10^6 resamples");
            }
            let ci = handopt_core::stats::spearman_ci(&x, &y, resamples as usize, seed as u64);
            Ok(ci.map_or(Dynamic::UNIT, |(lo, hi)| {
                Dynamic::from_array(vec![Dynamic::from_float(lo), Dynamic::from_float(hi)])
            }))
        },
    );
    confounded(&mut t);
    t.func("std", |a: Array| std(&numbers(&a, "std")?));
    t.func("cv", |a: Array| -> Rhai<f64> {
        let x = numbers(&a, "cv")?;
        mean(&x)?;
        handopt_core::stats::cv(&x).ok_or_else(|| "cv: the mean is 0".into())
    });
    t.func("min_of", |a: Array| -> Rhai<f64> {
        let x = numbers(&a, "min_of")?;
        x.iter()
            .copied()
            .reduce(f64::min)
            .ok_or_else(|| "min_of an empty array".into())
    });
    t.func("max_of", |a: Array| -> Rhai<f64> {
        let x = numbers(&a, "max_of")?;
        x.iter()
            .copied()
            .reduce(f64::max)
            .ok_or_else(|| "max_of an empty array".into())
    });
    t.func("sum_of", |a: Array| -> Rhai<f64> {
        Ok(numbers(&a, "sum_of")?.iter().sum())
    });
    t.func("weighted_sum", |a: Array, w: Array| -> Rhai<f64> {
        let (x, w) = (numbers(&a, "weighted_sum")?, numbers(&w, "weighted_sum")?);
        if x.len() != w.len() {
            return err(format!(
                "weighted_sum: {} values but {} weights",
                x.len(),
                w.len()
            ));
        }
        Ok(x.iter().zip(&w).map(|(a, b)| a * b).sum())
    });
    t.func(
        "normalise",
        |x: Dynamic, lo: Dynamic, hi: Dynamic| -> Rhai<f64> {
            let (Some(x), Some(lo), Some(hi)) = (number(&x), number(&lo), number(&hi)) else {
                return err("normalise(x, lo, hi): expected numbers");
            };
            if hi == lo {
                return err("normalise: hi equals lo");
            }
            Ok((x - lo) / (hi - lo))
        },
    );
    t.into_module()
}

/// The partial Spearman ρ given a confounder, its cluster interval and
/// permutation p-value, Holm's adjustment and the constant test.
fn confounded(t: &mut Topic) {
    t.func(
        "partial_spearman",
        |a: Array, b: Array, c: Array| -> Rhai<Dynamic> {
            let (x, y, z) = three(&a, &b, &c, "partial_spearman")?;
            Ok(handopt_core::stats::partial_spearman(&x, &y, &z)
                .map_or(Dynamic::UNIT, Dynamic::from_float))
        },
    );
    // The partial ρ's interval over resamples of whole clusters (designs).
    t.func(
        "partial_spearman_ci",
        |a: Array,
         b: Array,
         c: Array,
         clusters: Array,
         resamples: i64,
         seed: i64|
         -> Rhai<Dynamic> {
            let what = "partial_spearman_ci";
            let (x, y, z) = three(&a, &b, &c, what)?;
            let ids: Vec<String> = clusters.iter().map(|v| v.to_string()).collect();
            if ids.len() != x.len() || !(1..=1_000_000).contains(&resamples) {
                return err(format!(
                    "{what}: one cluster per value and 1 to 10^6 resamples"
                ));
            }
            let pick = |rows: &[usize], v: &[f64]| rows.iter().map(|&i| v[i]).collect::<Vec<_>>();
            let ci = handopt_core::stats::cluster_bootstrap_ci(
                &ids,
                resamples as usize,
                seed as u64,
                |rows| {
                    handopt_core::stats::partial_spearman(
                        &pick(rows, &x),
                        &pick(rows, &y),
                        &pick(rows, &z),
                    )
                },
            );
            Ok(ci.map_or(Dynamic::UNIT, |(lo, hi)| {
                Dynamic::from_array(vec![Dynamic::from_float(lo), Dynamic::from_float(hi)])
            }))
        },
    );
    t.func(
        "partial_spearman_p",
        |a: Array, b: Array, c: Array, permutations: i64, seed: i64| -> Rhai<Dynamic> {
            let (x, y, z) = three(&a, &b, &c, "partial_spearman_p")?;
            if !(1..=1_000_000).contains(&permutations) {
                return err("partial_spearman_p: 1 to 10^6 permutations");
            }
            Ok(handopt_core::stats::permutation_p(
                &x,
                &y,
                Some(&z),
                permutations as usize,
                seed as u64,
            )
            .map_or(Dynamic::UNIT, Dynamic::from_float))
        },
    );
    t.func("holm", |a: Array| -> Rhai<Array> {
        let p = numbers(&a, "holm")?;
        if p.iter().any(|v| !(0.0..=1.0).contains(v)) {
            return err("holm: p-values from 0 to 1");
        }
        Ok(handopt_core::stats::holm(&p)
            .into_iter()
            .map(Dynamic::from_float)
            .collect())
    });
    t.func("is_constant", |a: Array| -> Rhai<bool> {
        Ok(handopt_core::stats::is_constant(&numbers(
            &a,
            "is_constant",
        )?))
    });
}
