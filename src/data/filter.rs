//! Zero-phase low-pass filtering and numerical derivatives of sampled signals (thesis
//! section 3.2.1: the measured angles and pressures are smoothed with a 10th-order
//! Butterworth filter run forwards and backwards, and velocities and accelerations are
//! obtained from the smoothed signals by central differences).
//!
//! Numerics on `&[f64]`, and `filter_table`, which runs them over a table's columns segment
//! by segment (never across a gap or an episode change). The filter is kept
//! in second-order sections (SOS) throughout because a 10th-order filter with a low cutoff
//! is numerically hopeless as a single transfer-function polynomial. `filtfilt` reproduces
//! `scipy.signal.sosfiltfilt` with its default edge handling, so results can be checked
//! against the Python tooling the thesis used.

use thiserror::Error;

/// One second-order section `[b0, b1, b2, a0, a1, a2]`, the layout of scipy's `sos` arrays.
pub type Sos = [f64; 6];

/// Highest supported filter order; far beyond anything sensible for trajectory data.
pub const MAX_ORDER: usize = 20;

#[derive(Debug, Error, PartialEq)]
pub enum FilterError {
    #[error("filter order must be between 1 and {MAX_ORDER}, got {0}")]
    Order(usize),
    #[error(
        "cutoff must be in (0, {nyquist}) Hz (below Nyquist for fs = {fs} Hz), got {cutoff} Hz"
    )]
    Cutoff { cutoff: f64, fs: f64, nyquist: f64 },
    #[error("sampling rate must be positive and finite, got {0} Hz")]
    SampleRate(f64),
    #[error("filter has no sections")]
    NoSections,
    #[error("filter section {0} has a0 = 0")]
    ZeroA0(usize),
    #[error(
        "signal of {len} samples is too short for a order-{order} filter: need more than {padlen}"
    )]
    TooShort {
        len: usize,
        order: usize,
        padlen: usize,
    },
    #[error("derivative needs at least 2 samples, got {0}")]
    TooFewSamples(usize),
    #[error("signal has {x} samples but time has {t}")]
    LengthMismatch { x: usize, t: usize },
    #[error("time must be strictly increasing (t[{0}] <= t[{prev}])", prev = .0 - 1)]
    TimeNotIncreasing(usize),
    #[error("no f64 column `{0}`")]
    NoColumn(String),
    #[error("column `{column}`: {source}")]
    InColumn {
        column: String,
        source: Box<FilterError>,
    },
    #[error("no segment of the table is longer than the filter's edge padding ({padlen} rows, order {order}); the longest has {longest} rows")]
    AllTooShort {
        longest: usize,
        order: usize,
        padlen: usize,
    },
}

/// What `filter_table` does to each of its columns.
#[derive(Debug, Clone, Copy)]
pub struct TableFilter<'a> {
    /// The low-pass (None: the columns stay raw, e.g. for derivatives alone).
    pub sos: Option<&'a [Sos]>,
    /// Keep the raw column and write the filtered one as `<column><suffix>`.
    pub suffix: Option<&'a str>,
    /// Add `d<output column>`, the central difference over `t`.
    pub derivatives: bool,
}

/// What `filter_table` met.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Filtered {
    /// Segments of the table (`Table::segments`), each filtered on its own.
    pub segments: usize,
    /// Segments too short for the filter's edge padding: left raw.
    pub left_raw: usize,
    /// Segments of one row, whose derivative is NaN.
    pub single_rows: usize,
}

