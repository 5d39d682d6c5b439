//! The Pareto front of a set of trials (thesis Eq. 2.19): trial a dominates trial b when it
//! is no worse in every objective and strictly better in at least one; the front is the set
//! of trials no other trial dominates. All objectives are minimised.

/// Indices of the non-dominated rows of `objectives` (one row per trial, one column per
/// objective), in their original order. Rows with a non-finite objective are never on the
/// front and dominate nothing. O(n^2 k), fine for the few thousand trials of a tuning run.
pub fn front(objectives: &[Vec<f64>]) -> Vec<usize> {
    let finite = |r: &[f64]| r.iter().all(|v| v.is_finite());
    // Eq. 2.19.
    let dominates = |a: &[f64], b: &[f64]| {
        a.iter().zip(b).all(|(x, y)| x <= y) && a.iter().zip(b).any(|(x, y)| x < y)
    };
    (0..objectives.len())
        .filter(|&i| {
            finite(&objectives[i])
                && !objectives
                    .iter()
                    .any(|o| finite(o) && dominates(o, &objectives[i]))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn front_of_known_points() {
        let p = |a: f64, b: f64| vec![a, b];
        let pts = vec![
            p(1.0, 5.0), // front
            p(2.0, 2.0), // front
            p(3.0, 3.0), // dominated by (2, 2)
            p(5.0, 1.0), // front
            p(2.0, 2.0), // a tie: equal points do not dominate each other
            p(1.0, 6.0), // dominated by (1, 5): equal in one, worse in the other
            p(f64::NAN, 0.0),
        ];
        assert_eq!(front(&pts), vec![0, 1, 3, 4]);
    }

    #[test]
    fn front_agrees_with_a_brute_force_definition() {
        let mut rng = crate::rng::Rng::new(3);
        let pts: Vec<Vec<f64>> = (0..200)
            .map(|_| (0..3).map(|_| rng.uniform()).collect())
            .collect();
        let f = front(&pts);
        for i in 0..pts.len() {
            // On the front iff no point is <= in all and < in one (written out again).
            let dominated = (0..pts.len()).any(|j| {
                let le = (0..3).filter(|&k| pts[j][k] <= pts[i][k]).count() == 3;
                let lt = (0..3).filter(|&k| pts[j][k] < pts[i][k]).count() > 0;
                le && lt
            });
            assert_eq!(f.contains(&i), !dominated, "point {i}");
        }
        assert!(!f.is_empty() && f.len() < pts.len());
    }
}
