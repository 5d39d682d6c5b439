//! The flight model fitted to recorded flights. For each flight, its start (position and
//! velocity at its third sample, after the launcher) and its drag `k`, and with `lift` its
//! spin `c` (the Magnus term of [`Flight`]), by Levenberg-Marquardt on the recorded
//! *positions* from there to just before its first bounce: the recorded velocities are a
//! lagging estimate and are not used (the start's velocity begins at the positions'
//! central difference). Across flights the drag is the random-effects mean of the flights'
//! fits (DerSimonian-Laird, `stats::random_effects_mean`): their drags differ by more than
//! their errors (their spins differ), so each counts nearly alike, except a flight seen over
//! a short stretch only, whose drag is poorly determined.

use super::ball::{BallState, Flight, GRAVITY, SPHERE_DRAG_COEFFICIENT};
use super::flights::{RecordedFlight, FLIGHT_PERIOD};

/// The first sample fitted: the launcher's exit is not free flight.
const FIRST: usize = 2;
/// Runge-Kutta substeps per recorded sample.
const SUBSTEPS: usize = 10;

/// One flight's fit.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightFit {
    /// The fitted state at the first fitted sample.
    pub start: BallState,
    /// The fitted drag k (1/m) and its standard error within the flight.
    pub drag: f64,
    pub drag_se: f64,
    /// The fitted spin c (1/m), zero without lift.
    pub lift: [f64; 3],
    /// The fitted positions' RMS and largest distance from the recorded ones (m).
    pub rms: f64,
    pub max: f64,
    /// Samples fitted (from the third to the one two before the bounce's lowest).
    pub samples: usize,
}

/// The fits of a set of flights.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightsFit {
    pub flights: Vec<FlightFit>,
    /// The index of each fitted flight in the set.
    pub fitted: Vec<usize>,
    /// The random-effects mean drag k over the flights (1/m) and its standard error.
    pub drag: f64,
    pub drag_se: f64,
}

impl FlightsFit {
    /// The drag coefficient of the ITTF ball with the mean drag, and its standard error.
    pub fn drag_coefficient(&self) -> (f64, f64) {
        let per_k = Flight::with_drag_coefficient(1.0).drag;
        (self.drag / per_k, self.drag_se / per_k)
    }
}

/// The parameters: start position (3), start velocity (3), drag, and with lift the spin (3).
fn flight_of(theta: &[f64]) -> (BallState, Flight) {
    let start = BallState {
        p: [theta[0], theta[1], theta[2]],
        v: [theta[3], theta[4], theta[5]],
    };
    let lift = if theta.len() > 7 {
        [theta[7], theta[8], theta[9]]
    } else {
        [0.0; 3]
    };
    let flight = Flight {
        gravity: GRAVITY,
        drag: theta[6],
        lift,
    };
    (start, flight)
}

/// The positions of the flight from `theta` at `n` samples (the first is the start).
fn simulate(theta: &[f64], n: usize) -> Vec<[f64; 3]> {
    let (mut s, flight) = flight_of(theta);
    let h = FLIGHT_PERIOD / SUBSTEPS as f64;
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        if k > 0 {
            for _ in 0..SUBSTEPS {
                s = flight.rk4(&s, h);
            }
        }
        out.push(s.p);
    }
    out
}

fn residuals(theta: &[f64], rec: &[[f64; 3]]) -> Vec<f64> {
    simulate(theta, rec.len())
        .iter()
        .zip(rec)
        .flat_map(|(a, b)| [a[0] - b[0], a[1] - b[1], a[2] - b[2]])
        .collect()
}

