//! Selection of an N-point subset of a data set (thesis section 3.2.2 and Table 3.1):
//! uniformly random rows, equidistant rows, the rows nearest to k-means centres
//! ([`crate::cluster`]), which spread the training points over the visited state space, or
//! every row. All selections return sorted, distinct row indices.

use crate::cluster::{check, check_k, kmeans_select, ClusterError, DEFAULT_TOL};
use crate::rng::Rng;

pub use crate::cluster::DEFAULT_MAX_ITER;

/// Why no rows were selected.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SubsampleError {
    #[error(transparent)]
    Rows(#[from] ClusterError),
    #[error("unknown selection {0:?} (expected random, equidistant, kmeans or all)")]
    UnknownMethod(String),
    #[error("selection `all` takes every one of the {n_rows} rows, not {k}")]
    AllIsEvery { k: usize, n_rows: usize },
}

/// How training points are chosen from the rows (thesis 3.2.2): the selection methods of
/// Table 3.1, or every row. The one selection enum of pam: `pam subsample` offers the first
/// three, `pam fit-gp` all four, and the GP model file records it by its name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Selection {
    Random,
    Equidistant,
    Kmeans,
    All,
}

impl Selection {
    pub fn name(self) -> &'static str {
        match self {
            Selection::Random => "random",
            Selection::Equidistant => "equidistant",
            Selection::Kmeans => "kmeans",
            Selection::All => "all",
        }
    }
}

impl std::str::FromStr for Selection {
    type Err = SubsampleError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "random" => Ok(Selection::Random),
            "equidistant" => Ok(Selection::Equidistant),
            "kmeans" | "k-means" => Ok(Selection::Kmeans),
            "all" => Ok(Selection::All),
            _ => Err(SubsampleError::UnknownMethod(s.to_owned())),
        }
    }
}

impl std::fmt::Display for Selection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// `k` sorted distinct row indices of the `n_rows x n_cols` matrix `x` chosen by
/// `selection` (k-means with `max_iter` and scikit-learn's default `tol`, on standardised
/// columns; `All` takes every row and needs `k = n_rows`). `seed` drives the random and
/// k-means methods; equidistant ignores it.
pub fn select(
    selection: Selection,
    x: &[f64],
    n_rows: usize,
    n_cols: usize,
    k: usize,
    seed: u64,
    max_iter: usize,
) -> Result<Vec<usize>, SubsampleError> {
    check(x, n_rows, n_cols, k)?;
    match selection {
        Selection::Random => Ok(random(n_rows, k, seed)?),
        Selection::Equidistant => Ok(equidistant(n_rows, k)?),
        Selection::Kmeans => Ok(kmeans_select(
            x,
            n_rows,
            n_cols,
            k,
            seed,
            max_iter,
            DEFAULT_TOL,
        )?),
        Selection::All if k == n_rows => Ok((0..n_rows).collect()),
        Selection::All => Err(SubsampleError::AllIsEvery { k, n_rows }),
    }
}

/// `k` distinct rows out of `n_rows`, uniformly at random (partial Fisher-Yates), sorted.
pub fn random(n_rows: usize, k: usize, seed: u64) -> Result<Vec<usize>, ClusterError> {
    check_k(n_rows, k)?;
    let mut rng = Rng::new(seed);
    let mut idx: Vec<usize> = (0..n_rows).collect();
    for i in 0..k {
        let j = i + rng.below(n_rows - i);
        idx.swap(i, j);
    }
    idx.truncate(k);
    idx.sort_unstable();
    Ok(idx)
}

/// `k` rows equally spaced over `0..n_rows`: `round(i (n_rows - 1) / (k - 1))`, so the
/// first and last rows are included; the middle row for `k == 1`. Since `k <= n_rows`
/// the spacing is at least one row and the indices are distinct.
pub fn equidistant(n_rows: usize, k: usize) -> Result<Vec<usize>, ClusterError> {
    check_k(n_rows, k)?;
    if k == 1 {
        return Ok(vec![(n_rows - 1) / 2]);
    }
    let (span, steps) = (n_rows - 1, k - 1);
    // Integer round-half-up of i * span / steps: exact for any size.
    Ok((0..k)
        .map(|i| (2 * i * span + steps) / (2 * steps))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equidistant_spacing() {
        assert_eq!(equidistant(10, 4).unwrap(), [0, 3, 6, 9]);
        assert_eq!(equidistant(11, 3).unwrap(), [0, 5, 10]);
        assert_eq!(equidistant(5, 5).unwrap(), [0, 1, 2, 3, 4]);
        assert_eq!(equidistant(7, 1).unwrap(), [3]);
        assert_eq!(equidistant(1, 1).unwrap(), [0]);
        for (n, k) in [(1000, 999), (1000, 7), (37, 36), (2, 2)] {
            let s = equidistant(n, k).unwrap();
            assert_eq!((s.len(), s[0], s[k - 1]), (k, 0, n - 1));
            assert!(s.windows(2).all(|w| w[0] < w[1]));
        }
    }

    #[test]
    fn random_is_seeded_and_distinct() {
        let a = random(1000, 50, 1).unwrap();
        assert_eq!(a, random(1000, 50, 1).unwrap());
        assert_ne!(a, random(1000, 50, 2).unwrap());
        assert!(a.windows(2).all(|w| w[0] < w[1]) && a[49] < 1000);
        assert_eq!(random(5, 5, 3).unwrap(), [0, 1, 2, 3, 4]);
    }

    #[test]
    fn argument_errors() {
        let x = [0.0; 6];
        for m in [
            Selection::Random,
            Selection::Equidistant,
            Selection::Kmeans,
            Selection::All,
        ] {
            let sel = |x: &[f64], n, d, k| select(m, x, n, d, k, 0, 300);
            assert_eq!(
                sel(&x, 3, 2, 0),
                Err(SubsampleError::Rows(ClusterError::ZeroPoints))
            );
            assert_eq!(
                sel(&x, 3, 2, 4),
                Err(SubsampleError::Rows(ClusterError::TooManyPoints {
                    k: 4,
                    n_rows: 3
                }))
            );
            assert_eq!(
                sel(&[], 3, 0, 1),
                Err(SubsampleError::Rows(ClusterError::NoColumns))
            );
            assert!(matches!(
                sel(&x, 4, 2, 1),
                Err(SubsampleError::Rows(ClusterError::Shape { .. }))
            ));
            assert_eq!(sel(&x, 3, 2, 3).unwrap(), [0, 1, 2]);
            assert_eq!(m.to_string().parse::<Selection>(), Ok(m));
        }
        assert_eq!(
            select(Selection::All, &x, 3, 2, 2, 0, 300),
            Err(SubsampleError::AllIsEvery { k: 2, n_rows: 3 })
        );
        assert!("median".parse::<Selection>().is_err());
        let mut y = x;
        y[3] = f64::NAN;
        assert_eq!(
            select(Selection::Kmeans, &y, 3, 2, 2, 0, 300),
            Err(SubsampleError::Rows(ClusterError::NonFinite {
                row: 1,
                col: 1
            }))
        );
    }
}
