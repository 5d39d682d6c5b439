//! The bounds file of `pam tune-bo --bounds`: TOML, one `NAME = [lower, upper]` per parameter
//! of Eq. 2.20 to change (kp, kd, ki, kpos, kvel, kacc, p0); the others keep
//! [`DEFAULT_BOUNDS`].

use super::{DEFAULT_BOUNDS, PARAMS};

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum BoundsError {
    #[error("{0}")]
    Toml(String),
    #[error("unknown parameter `{0}` (known: {known})", known = PARAMS.join(", "))]
    Unknown(String),
    #[error("`{0}` must be [lower, upper], two numbers")]
    NotAPair(String),
    #[error("`{name}`: the lower bound {lo} is not below the upper bound {hi}")]
    Empty { name: String, lo: f64, hi: f64 },
    #[error("`p0` must stay within [0, 1]")]
    P0,
}

/// The bounds a file's text sets, over the defaults.
pub fn parse(text: &str) -> Result<[(f64, f64); 7], BoundsError> {
    let table: toml::Table =
        toml::from_str(text).map_err(|e| BoundsError::Toml(e.message().to_string()))?;
    let mut b = DEFAULT_BOUNDS;
    for (k, v) in &table {
        let i = PARAMS
            .iter()
            .position(|p| p == k)
            .ok_or_else(|| BoundsError::Unknown(k.clone()))?;
        let pair: Vec<f64> = v
            .as_array()
            .filter(|a| a.len() == 2)
            .map(|a| {
                a.iter()
                    .filter_map(|e| e.as_float().or_else(|| e.as_integer().map(|i| i as f64)))
                    .collect()
            })
            .filter(|p: &Vec<f64>| p.len() == 2 && p.iter().all(|x| x.is_finite()))
            .ok_or_else(|| BoundsError::NotAPair(k.clone()))?;
        if pair[0] >= pair[1] {
            return Err(BoundsError::Empty {
                name: k.clone(),
                lo: pair[0],
                hi: pair[1],
            });
        }
        if k == "p0" && !(pair[0] >= 0.0 && pair[1] <= 1.0) {
            return Err(BoundsError::P0);
        }
        b[i] = (pair[0], pair[1]);
    }
    Ok(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn named_bounds_replace_the_defaults_and_bad_ones_are_refused() {
        let b = parse("kp = [0.5, 3]\np0 = [0.1, 0.9]\n").unwrap();
        assert_eq!(b[0], (0.5, 3.0));
        assert_eq!(b[6], (0.1, 0.9));
        assert_eq!(b[1..6], DEFAULT_BOUNDS[1..6]);
        assert_eq!(parse("kq = [0, 1]"), Err(BoundsError::Unknown("kq".into())));
        assert_eq!(parse("kp = [1]"), Err(BoundsError::NotAPair("kp".into())));
        assert!(matches!(
            parse("kp = [2, 1]"),
            Err(BoundsError::Empty { .. })
        ));
        assert_eq!(parse("p0 = [0, 1.5]"), Err(BoundsError::P0));
        assert!(matches!(parse("kp = "), Err(BoundsError::Toml(_))));
    }
}