/// Levenberg-Marquardt on `free` (the parameters `full(free)` are simulated), forward-
/// difference Jacobian: the free parameters at the minimum, the residuals there and
/// `J^T J`.
fn levenberg_marquardt(
    mut free: Vec<f64>,
    rec: &[[f64; 3]],
    full: &dyn Fn(&[f64]) -> Vec<f64>,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let np = free.len();
    let res = |t: &[f64]| residuals(&full(t), rec);
    let cost = |r: &[f64]| r.iter().map(|v| v * v).sum::<f64>();
    let mut r = res(&free);
    let mut c = cost(&r);
    let mut lambda = 1e-3;
    let mut jtj = vec![0.0; np * np];
    for _ in 0..200 {
        let m = r.len();
        let mut jac = vec![0.0; m * np];
        for j in 0..np {
            let step = 1e-7 * free[j].abs().max(1.0);
            let mut t = free.clone();
            t[j] += step;
            let rj = res(&t);
            for i in 0..m {
                jac[i * np + j] = (rj[i] - r[i]) / step;
            }
        }
        let mut g = vec![0.0; np];
        jtj.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..m {
            for a in 0..np {
                g[a] += jac[i * np + a] * r[i];
                for b in 0..np {
                    jtj[a * np + b] += jac[i * np + a] * jac[i * np + b];
                }
            }
        }
        let mut improved = false;
        for _ in 0..20 {
            let mut a = jtj.clone();
            for d in 0..np {
                a[d * np + d] += lambda * jtj[d * np + d].max(1e-12);
            }
            let rhs: Vec<f64> = g.iter().map(|v| -v).collect();
            let Some(delta) = crate::linalg::solve_spd(&a, &rhs, np) else {
                lambda *= 4.0;
                continue;
            };
            let t: Vec<f64> = free.iter().zip(&delta).map(|(a, b)| a + b).collect();
            let rt = res(&t);
            let ct = cost(&rt);
            if ct < c {
                improved = (c - ct) / c.max(f64::MIN_POSITIVE) > 1e-12;
                free = t;
                r = rt;
                c = ct;
                lambda = (lambda / 3.0).max(1e-12);
                break;
            }
            lambda *= 4.0;
        }
        if !improved {
            break;
        }
    }
    (free, r, jtj)
}

/// The recorded positions a flight's fit uses: from the third sample to the one two before
/// its first bounce's lowest; `None` without a bounce or with fewer than 10 of them.
fn fitted_positions(f: &RecordedFlight) -> Option<Vec<[f64; 3]>> {
    let end = f.first_bounce()?.checked_sub(1)?;
    (end >= FIRST + 10).then(|| f.states[FIRST..end].iter().map(|s| s.p).collect())
}

/// The start the fits begin from: the first fitted position and the positions' central
/// difference there.
fn rough_start(f: &RecordedFlight) -> Vec<f64> {
    let (prev, next) = (f.states[FIRST - 1].p, f.states[FIRST + 1].p);
    let mut t: Vec<f64> = f.states[FIRST].p.to_vec();
    t.extend((0..3).map(|i| (next[i] - prev[i]) / (2.0 * FLIGHT_PERIOD)));
    t
}