/// Filters `columns` of a table segment by segment (`Table::segments`: a gap in `t` or a
/// change of `episode` ends one), so that no filter or difference runs across a gap or from
/// one episode into the next; then names the outputs (`<column><suffix>` beside the raw
/// one, or in its place) and, with `derivatives`, adds `d<output>`. A segment not longer
/// than the filter's edge padding keeps its raw values (counted in the result); an error if
/// every segment is that short.
pub fn filter_table(
    table: &mut crate::data::Table,
    columns: &[String],
    f: &TableFilter,
) -> Result<Filtered, FilterError> {
    let segments = table.segments();
    let t = table
        .f64("t")
        .ok_or_else(|| FilterError::NoColumn("t".into()))?
        .to_vec();
    let mut done = Filtered {
        segments: segments.len(),
        left_raw: 0,
        single_rows: segments.iter().filter(|s| s.len() == 1).count(),
    };
    if let Some(sos) = f.sos {
        let (order, padlen) = order_and_padlen(&normalised(sos)?);
        done.left_raw = segments.iter().filter(|s| s.len() <= padlen).count();
        if done.left_raw == segments.len() {
            return Err(FilterError::AllTooShort {
                longest: segments.iter().map(|s| s.len()).max().unwrap_or(0),
                order,
                padlen,
            });
        }
    }
    let in_column = |c: &str| {
        let c = c.to_string();
        move |e: FilterError| FilterError::InColumn {
            column: c,
            source: Box::new(e),
        }
    };
    for c in columns {
        let x = table
            .f64(c)
            .ok_or_else(|| FilterError::NoColumn(c.clone()))?;
        let mut y = x.to_vec();
        let mut d = vec![f64::NAN; x.len()];
        for s in &segments {
            if let Some(sos) = f.sos {
                match filtfilt(sos, &x[s.clone()]) {
                    Ok(v) => y[s.clone()].copy_from_slice(&v),
                    Err(FilterError::TooShort { .. }) => {}
                    Err(e) => return Err(in_column(c)(e)),
                }
            }
            if f.derivatives && s.len() >= 2 {
                let v = central_difference(&y[s.clone()], &t[s.clone()]).map_err(in_column(c))?;
                d[s.clone()].copy_from_slice(&v);
            }
        }
        let out = match f.suffix {
            Some(sfx) => format!("{c}{sfx}"),
            None => c.clone(),
        };
        if f.derivatives {
            table.set_f64(&format!("d{out}"), d);
        }
        table.set_f64(&out, y);
    }
    Ok(done)
}

/// Digital Butterworth low-pass of `order` with -3 dB point at `cutoff_hz`, for sampling
/// rate `fs_hz`, as second-order sections.
///
/// Analog prototype poles on the unit circle, scaled to the pre-warped cutoff
/// `2 fs tan(pi fc / fs)` so the bilinear transform puts the -3 dB point exactly at
/// `cutoff_hz`; all zeros land at z = -1. Conjugate pole pairs make biquads, ordered with the
/// poles closest to the unit circle last (as scipy does, which keeps intermediate signals
/// small); an odd order adds one first-order section first, stored as a biquad with
/// `b2 = a2 = 0`. Each section is normalised to unit DC gain, so the cascade has DC gain 1.
pub fn butter_lowpass_sos(
    order: usize,
    cutoff_hz: f64,
    fs_hz: f64,
) -> Result<Vec<Sos>, FilterError> {
    if order == 0 || order > MAX_ORDER {
        return Err(FilterError::Order(order));
    }
    if !(fs_hz.is_finite() && fs_hz > 0.0) {
        return Err(FilterError::SampleRate(fs_hz));
    }
    let nyquist = fs_hz / 2.0;
    if !(cutoff_hz > 0.0 && cutoff_hz < nyquist) {
        return Err(FilterError::Cutoff {
            cutoff: cutoff_hz,
            fs: fs_hz,
            nyquist,
        });
    }
    // Pre-warped analog cutoff relative to 2 fs: with s = 2 fs K e^{i theta}, the bilinear
    // map z = (2 fs + s) / (2 fs - s) depends on K alone.
    let k = (std::f64::consts::PI * cutoff_hz / fs_hz).tan();
    let mut sos = Vec::with_capacity(order.div_ceil(2));
    if order % 2 == 1 {
        // Real pole s = -2 fs K maps to z = (1 - K) / (1 + K).
        let a1 = -(1.0 - k) / (1.0 + k);
        let g = (1.0 + a1) / 2.0;
        sos.push([g, g, 0.0, 1.0, a1, 0.0]);
    }
    // Upper-half-plane prototype poles have angles theta_m = pi/2 + pi (2m + 1) / (2N),
    // m = 0..N/2; m = 0 is nearest the imaginary axis (and, after mapping, the unit circle),
    // so walk m downwards to put it last.
    for m in (0..order / 2).rev() {
        let theta = std::f64::consts::FRAC_PI_2
            + std::f64::consts::PI * (2 * m + 1) as f64 / (2 * order) as f64;
        let c = theta.cos(); // negative: left half-plane
        let d = 1.0 - 2.0 * k * c + k * k; // |1 - s/2fs|^2
        let a1 = -2.0 * (1.0 - k * k) / d; // -2 Re z
        let a2 = (1.0 + 2.0 * k * c + k * k) / d; // |z|^2
        let g = (1.0 + a1 + a2) / 4.0; // zeros (1 + z^-1)^2 have DC gain 4
        sos.push([g, 2.0 * g, g, 1.0, a1, a2]);
    }
    Ok(sos)
}

