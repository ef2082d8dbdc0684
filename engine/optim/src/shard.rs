//! Shard K of N: the one way a run's work is split between processes. The
//! grid, the sweep and the Latin hypercube keep the designs numbered i
//! with i mod N = K; a
//! comparison keeps its units alike. A shard can only be made checked
//! (0 ≤ K < N), so every holder of one may divide by N.

use serde::{Deserialize, Serialize};

/// Shard K of N (0 ≤ K < N). Written `K/N` on the command line and
/// `[K, N]` in a manifest or an optimiser's configuration.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "[usize; 2]", into = "[usize; 2]")]
pub struct Shard {
    k: usize,
    n: usize,
}

impl Shard {
    /// The whole: shard 0 of 1.
    pub const WHOLE: Shard = Shard { k: 0, n: 1 };

    /// Shard `k` of `n`, or what was expected.
    pub fn new(k: usize, n: usize) -> Result<Self, String> {
        if n == 0 || k >= n {
            return Err(format!("K/N with 0 ≤ K < N, got {k}/{n}"));
        }
        Ok(Shard { k, n })
    }

    /// This shard, 0-based.
    pub fn k(&self) -> usize {
        self.k
    }

    /// The number of shards.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Whether item `i` belongs to this shard.
    pub fn holds(&self, i: usize) -> bool {
        i % self.n == self.k
    }

    /// The `j`-th item of this shard: K + N j.
    pub fn item(&self, j: usize) -> usize {
        self.k + self.n * j
    }

    /// How many of `total` items (numbered 0..total) this shard holds.
    pub fn count(&self, total: usize) -> usize {
        total.saturating_sub(self.k).div_ceil(self.n)
    }
}

impl TryFrom<[usize; 2]> for Shard {
    type Error = String;
    fn try_from([k, n]: [usize; 2]) -> Result<Self, String> {
        Shard::new(k, n)
    }
}

impl From<Shard> for [usize; 2] {
    fn from(s: Shard) -> Self {
        [s.k, s.n]
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let msg = || format!("K/N with 0 ≤ K < N, got {s:?}");
        let (k, n) = s.split_once('/').ok_or_else(msg)?;
        let k = k.trim().parse().map_err(|_| msg())?;
        let n = n.trim().parse().map_err(|_| msg())?;
        Shard::new(k, n).map_err(|_| msg())
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

#[cfg(test)]
mod tests {
    use super::Shard;

    #[test]
    fn a_shard_reads_k_of_n_and_refuses_the_rest() {
        assert_eq!("1/3".parse::<Shard>(), Shard::new(1, 3));
        assert_eq!(" 0 / 1 ".parse::<Shard>(), Ok(Shard::WHOLE));
        for bad in ["3/3", "1/0", "1", "a/2", "-1/2", ""] {
            let e = bad.parse::<Shard>().unwrap_err();
            assert!(e.contains("K/N with 0 ≤ K < N"), "{bad}: {e}");
        }
        let s = Shard::new(2, 5).unwrap();
        assert_eq!(s.to_string(), "2/5");
        assert!(s.holds(7) && !s.holds(8));
        assert_eq!((s.k(), s.n(), s.item(3)), (2, 5, 17));
    }

    #[test]
    fn a_bad_shard_cannot_be_built_nor_read() {
        assert!(Shard::new(0, 0).is_err());
        assert!(Shard::new(3, 3).is_err());
        let e = serde_json::from_str::<Shard>("[1, 0]")
            .unwrap_err()
            .to_string();
        assert!(e.contains("K/N with 0 ≤ K < N, got 1/0"), "{e}");
        assert_eq!(
            serde_json::from_str::<Shard>("[1, 4]").unwrap(),
            Shard::new(1, 4).unwrap()
        );
        assert_eq!(
            serde_json::to_string(&Shard::new(1, 4).unwrap()).unwrap(),
            "[1,4]"
        );
    }
}