fn distances(r: &[f64]) -> Vec<f64> {
    r.chunks_exact(3)
        .map(|d| (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt())
        .collect()
}

/// Fits one flight; `None` if it has too few samples before its bounce (10) or none.
pub fn fit_flight(f: &RecordedFlight, lift: bool) -> Option<FlightFit> {
    let rec = fitted_positions(f)?;
    let mut theta = rough_start(f);
    theta.push(Flight::with_drag_coefficient(SPHERE_DRAG_COEFFICIENT).drag);
    if lift {
        theta.extend([0.0; 3]);
    }
    let np = theta.len();
    let (theta, r, jtj) = levenberg_marquardt(theta, &rec, &|t| {
        let mut t = t.to_vec();
        t[6] = t[6].max(0.0);
        t
    });
    let m = r.len();
    // The drag's standard error: sigma^2 (J^T J)^-1 at the optimum.
    let sigma2 = r.iter().map(|v| v * v).sum::<f64>() / (m - np) as f64;
    let drag_se = crate::linalg::spd_inverse(&jtj, np)
        .map_or(f64::NAN, |inv| (sigma2 * inv[6 * np + 6]).sqrt());
    let dist = distances(&r);
    let (start, flight) = flight_of(&theta);
    Some(FlightFit {
        start,
        drag: flight.drag.max(0.0),
        drag_se,
        lift: flight.lift,
        rms: (dist.iter().map(|d| d * d).sum::<f64>() / dist.len() as f64).sqrt(),
        max: dist.iter().copied().fold(0.0, f64::max),
        samples: rec.len(),
    })
}

/// A prediction of a flight by `flight` (no spin): its start fitted to its first `n`
/// fitted samples alone, then the largest distance from the recorded positions over the
/// rest up to its bounce (m). `None` if the flight is too short for `n` and 10 more.
pub fn predict_flight(f: &RecordedFlight, flight: &Flight, n: usize) -> Option<f64> {
    let rec = fitted_positions(f)?;
    if rec.len() < n + 10 || n < 3 {
        return None;
    }
    let params = |t: &[f64]| -> Vec<f64> {
        let mut p = t.to_vec();
        p.push(flight.drag);
        p.extend(flight.lift);
        p
    };
    let (start, _, _) = levenberg_marquardt(rough_start(f), &rec[..n], &params);
    let r = residuals(&params(&start), &rec);
    Some(distances(&r[3 * n..]).into_iter().fold(0.0, f64::max))
}

/// A flight's start (its state at the first fitted sample, [`FIRST`]) fitted to its
/// positions up to its bounce with `flight` fixed: the launch state a launcher model
/// describes. `None` as for [`fit_flight`].
pub fn fit_start(f: &RecordedFlight, flight: &Flight) -> Option<BallState> {
    let rec = fitted_positions(f)?;
    let params = |t: &[f64]| -> Vec<f64> {
        let mut p = t.to_vec();
        p.push(flight.drag);
        p.extend(flight.lift);
        p
    };
    let (start, _, _) = levenberg_marquardt(rough_start(f), &rec, &params);
    Some(flight_of(&params(&start)).0)
}

/// The sample of a recorded flight that [`fit_start`] and [`fit_flight`] fit the start at.
pub const START_SAMPLE: usize = FIRST;

/// Fits every flight that has a bounce after at least 10 samples; the mean drag and its
/// standard error over them. `None` if none does.
pub fn fit_flights(flights: &[RecordedFlight], lift: bool) -> Option<FlightsFit> {
    let (fitted, fits): (Vec<usize>, Vec<FlightFit>) = flights
        .iter()
        .enumerate()
        .filter_map(|(i, f)| Some((i, fit_flight(f, lift)?)))
        .unzip();
    if fits.is_empty() {
        return None;
    }
    let k: Vec<f64> = fits.iter().map(|f| f.drag).collect();
    let se: Vec<f64> = fits.iter().map(|f| f.drag_se).collect();
    let (drag, drag_se) = match crate::stats::random_effects_mean(&k, &se) {
        Some((mean, se, _)) => (mean, se),
        // A fit without a finite error: the plain mean and the error of its scatter.
        None => {
            let n = k.len() as f64;
            let mean = k.iter().sum::<f64>() / n;
            let var = k.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
            (mean, (var / n).sqrt())
        }
    };
    Some(FlightsFit {
        flights: fits,
        fitted,
        drag,
        drag_se,
    })
}

/// One recorded bounce on the table: the velocities into and out of it, each from a fit of
/// the flight's positions on its side of the bounce (the recorded velocities lag).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BounceFit {
    /// The ball's centre at the contact, by the incoming fit meeting the table.
    pub p: [f64; 3],
    pub v_in: [f64; 3],
    pub v_out: [f64; 3],
}

impl BounceFit {
    /// The normal restitution: the vertical velocity out over the one in, reversed.
    pub fn restitution(&self) -> f64 {
        -self.v_out[2] / self.v_in[2]
    }

    /// The tangential factor: the horizontal speed out over the one in.
    pub fn tangential(&self) -> f64 {
        let h = |v: &[f64; 3]| (v[0] * v[0] + v[1] * v[1]).sqrt();
        h(&self.v_out) / h(&self.v_in)
    }
}

/// Samples after a bounce fitted for its outgoing velocity (at most; fewer where tracking
/// ends), from the second after the bounce's lowest.
const AFTER: usize = 20;

/// The first bounce of a flight on `table`: the incoming flight fitted (drag, no spin),
/// flown onto the table to the contact; the outgoing state fitted with the same drag to
/// the positions after it and flown back to the contact time. `None` without a bounce,
/// with fewer than 8 samples after it, or if the incoming fit misses the table.
pub fn fit_bounce(f: &RecordedFlight, table: &super::ball::Table) -> Option<BounceFit> {
    use super::ball::{World, BALL_RADIUS};
    let incoming = fit_flight(f, false)?;
    let b = f.first_bounce()?;
    let after = f.states.get(b + 2..(b + 2 + AFTER).min(f.states.len()))?;
    if after.len() < 8 {
        return None;
    }
    let flight = Flight {
        gravity: GRAVITY,
        drag: incoming.drag,
        lift: [0.0; 3],
    };
    let world = World {
        flight,
        table: *table,
        floor: table.surface - 10.0,
        radius: BALL_RADIUS,
        substeps: SUBSTEPS,
    };
    // Fly the incoming fit to the table: the contact's time since the first fitted sample.
    let mut s = incoming.start;
    let mut t = 0.0;
    let contact = loop {
        let e = world.step(&mut s, FLIGHT_PERIOD);
        if let Some(bounce) = e.bounces[0] {
            break (t + bounce.t, bounce);
        }
        t += FLIGHT_PERIOD;
        if e.stop.is_some() || t > (b + 2 - FIRST) as f64 * FLIGHT_PERIOD {
            return None;
        }
    };
    let (t_contact, bounce) = contact;
    // The outgoing state at the second sample after the lowest, from the positions after.
    let rec: Vec<[f64; 3]> = after.iter().map(|s| s.p).collect();
    let mut start: Vec<f64> = rec[0].to_vec();
    start.extend((0..3).map(|i| (rec[1][i] - rec[0][i]) / FLIGHT_PERIOD));
    let params = |t: &[f64]| -> Vec<f64> {
        let mut p = t.to_vec();
        p.push(flight.drag);
        p
    };
    let (out, _, _) = levenberg_marquardt(start, &rec, &params);
    // Back to the contact.
    let lead = (b + 2 - FIRST) as f64 * FLIGHT_PERIOD - t_contact;
    let mut back = BallState {
        p: [out[0], out[1], out[2]],
        v: [out[3], out[4], out[5]],
    };
    for _ in 0..SUBSTEPS {
        back = flight.rk4(&back, -lead / SUBSTEPS as f64);
    }
    Some(BounceFit {
        p: bounce.p,
        v_in: bounce.v_in,
        v_out: back.v,
    })
}