/// Sections with `a0 = 1`, which the direct-form recursion below assumes.
fn normalised(sos: &[Sos]) -> Result<Vec<Sos>, FilterError> {
    if sos.is_empty() {
        return Err(FilterError::NoSections);
    }
    sos.iter()
        .enumerate()
        .map(|(i, s)| {
            if s[3] == 0.0 {
                return Err(FilterError::ZeroA0(i));
            }
            let a0 = s[3];
            Ok([s[0] / a0, s[1] / a0, s[2] / a0, 1.0, s[4] / a0, s[5] / a0])
        })
        .collect()
}

/// Effective order and scipy's default pad length for these sections.
fn order_and_padlen(sos: &[Sos]) -> (usize, usize) {
    let zero_b2 = sos.iter().filter(|s| s[2] == 0.0).count();
    let zero_a2 = sos.iter().filter(|s| s[5] == 0.0).count();
    let order = 2 * sos.len() - zero_b2.min(zero_a2);
    (order, 3 * (order + 1))
}

/// Steady-state internal state of each section for a unit step input (scipy's
/// `sosfilt_zi`): section `i` sees a constant equal to the DC gain of sections `0..i`.
fn sos_zi(sos: &[Sos]) -> Vec<[f64; 2]> {
    let mut scale = 1.0;
    sos.iter()
        .map(|s| {
            let gain = (s[0] + s[1] + s[2]) / (1.0 + s[4] + s[5]);
            // Transposed direct form II in steady state: y = gain, y = b0 + z1, z2 = b2 - a2 y.
            let zi = [scale * (gain - s[0]), scale * (s[2] - s[5] * gain)];
            scale *= gain;
            zi
        })
        .collect()
}

/// Runs `x` in place through the cascade (transposed direct form II, as scipy's `sosfilt`),
/// each section starting from `zi[i] * x0`.
fn sosfilt_in_place(sos: &[Sos], zi: &[[f64; 2]], x0: f64, x: &mut [f64]) {
    for (s, z) in sos.iter().zip(zi) {
        let (mut z1, mut z2) = (z[0] * x0, z[1] * x0);
        for v in x.iter_mut() {
            let u = *v;
            let y = s[0] * u + z1;
            z1 = s[1] * u - s[4] * y + z2;
            z2 = s[2] * u - s[5] * y;
            *v = y;
        }
    }
}

/// Zero-phase filtering: `x` filtered forwards, then backwards, so the phase shifts cancel
/// and the magnitude response is squared. Matches `scipy.signal.sosfiltfilt(sos, x)` with
/// its defaults:
///
/// - Edges: `x` is extended at both ends by `padlen = 3 * (2 * n_sections + 1 - m)` samples
///   (`m` = number of sections with `b2 = 0` or with `a2 = 0`, whichever is fewer; i.e. three
///   times the filter order plus one) by odd reflection about the end samples,
///   `2 x[0] - x[j]` on the left and `2 x[n-1] - x[n-1-j]` on the right, which continues the
///   local trend instead of jumping to zero.
/// - Initial state: each pass starts from the steady state for a constant input
///   (`sosfilt_zi`) scaled by the first sample of that pass, so a constant signal passes
///   through without any start-up transient.
/// - The padding is cut off again, so the output has the length of `x`.
///
/// Errors if the signal is not longer than `padlen` (the reflection would run out of
/// samples), if `sos` is empty, or if a section has `a0 = 0`.
pub fn filtfilt(sos: &[Sos], x: &[f64]) -> Result<Vec<f64>, FilterError> {
    let sos = normalised(sos)?;
    let (order, padlen) = order_and_padlen(&sos);
    let n = x.len();
    if n <= padlen {
        return Err(FilterError::TooShort {
            len: n,
            order,
            padlen,
        });
    }
    let mut ext = Vec::with_capacity(n + 2 * padlen);
    ext.extend((1..=padlen).rev().map(|j| 2.0 * x[0] - x[j]));
    ext.extend_from_slice(x);
    ext.extend((1..=padlen).map(|j| 2.0 * x[n - 1] - x[n - 1 - j]));

    let zi = sos_zi(&sos);
    let first = ext[0];
    sosfilt_in_place(&sos, &zi, first, &mut ext);
    ext.reverse();
    let first = ext[0];
    sosfilt_in_place(&sos, &zi, first, &mut ext);
    ext.reverse();
    ext.truncate(padlen + n);
    ext.drain(..padlen);
    Ok(ext)
}

