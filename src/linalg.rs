//! Small dense solves (a few to a few dozen unknowns: Levenberg-Marquardt steps, least
//! squares normal equations), through faer. Matrices are row-major slices; a solve that
//! fails or gives non-finite values returns `None`.

use faer::linalg::solvers::Solve;
use faer::{Mat, Side};

fn to_mat(a: &[f64], n: usize) -> Mat<f64> {
    Mat::from_fn(n, n, |i, j| a[i * n + j])
}

fn finite(x: Mat<f64>) -> Option<Vec<f64>> {
    let v: Vec<f64> = (0..x.nrows()).map(|i| x[(i, 0)]).collect();
    v.iter().all(|x| x.is_finite()).then_some(v)
}

/// `a x = b` for a symmetric positive definite `a` (Cholesky); `None` if it is not.
pub fn solve_spd(a: &[f64], b: &[f64], n: usize) -> Option<Vec<f64>> {
    let llt = to_mat(a, n).llt(Side::Lower).ok()?;
    finite(llt.solve(Mat::from_fn(n, 1, |i, _| b[i])))
}

/// `a^-1` (row-major) of a symmetric positive definite `a`; `None` if it is not.
pub fn spd_inverse(a: &[f64], n: usize) -> Option<Vec<f64>> {
    let llt = to_mat(a, n).llt(Side::Lower).ok()?;
    let x = llt.solve(Mat::<f64>::identity(n, n));
    let v: Vec<f64> = (0..n * n).map(|k| x[(k / n, k % n)]).collect();
    v.iter().all(|x| x.is_finite()).then_some(v)
}

/// The lower Cholesky factor `L` (row-major, zeros above the diagonal, `a = L L^T`) of a
/// symmetric positive definite `a`; `None` if it is not.
pub fn cholesky(a: &[f64], n: usize) -> Option<Vec<f64>> {
    let llt = to_mat(a, n).llt(Side::Lower).ok()?;
    let l = llt.L();
    let v: Vec<f64> = (0..n * n)
        .map(|k| {
            let (i, j) = (k / n, k % n);
            if j <= i {
                l[(i, j)]
            } else {
                0.0
            }
        })
        .collect();
    v.iter().all(|x| x.is_finite()).then_some(v)
}

/// `a x = b` for a general square `a` (LU with partial pivoting); `None` if singular.
pub fn solve(a: &[f64], b: &[f64], n: usize) -> Option<Vec<f64>> {
    let lu = to_mat(a, n).partial_piv_lu();
    finite(lu.solve(Mat::from_fn(n, 1, |i, _| b[i])))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_match_a_known_solution_and_refuse_what_they_must() {
        let a = [4.0, 2.0, 0.6, 2.0, 5.0, 1.0, 0.6, 1.0, 3.0];
        let x = [1.0, -2.0, 0.5];
        let b: Vec<f64> = (0..3)
            .map(|i| (0..3).map(|k| a[i * 3 + k] * x[k]).sum())
            .collect();
        for got in [solve_spd(&a, &b, 3).unwrap(), solve(&a, &b, 3).unwrap()] {
            for k in 0..3 {
                assert!((got[k] - x[k]).abs() < 1e-12);
            }
        }
        // Indefinite: no Cholesky, but LU solves it.
        let ind = [1.0, 2.0, 2.0, 1.0];
        assert!(solve_spd(&ind, &[1.0, 1.0], 2).is_none());
        let y = solve(&ind, &[3.0, 3.0], 2).unwrap();
        assert!((y[0] - 1.0).abs() < 1e-12 && (y[1] - 1.0).abs() < 1e-12);
        let l = cholesky(&a, 3).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                let llt: f64 = (0..3).map(|k| l[i * 3 + k] * l[j * 3 + k]).sum();
                assert!((llt - a[i * 3 + j]).abs() < 1e-12 && (j <= i || l[i * 3 + j] == 0.0));
            }
        }
        assert!(cholesky(&ind, 2).is_none());
        let inv = spd_inverse(&a, 3).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                let e: f64 = (0..3).map(|k| a[i * 3 + k] * inv[k * 3 + j]).sum();
                assert!((e - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
        assert!(spd_inverse(&ind, 2).is_none());
        // Singular.
        assert!(solve(&[1.0, 2.0, 2.0, 4.0], &[1.0, 1.0], 2).is_none());
    }
}