/// The table's bounce from recorded bounces: the normal restitution `-v_out,z / v_in,z` and
/// the tangential factor `|v_out,xy| / |v_in,xy|`, each the mean over the bounces with the
/// standard error of their scatter; and the RMS over the bounces of the distance between
/// the recorded outgoing velocity and the one those means predict (m/s).
#[derive(Debug, Clone, PartialEq)]
pub struct TableBounceFit {
    pub bounces: Vec<BounceFit>,
    pub restitution: (f64, f64),
    pub tangential: (f64, f64),
    pub rms_error: f64,
}

/// [`TableBounceFit`] of the flights' first bounces; `None` with fewer than two.
pub fn fit_table_bounce(
    flights: &[RecordedFlight],
    table: &super::ball::Table,
) -> Option<TableBounceFit> {
    let bounces: Vec<BounceFit> = flights
        .iter()
        .filter_map(|f| fit_bounce(f, table))
        .collect();
    if bounces.len() < 2 {
        return None;
    }
    let n = bounces.len() as f64;
    let mean_se = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
        (m, (var / n).sqrt())
    };
    let e: Vec<f64> = bounces.iter().map(BounceFit::restitution).collect();
    let mu: Vec<f64> = bounces.iter().map(BounceFit::tangential).collect();
    let (restitution, tangential) = (mean_se(&e), mean_se(&mu));
    let err2 = bounces
        .iter()
        .map(|b| {
            let pred = [
                tangential.0 * b.v_in[0],
                tangential.0 * b.v_in[1],
                -restitution.0 * b.v_in[2],
            ];
            (0..3).map(|i| (pred[i] - b.v_out[i]).powi(2)).sum::<f64>()
        })
        .sum::<f64>();
    Some(TableBounceFit {
        bounces,
        restitution,
        tangential,
        rms_error: (err2 / n).sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use crate::world::flights::read_flight_dir;

    fn shipped() -> Vec<RecordedFlight> {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/ball-flights");
        read_flight_dir(&dir)
            .unwrap()
            .into_iter()
            .map(|(_, f)| f)
            .collect()
    }

    /// A flight of known drag and spin, sampled at 100 Hz with 3 mm of position noise:
    /// the fit recovers both within a few standard errors.
    #[test]
    fn a_known_drag_and_spin_are_recovered_from_noisy_positions() {
        let truth = Flight {
            gravity: GRAVITY,
            drag: 0.11,
            lift: [0.05, 0.0, 0.0],
        };
        let mut s = BallState {
            p: [0.9, 3.05, 0.15],
            v: [0.2, -4.2, 2.6],
        };
        let mut rng = Rng::new(4);
        let mut states = Vec::new();
        for k in 0..60 {
            if k > 0 {
                for _ in 0..SUBSTEPS {
                    s = truth.rk4(&s, FLIGHT_PERIOD / SUBSTEPS as f64);
                }
            }
            let mut noisy = s;
            for i in 0..3 {
                noisy.p[i] += 0.003 * rng.normal();
            }
            states.push(noisy);
        }
        // A bounce after sample 60: the ball rises again.
        let last = *states.last().unwrap();
        for k in 1..=5 {
            let mut up = last;
            up.p[2] += 0.02 * k as f64;
            states.push(up);
        }
        let f = RecordedFlight {
            states,
            dropped: 0,
            skipped: 0,
        };
        let with_lift = fit_flight(&f, true).unwrap();
        assert!(
            (with_lift.drag - 0.11).abs() < 3.0 * with_lift.drag_se,
            "{with_lift:?}"
        );
        assert!((with_lift.lift[0] - 0.05).abs() < 0.01, "{with_lift:?}");
        // The noise floor: 3 mm per axis is sqrt(3) 3 = 5.2 mm of distance.
        assert!(with_lift.rms < 0.006, "{with_lift:?}");
        // Without the spin in the model the fit is worse.
        let without = fit_flight(&f, false).unwrap();
        assert!(without.rms > with_lift.rms, "{without:?}");
    }

    /// The 20 real flights of datasets/ball-flights (data this code did not generate): a
    /// drag coefficient of 0.38, [`crate::world::ball::RECORDED_DRAG_COEFFICIENT`]
    /// (measured 0.384 +- 0.007; a smooth sphere's is about 0.47), each flight's fitted path
    /// within 2 cm RMS and 6 cm at most of its recording up to the bounce. The drag of half the flights predicts the other half,
    /// each started from its first 100 ms alone, within 15 cm over the next 0.3-0.5 s, and
    /// better than no drag.
    #[test]
    fn the_shipped_real_flights_give_the_drag_and_it_predicts_other_flights() {
        let flights = shipped();
        let fit = fit_flights(&flights, false).unwrap();
        assert_eq!(fit.flights.len(), 20);
        let (cd, se) = fit.drag_coefficient();
        assert!(se < 0.02, "{cd} +- {se}");
        let recorded = crate::world::ball::RECORDED_DRAG_COEFFICIENT;
        assert!(
            (cd - recorded).abs() < 3.0 * se,
            "{cd} +- {se} against {recorded}"
        );
        for f in &fit.flights {
            assert!(f.rms < 0.02 && f.max < 0.06, "{f:?}");
        }
        let half: Vec<RecordedFlight> = flights.iter().step_by(2).cloned().collect();
        let drag = fit_flights(&half, false).unwrap().drag;
        let with = Flight {
            gravity: GRAVITY,
            drag,
            lift: [0.0; 3],
        };
        let without = Flight { drag: 0.0, ..with };
        let (mut sum_with, mut sum_without, mut n) = (0.0, 0.0, 0);
        // One flight is seen from 1.86 m on only (samples missing after its first): too
        // short before its bounce for 10 samples and 10 more.
        for f in flights.iter().skip(1).step_by(2) {
            let Some(a) = predict_flight(f, &with, 10) else {
                continue;
            };
            let b = predict_flight(f, &without, 10).unwrap();
            assert!(a < 0.15, "{a}");
            sum_with += a;
            sum_without += b;
            n += 1;
        }
        assert!(n >= 9, "{n} of 10 flights predicted");
        assert!(
            sum_with < sum_without,
            "{sum_with} against {sum_without} without drag"
        );
    }

    /// The shipped flights' first bounces: a normal restitution of 0.94 and a tangential
    /// factor of 0.68 (measured 0.942 +- 0.003 and 0.682 +- 0.013, against 0.92 and 0.73 in
    /// the group's contact model), which are [`Table::recorded`]'s, and those predict the
    /// fitted outgoing velocity (about 4.2 m/s) within 0.25 m/s RMS (measured 0.20).
    #[test]
    fn the_shipped_real_bounces_give_the_tables_restitution() {
        let table = crate::world::ball::Table::recorded();
        let fit = fit_table_bounce(&shipped(), &table).unwrap();
        assert_eq!(fit.bounces.len(), 20);
        let (e, e_se) = fit.restitution;
        let (mu, mu_se) = fit.tangential;
        assert!(e_se < 0.01 && mu_se < 0.03, "{fit:?}");
        assert!((e - table.restitution).abs() < 3.0 * e_se, "{e} +- {e_se}");
        assert!(
            (mu - table.tangential).abs() < 3.0 * mu_se,
            "{mu} +- {mu_se}"
        );
        assert!(fit.rms_error < 0.25, "{}", fit.rms_error);
        for b in &fit.bounces {
            // The incoming fit meets the surface over the table, on the robot's half.
            assert!((b.p[2] - (table.surface + crate::world::ball::BALL_RADIUS)).abs() < 1e-9);
            assert!(b.p[1] > table.y[0] && b.p[1] < table.net_y(), "{b:?}");
        }
    }
}