/// Derivative dx/dt at every sample of `x` sampled at times `t` (any strictly increasing
/// spacing): central differences `(x[i+1] - x[i-1]) / (t[i+1] - t[i-1])` inside, one-sided
/// first-order differences at the two ends. Exact for a linear signal everywhere and, on
/// uniform sampling, for a quadratic at the interior samples.
pub fn central_difference(x: &[f64], t: &[f64]) -> Result<Vec<f64>, FilterError> {
    let n = x.len();
    if n != t.len() {
        return Err(FilterError::LengthMismatch { x: n, t: t.len() });
    }
    if n < 2 {
        return Err(FilterError::TooFewSamples(n));
    }
    if let Some(i) = (1..n).find(|&i| t[i] <= t[i - 1] || t[i].is_nan()) {
        return Err(FilterError::TimeNotIncreasing(i));
    }
    let mut d = Vec::with_capacity(n);
    d.push((x[1] - x[0]) / (t[1] - t[0]));
    d.extend((1..n - 1).map(|i| (x[i + 1] - x[i - 1]) / (t[i + 1] - t[i - 1])));
    d.push((x[n - 1] - x[n - 2]) / (t[n - 1] - t[n - 2]));
    Ok(d)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Across a gap in `t`, each stretch is filtered as if alone; a stretch too short for the
    /// padding keeps its raw values, a single row gets no derivative; all too short is an
    /// error.
    #[test]
    fn a_table_is_filtered_per_segment() {
        let sos = butter_lowpass_sos(2, 5.0, 100.0).unwrap();
        let n1 = 80;
        let t: Vec<f64> = (0..n1)
            .map(|i| i as f64 * 0.01)
            .chain((0..5).map(|i| 10.0 + i as f64 * 0.01))
            .chain([20.0])
            .collect();
        let x: Vec<f64> = t
            .iter()
            .map(|&t| (7.0 * t).sin() + 0.1 * (90.0 * t).cos())
            .collect();
        let mut table = crate::data::Table::new();
        table.set_f64("t", t.clone());
        table.set_f64("x", x.clone());
        let f = TableFilter {
            sos: Some(&sos),
            suffix: Some("_f"),
            derivatives: true,
        };
        let done = filter_table(&mut table, &["x".to_string()], &f).unwrap();
        assert_eq!(
            done,
            Filtered {
                segments: 3,
                left_raw: 2,
                single_rows: 1
            }
        );
        let alone = filtfilt(&sos, &x[..n1]).unwrap();
        assert_eq!(&table.f64("x_f").unwrap()[..n1], alone.as_slice());
        assert_eq!(&table.f64("x_f").unwrap()[n1..], &x[n1..]);
        assert_eq!(table.f64("x").unwrap(), x.as_slice());
        let d = table.f64("dx_f").unwrap();
        assert_eq!(
            &d[..n1],
            central_difference(&alone, &t[..n1]).unwrap().as_slice()
        );
        assert_eq!(d[n1 + 1], (x[n1 + 2] - x[n1]) / (t[n1 + 2] - t[n1]));
        assert!(d[n1 + 5].is_nan());
        let mut short = crate::data::Table::new();
        short.set_f64("t", t[n1..].to_vec());
        short.set_f64("x", x[n1..].to_vec());
        assert!(matches!(
            filter_table(&mut short, &["x".to_string()], &f),
            Err(FilterError::AllTooShort { longest: 5, .. })
        ));
    }

    /// |H(e^{i w})| of the cascade at `f_hz`, by direct complex evaluation of each section.
    fn magnitude(sos: &[Sos], f_hz: f64, fs_hz: f64) -> f64 {
        let w = std::f64::consts::TAU * f_hz / fs_hz;
        // z^-1 = e^{-iw}, z^-2 = e^{-2iw}
        let (c1, s1) = (w.cos(), -w.sin());
        let (c2, s2) = ((2.0 * w).cos(), -(2.0 * w).sin());
        sos.iter()
            .map(|s| {
                let num = (s[0] + s[1] * c1 + s[2] * c2).hypot(s[1] * s1 + s[2] * s2);
                let den = (s[3] + s[4] * c1 + s[5] * c2).hypot(s[4] * s1 + s[5] * s2);
                num / den
            })
            .product()
    }

    fn assert_rel(a: f64, b: f64, tol: f64, what: &str) {
        assert!(
            (a - b).abs() <= tol * b.abs().max(1e-300),
            "{what}: {a} vs {b}"
        );
    }

    // Oracle: scipy 1.17.1, `butter(4, 5, fs=100, output='sos')`.
    const SCIPY_4_5: [Sos; 2] = [
        [
            4.1659920440659937e-4,
            8.331984088131987e-4,
            4.1659920440659937e-4,
            1.0,
            -1.4796742169311934,
            0.5558215432824889,
        ],
        [1.0, 2.0, 1.0, 1.0, -1.7009643319435257, 0.7884997398152979],
    ];
    // Oracle: scipy 1.17.1, `butter(10, 2, fs=100, output='sos')`.
    const SCIPY_10_2: [Sos; 5] = [
        [
            6.500311654198311e-13,
            1.3000623308396622e-12,
            6.500311654198311e-13,
            1.0,
            -1.7656582602813593,
            0.7796916605932701,
        ],
        [1.0, 2.0, 1.0, 1.0, -1.7849042719296868, 0.799090638980374],
        [1.0, 2.0, 1.0, 1.0, -1.822694925196308, 0.8371816512560226],
        [1.0, 2.0, 1.0, 1.0, -1.8774048820916645, 0.8923264412917613],
        [1.0, 2.0, 1.0, 1.0, -1.9460738280516945, 0.9615411660297869],
    ];

    #[test]
    fn frequency_response_matches_scipy() {
        for (order, fc, oracle) in [(4, 5.0, &SCIPY_4_5[..]), (10, 2.0, &SCIPY_10_2[..])] {
            let sos = butter_lowpass_sos(order, fc, 100.0).unwrap();
            assert_eq!(sos.len(), oracle.len());
            for f in [0.0, 0.5, 1.0, fc, 1.5 * fc, 10.0, 25.0, 40.0, 49.0] {
                let (ours, theirs) = (magnitude(&sos, f, 100.0), magnitude(oracle, f, 100.0));
                assert_rel(ours, theirs, 1e-9, &format!("order {order} |H({f} Hz)|"));
            }
            // Pole radii agree too (pairing-independent: a2 is |pole|^2 of each biquad).
            let radii = |s: &[Sos]| {
                let mut r: Vec<f64> = s.iter().map(|s| s[5]).collect();
                r.sort_by(f64::total_cmp);
                r
            };
            for (a, b) in radii(&sos).iter().zip(radii(oracle)) {
                assert_rel(*a, b, 1e-12, "pole radius");
            }
            assert!((magnitude(&sos, 0.0, 100.0) - 1.0).abs() < 1e-14);
            let minus_3db = std::f64::consts::FRAC_1_SQRT_2;
            assert!((magnitude(&sos, fc, 100.0) - minus_3db).abs() < 1e-12);
        }
    }

    #[test]
    fn odd_order_has_one_first_order_section() {
        let sos = butter_lowpass_sos(5, 3.0, 50.0).unwrap();
        assert_eq!(sos.len(), 3);
        assert_eq!((sos[0][2], sos[0][5]), (0.0, 0.0));
        assert_eq!(order_and_padlen(&sos), (5, 18));
        assert!((magnitude(&sos, 3.0, 50.0) - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-12);
        // Magnitude of an order-N Butterworth: 1 / sqrt(1 + (tan(pi f/fs)/tan(pi fc/fs))^2N).
        let k = |f: f64| (std::f64::consts::PI * f / 50.0).tan();
        for f in [1.0, 5.0, 10.0, 20.0] {
            let exact = 1.0 / (1.0 + (k(f) / k(3.0)).powi(10)).sqrt();
            assert_rel(magnitude(&sos, f, 50.0), exact, 1e-12, "order 5 magnitude");
        }
    }

    #[test]
    fn design_errors() {
        assert_eq!(
            butter_lowpass_sos(0, 1.0, 100.0),
            Err(FilterError::Order(0))
        );
        assert_eq!(
            butter_lowpass_sos(21, 1.0, 100.0),
            Err(FilterError::Order(21))
        );
        assert!(butter_lowpass_sos(20, 1.0, 100.0).is_ok());
        for fc in [0.0, -1.0, 50.0, 60.0, f64::NAN] {
            assert!(matches!(
                butter_lowpass_sos(2, fc, 100.0),
                Err(FilterError::Cutoff { .. })
            ));
        }
        assert!(matches!(
            butter_lowpass_sos(2, 1.0, 0.0),
            Err(FilterError::SampleRate(_))
        ));
        let msg = butter_lowpass_sos(2, 50.0, 100.0).unwrap_err().to_string();
        assert!(!msg.contains('\n') && msg.contains("Nyquist"), "{msg}");
    }

    fn test_signal() -> Vec<f64> {
        (0..300)
            .map(|i| {
                let i = i as f64;
                (0.05 * i).sin() + 0.3 * (1.3 * i).sin() + 0.01 * i
            })
            .collect()
    }

    #[test]
    fn filtfilt_matches_scipy_sosfiltfilt() {
        // Oracle: scipy 1.17.1, `sosfiltfilt(butter(order, 5, fs=100, output='sos'), x)` with
        // x = test_signal(): samples at IDX, plus sum(y) and sum(i * y) over all 300 samples.
        const IDX: [usize; 11] = [0, 1, 2, 17, 50, 100, 150, 200, 250, 298, 299];
        let cases: [(usize, [f64; 11], f64, f64); 3] = [
            (
                2,
                [
                    -0.017140313663033743,
                    0.04344587915072146,
                    0.1044462898915099,
                    0.9213550204738254,
                    1.0985672843317462,
                    0.04114632997743396,
                    2.437541414753292,
                    1.4567021398766975,
                    2.433161948778933,
                    3.5218669534711053,
                    3.4509416245261386,
                ],
                482.58105619193003,
                94068.0653281846,
            ),
            (
                3,
                [
                    0.0003461877739190074,
                    0.0624335208183719,
                    0.12360939154833599,
                    0.9206058347771111,
                    1.098486722449174,
                    0.04106775536643759,
                    2.437990836421035,
                    1.456004087681839,
                    2.4335973951509953,
                    3.5148918428590012,
                    3.4460203530624796,
                ],
                482.75819993483964,
                94082.11707868509,
            ),
            (
                10,
                [
                    -0.004763028405045721,
                    0.056932365972702084,
                    0.11862320171393252,
                    0.9186079389461982,
                    1.0989347274382828,
                    0.041029605652117426,
                    2.438017907725834,
                    1.455757568504571,
                    2.4368213190487737,
                    3.5163042790559254,
                    3.4532737773979503,
                ],
                482.7472655645763,
                94084.2043848239,
            ),
        ];
        let x = test_signal();
        for (order, samples, sum, weighted) in cases {
            let y = filtfilt(&butter_lowpass_sos(order, 5.0, 100.0).unwrap(), &x).unwrap();
            assert_eq!(y.len(), x.len());
            for (&i, &want) in IDX.iter().zip(&samples) {
                assert!(
                    (y[i] - want).abs() < 1e-12,
                    "order {order} y[{i}] = {} vs {want}",
                    y[i]
                );
            }
            let s: f64 = y.iter().sum();
            let w: f64 = y.iter().enumerate().map(|(i, v)| i as f64 * v).sum();
            assert!(
                (s - sum).abs() < 1e-10 && (w - weighted).abs() < 1e-8,
                "order {order}"
            );
        }
        // scipy's own coefficients (gain all in the first section) give the same result.
        let ours = filtfilt(&butter_lowpass_sos(4, 5.0, 100.0).unwrap(), &x).unwrap();
        let theirs = filtfilt(&SCIPY_4_5, &x).unwrap();
        assert!(ours.iter().zip(&theirs).all(|(a, b)| (a - b).abs() < 1e-12));
    }

    #[test]
    fn zero_phase_and_constant() {
        let fs = 100.0;
        let sos = butter_lowpass_sos(10, 5.0, fs).unwrap();
        let t: Vec<f64> = (0..2000).map(|i| i as f64 / fs).collect();
        let x: Vec<f64> = t
            .iter()
            .map(|t| (std::f64::consts::TAU * 0.5 * t).sin())
            .collect();
        let y = filtfilt(&sos, &x).unwrap();
        // Away from the edges: amplitude ~1 and no lag (a lag of one sample at 0.5 Hz and
        // 100 Hz would be an error of ~0.03).
        for i in 200..1800 {
            assert!((y[i] - x[i]).abs() < 1e-6, "i {i}: {} vs {}", y[i], x[i]);
        }
        let c = filtfilt(&sos, &[3.25; 100]).unwrap();
        assert!(c.iter().all(|v| (v - 3.25).abs() < 1e-12));
    }

    #[test]
    fn filtfilt_length_and_section_errors() {
        let sos = butter_lowpass_sos(10, 2.0, 100.0).unwrap();
        assert_eq!(
            filtfilt(&sos, &[0.0; 33]),
            Err(FilterError::TooShort {
                len: 33,
                order: 10,
                padlen: 33
            })
        );
        assert_eq!(
            filtfilt(&sos, &[0.0; 33]).unwrap_err().to_string(),
            "signal of 33 samples is too short for a order-10 filter: need more than 33"
        );
        assert!(filtfilt(&sos, &[0.0; 34]).is_ok());
        assert_eq!(filtfilt(&[], &[0.0; 34]), Err(FilterError::NoSections));
        assert_eq!(
            filtfilt(&[[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]], &[0.0; 34]),
            Err(FilterError::ZeroA0(0))
        );
        // An unnormalised a0 is divided out.
        let scaled: Vec<Sos> = sos.iter().map(|s| s.map(|v| 2.0 * v)).collect();
        let x = test_signal();
        assert_eq!(filtfilt(&scaled, &x).unwrap(), filtfilt(&sos, &x).unwrap());
    }

    #[test]
    fn central_difference_exact_cases() {
        // Non-uniform times: linear is exact everywhere.
        let t = [0.0, 0.1, 0.25, 0.3, 0.7, 1.0];
        let lin: Vec<f64> = t.iter().map(|t| 2.0 - 3.0 * t).collect();
        for d in central_difference(&lin, &t).unwrap() {
            assert!((d + 3.0).abs() < 1e-12);
        }
        // Uniform times: a quadratic is exact inside, the ends are first order.
        let h = 0.01;
        let t: Vec<f64> = (0..50).map(|i| 1.0 + i as f64 * h).collect();
        let q: Vec<f64> = t.iter().map(|t| 0.5 * t * t - t).collect();
        let d = central_difference(&q, &t).unwrap();
        for i in 1..49 {
            assert!((d[i] - (t[i] - 1.0)).abs() < 1e-10, "i {i}");
        }
        assert!((d[0] - (t[0] - 1.0 + h / 2.0)).abs() < 1e-10);
        assert!((d[49] - (t[49] - 1.0 - h / 2.0)).abs() < 1e-10);
        assert_eq!(
            central_difference(&[1.0, 3.0], &[0.0, 2.0]).unwrap(),
            vec![1.0, 1.0]
        );
    }

    #[test]
    fn central_difference_errors() {
        assert_eq!(
            central_difference(&[1.0], &[0.0]),
            Err(FilterError::TooFewSamples(1))
        );
        assert_eq!(
            central_difference(&[1.0, 2.0], &[0.0]),
            Err(FilterError::LengthMismatch { x: 2, t: 1 })
        );
        assert_eq!(
            central_difference(&[1.0, 2.0, 3.0], &[0.0, 1.0, 1.0]),
            Err(FilterError::TimeNotIncreasing(2))
        );
    }
}
