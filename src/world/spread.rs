//! How a set of flights varies, as the thesis's Fig. 4.2 shows it (the spread of the launch
//! states, of the first bounces and of where the balls cross the robot's hitting plane; the
//! mean and spread against time and along the table), a launcher model fitted to a set (a
//! Gaussian over the launch states) with flights drawn from it, and the two-sample test
//! that tells whether two sets cross the hitting plane alike (the energy distance with a
//! permutation p-value).

use super::ball::{BallState, Flight, Stop, World};
use super::flights::{RecordedFlight, FLIGHT_PERIOD};
use crate::rng::Rng;

/// Where a flight crosses a plane of constant y.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Crossing {
    /// Seconds since the flight's first sample.
    pub t: f64,
    pub p: [f64; 3],
}

/// The first crossing of the plane `y = plane` towards -y, linearly interpolated between
/// the two samples around it; `None` if the flight does not reach it.
pub fn crossing(states: &[BallState], plane: f64) -> Option<Crossing> {
    let k = states
        .windows(2)
        .position(|w| w[0].p[1] >= plane && w[1].p[1] < plane)?;
    let (a, b) = (&states[k].p, &states[k + 1].p);
    let u = (a[1] - plane) / (a[1] - b[1]);
    Some(Crossing {
        t: (k as f64 + u) * FLIGHT_PERIOD,
        p: std::array::from_fn(|i| a[i] + u * (b[i] - a[i])),
    })
}

/// Mean, standard deviation (n - 1), smallest and largest of a sample.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Summary {
    pub n: usize,
    pub mean: f64,
    pub std: f64,
    pub min: f64,
    pub max: f64,
}

impl Summary {
    pub fn of(v: &[f64]) -> Summary {
        let n = v.len();
        let mean = v.iter().sum::<f64>() / n.max(1) as f64;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n.max(2) - 1) as f64;
        Summary {
            n,
            mean: if n == 0 { f64::NAN } else { mean },
            std: if n < 2 { f64::NAN } else { var.sqrt() },
            min: v.iter().copied().fold(f64::INFINITY, f64::min),
            max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        }
    }
}

/// A flight's launch: its state where its path crosses the launch plane (a plane of
/// constant y in front of the launcher), and when.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Launch {
    pub state: BallState,
    /// Seconds since the flight's first sample (negative: before the recording began).
    pub t: f64,
}

/// The launch of a flight whose path is `start` at `t_start` under `flight`: the path
/// followed forwards or backwards in 1 ms Runge-Kutta steps to the plane `y = plane`, the
/// crossing located within its step by bisection. `None` if it is not reached within 2 s.
pub fn launch_at(start: &BallState, t_start: f64, flight: &Flight, plane: f64) -> Option<Launch> {
    const H: f64 = 1e-3;
    // Forwards when the plane is ahead (the ball flies towards -y).
    let h = if start.p[1] > plane { H } else { -H };
    let side = |s: &BallState| (s.p[1] - plane) * h.signum() > 0.0;
    let mut s = *start;
    let mut t = t_start;
    if s.p[1] == plane {
        return Some(Launch { state: s, t });
    }
    for _ in 0..2000 {
        let next = flight.rk4(&s, h);
        if side(&next) == side(&s) {
            s = next;
            t += h;
            continue;
        }
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..50 {
            let mid = 0.5 * (lo + hi);
            if side(&flight.rk4(&s, mid * h)) == side(&s) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let u = 0.5 * (lo + hi);
        return Some(Launch {
            state: flight.rk4(&s, u * h),
            t: t + u * h,
        });
    }
    None
}

/// The spread of a set of flights (Fig. 4.2's findings 2 and 3), over the flights with a
/// launch.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Spread {
    pub flights: usize,
    /// The launch plane's y and the launch states `[x, y, z, vx, vy, vz]` there.
    pub launch_plane: f64,
    pub launch: [Summary; 6],
    /// The first bounces' lowest samples: x and y.
    pub bounce: [Summary; 2],
    /// The hitting plane's y, and the crossings: x, z, and the time since the launch.
    pub plane: f64,
    pub crossing: [Summary; 3],
    /// Flights without a launch (no bounce to fit before) or short of the hitting plane.
    pub unused: usize,
}

/// The spread of `flights` with their `launches` (one each, `None` where there is none) on
/// the plane `launch_plane`, and their crossings of the hitting plane `plane`.
pub fn spread(
    flights: &[RecordedFlight],
    launches: &[Option<Launch>],
    launch_plane: f64,
    plane: f64,
) -> Spread {
    let ls: Vec<&BallState> = launches.iter().flatten().map(|l| &l.state).collect();
    let launch: [Summary; 6] = std::array::from_fn(|i| {
        Summary::of(
            &ls.iter()
                .map(|s| if i < 3 { s.p[i] } else { s.v[i - 3] })
                .collect::<Vec<_>>(),
        )
    });
    let bounces: Vec<[f64; 3]> = flights
        .iter()
        .zip(launches)
        .filter(|(_, l)| l.is_some())
        .filter_map(|(f, _)| f.first_bounce().map(|k| f.states[k].p))
        .collect();
    let crossings = crossing_points(flights, launches, plane);
    let col = |i: usize| crossings.iter().map(|c| c[i]).collect::<Vec<_>>();
    Spread {
        flights: flights.len(),
        launch_plane,
        launch,
        bounce: std::array::from_fn(|i| {
            Summary::of(&bounces.iter().map(|p| p[i]).collect::<Vec<_>>())
        }),
        plane,
        crossing: [
            Summary::of(&col(0)),
            Summary::of(&col(1)),
            Summary::of(&col(2)),
        ],
        unused: flights.len() - crossings.len(),
    }
}

/// The crossings of `plane` of the flights with a launch, as the two-sample test compares
/// them: `[x, z, t since the launch]`.
pub fn crossing_points(
    flights: &[RecordedFlight],
    launches: &[Option<Launch>],
    plane: f64,
) -> Vec<[f64; 3]> {
    flights
        .iter()
        .zip(launches)
        .filter_map(|(f, l)| {
            let c = crossing(&f.states, plane)?;
            Some([c.p[0], c.p[2], c.t - l.as_ref()?.t])
        })
        .collect()
}

/// Fig. 4.2 a-c: every 10 ms since the launch, the flights recorded then, the mean and the
/// standard deviation of their positions (each flight's samples interpolated linearly to
/// the times since its own launch).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TimeProfile {
    pub t: Vec<f64>,
    pub n: Vec<usize>,
    pub mean: Vec<[f64; 3]>,
    pub std: Vec<[f64; 3]>,
}

/// The profile until fewer than `min_flights` (at least 2) flights are left.
pub fn time_profile(
    flights: &[RecordedFlight],
    launches: &[Option<Launch>],
    min_flights: usize,
) -> TimeProfile {
    let mut out = TimeProfile {
        t: Vec::new(),
        n: Vec::new(),
        mean: Vec::new(),
        std: Vec::new(),
    };
    let at = |f: &RecordedFlight, l: &Launch, t: f64| -> Option<[f64; 3]> {
        let u = (t + l.t) / FLIGHT_PERIOD;
        let k = u.floor();
        if k < 0.0 || k as usize + 1 >= f.states.len() {
            return None;
        }
        let (a, b, w) = (&f.states[k as usize].p, &f.states[k as usize + 1].p, u - k);
        Some(std::array::from_fn(|i| a[i] + w * (b[i] - a[i])))
    };
    for j in 0.. {
        let t = j as f64 * FLIGHT_PERIOD;
        let ps: Vec<[f64; 3]> = flights
            .iter()
            .zip(launches)
            .filter_map(|(f, l)| at(f, l.as_ref()?, t))
            .collect();
        // Flights recorded only from later on join in later.
        let later = launches.iter().flatten().any(|l| t + l.t < 0.0);
        if ps.len() < min_flights.max(2) && !later {
            break;
        }
        let s: [Summary; 3] =
            std::array::from_fn(|i| Summary::of(&ps.iter().map(|p| p[i]).collect::<Vec<_>>()));
        out.t.push(t);
        out.n.push(ps.len());
        out.mean.push(s.map(|s| s.mean));
        out.std.push(s.map(|s| s.std));
    }
    out
}

/// A launcher: the launch states `[x, y, z, vx, vy, vz]`, and optionally each flight's drag
/// `k` (1/m), as a Gaussian with the sample mean and covariance of a set's.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Launcher {
    /// What the dimensions are: `x y z vx vy vz`, then `k` with the drag.
    pub dims: Vec<&'static str>,
    pub mean: Vec<f64>,
    /// Row-major, `dims` x `dims`.
    pub covariance: Vec<f64>,
    /// The launches it was fitted to.
    pub flights: usize,
    #[serde(skip)]
    chol: Vec<f64>,
}

/// One launch drawn from a [`Launcher`]: the state, and the values of its further
/// dimensions (a drag, a bounce's restitution), in their order.
#[derive(Debug, Clone, PartialEq)]
pub struct Draw {
    pub state: BallState,
    pub extra: Vec<f64>,
}

impl Launcher {
    /// The Gaussian of `launches` (at least 2), with further dimensions `extra` (a name and
    /// one value per launch each: a flight's drag `k`, its bounce's restitution). With as
    /// many launches as dimensions or fewer the covariance is singular; a ridge of 1e-9 of
    /// each variance (at least 1e-12) makes it factorable, so draws stay in the span of the
    /// launches.
    pub fn fit(launches: &[BallState], extra: &[(&'static str, Vec<f64>)]) -> Option<Launcher> {
        let n = launches.len();
        if n < 2 || extra.iter().any(|(_, v)| v.len() != n) {
            return None;
        }
        let rows: Vec<Vec<f64>> = launches
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let mut r = vec![s.p[0], s.p[1], s.p[2], s.v[0], s.v[1], s.v[2]];
                r.extend(extra.iter().map(|(_, v)| v[i]));
                r
            })
            .collect();
        let d = rows[0].len();
        let mean: Vec<f64> = (0..d)
            .map(|i| rows.iter().map(|r| r[i]).sum::<f64>() / n as f64)
            .collect();
        let mut cov = vec![0.0; d * d];
        for r in &rows {
            for i in 0..d {
                for j in 0..d {
                    cov[i * d + j] += (r[i] - mean[i]) * (r[j] - mean[j]) / (n - 1) as f64;
                }
            }
        }
        let mut ridged = cov.clone();
        for i in 0..d {
            ridged[i * d + i] += (1e-9 * cov[i * d + i]).max(1e-12);
        }
        let chol = crate::linalg::cholesky(&ridged, d)?;
        let mut dims = vec!["x", "y", "z", "vx", "vy", "vz"];
        dims.extend(extra.iter().map(|(name, _)| *name));
        Some(Launcher {
            dims,
            mean,
            covariance: cov,
            flights: n,
            chol,
        })
    }

    /// One launch: the mean plus `L z`, z standard normal.
    pub fn sample(&self, rng: &mut Rng) -> Draw {
        let d = self.mean.len();
        let z: Vec<f64> = (0..d).map(|_| rng.normal()).collect();
        let x: Vec<f64> = (0..d)
            .map(|i| self.mean[i] + (0..=i).map(|k| self.chol[i * d + k] * z[k]).sum::<f64>())
            .collect();
        Draw {
            state: BallState {
                p: [x[0], x[1], x[2]],
                v: [x[3], x[4], x[5]],
            },
            extra: x[6..].to_vec(),
        }
    }
}

/// A flight simulated from `start` in `world`, sampled every [`FLIGHT_PERIOD`] like a
/// recording: until the first sample beyond `until_y` (towards -y), the net or the floor
/// stopping the ball (its last sample before), or `max_samples`.
pub fn simulate(
    world: &World,
    start: BallState,
    until_y: f64,
    max_samples: usize,
) -> RecordedFlight {
    let mut states = vec![start];
    let mut s = start;
    while states.len() < max_samples && s.p[1] >= until_y {
        let ev = world.step(&mut s, FLIGHT_PERIOD);
        if matches!(ev.stop, Some(Stop::Net | Stop::Floor)) {
            break;
        }
        states.push(s);
    }
    RecordedFlight {
        states,
        dropped: 0,
        skipped: 0,
    }
}

/// A two-sample test's result.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TwoSample {
    /// The energy statistic `n m / (n + m) E` on coordinates scaled by the pooled sample's
    /// standard deviations.
    pub statistic: f64,
    /// `(1 + #{permuted >= observed}) / (1 + permutations)`.
    pub p_value: f64,
    pub permutations: usize,
    pub n: [usize; 2],
}

/// The energy distance `E = 2 E|A - B| - E|A - A'| - E|B - B'|` of two samples (Székely
/// and Rizzo 2004, with the V-statistics' means) on coordinates scaled by the pooled
/// standard deviations, and its permutation p-value (labels shuffled `permutations` times
/// with `rng`). Zero exactly when the two empirical distributions are equal; large when
/// they differ in location, spread or shape. `None` if a sample has fewer than 2 points.
pub fn energy_test<const D: usize>(
    a: &[[f64; D]],
    b: &[[f64; D]],
    permutations: usize,
    rng: &mut Rng,
) -> Option<TwoSample> {
    let (n, m) = (a.len(), b.len());
    if n < 2 || m < 2 {
        return None;
    }
    let all: Vec<&[f64; D]> = a.iter().chain(b).collect();
    let big = n + m;
    let scale: [f64; D] = std::array::from_fn(|i| {
        let s = Summary::of(&all.iter().map(|p| p[i]).collect::<Vec<_>>()).std;
        if s > 0.0 {
            1.0 / s
        } else {
            1.0
        }
    });
    let mut dist = vec![0.0; big * big];
    for i in 0..big {
        for j in 0..i {
            let d = (0..D)
                .map(|k| ((all[i][k] - all[j][k]) * scale[k]).powi(2))
                .sum::<f64>()
                .sqrt();
            dist[i * big + j] = d;
            dist[j * big + i] = d;
        }
    }
    let statistic = |in_a: &[bool]| {
        let (mut ab, mut aa, mut bb) = (0.0, 0.0, 0.0);
        for i in 0..big {
            for j in 0..i {
                let d = dist[i * big + j];
                match (in_a[i], in_a[j]) {
                    (true, true) => aa += 2.0 * d,
                    (false, false) => bb += 2.0 * d,
                    _ => ab += d,
                }
            }
        }
        let (nf, mf) = (n as f64, m as f64);
        let e = 2.0 * ab / (nf * mf) - aa / (nf * nf) - bb / (mf * mf);
        nf * mf / (nf + mf) * e
    };
    let mut labels: Vec<bool> = (0..big).map(|i| i < n).collect();
    let observed = statistic(&labels);
    let mut above = 0;
    for _ in 0..permutations {
        for i in (1..big).rev() {
            labels.swap(i, rng.below(i + 1));
        }
        if statistic(&labels) >= observed {
            above += 1;
        }
    }
    Some(TwoSample {
        statistic: observed,
        p_value: (1 + above) as f64 / (1 + permutations) as f64,
        permutations,
        n: [n, m],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(y0: f64, vy: f64, n: usize) -> Vec<BallState> {
        (0..n)
            .map(|k| BallState {
                p: [1.0, y0 + vy * k as f64 * FLIGHT_PERIOD, 0.1 * k as f64],
                v: [0.0, vy, 0.0],
            })
            .collect()
    }

    /// A straight flight at -5 m/s from y = 3 crosses y = 0.2 at t = 0.56 s, z there
    /// interpolated between samples 56 (5.6) and 57.
    #[test]
    fn a_crossing_is_interpolated_between_the_samples_around_it() {
        let c = crossing(&line(3.0, -5.0, 100), 0.2).unwrap();
        assert!((c.t - 0.56).abs() < 1e-12, "{c:?}");
        assert!(
            (c.p[1] - 0.2).abs() < 1e-12 && (c.p[2] - 5.6).abs() < 1e-9,
            "{c:?}"
        );
        assert!(crossing(&line(3.0, -5.0, 10), 0.2).is_none());
    }

    /// In one dimension the energy distance is twice the integrated squared difference of
    /// the two empirical distribution functions (Cramér's distance): 2 int (F_n - G_m)^2.
    #[test]
    fn the_energy_distance_in_one_dimension_is_twice_cramers() {
        let a: Vec<[f64; 1]> = [0.3, 1.1, 2.0, 2.2, 4.0].map(|x| [x]).to_vec();
        let b: Vec<[f64; 1]> = [0.9, 1.5, 3.1, 5.5].map(|x| [x]).to_vec();
        let got = energy_test(&a, &b, 0, &mut Rng::new(1)).unwrap();
        // The pooled standard deviation scales every distance alike.
        let pooled: Vec<f64> = a.iter().chain(&b).map(|p| p[0]).collect();
        let s = Summary::of(&pooled).std;
        let mut xs = pooled.clone();
        xs.sort_by(f64::total_cmp);
        let cdf =
            |v: &[[f64; 1]], x: f64| v.iter().filter(|p| p[0] <= x).count() as f64 / v.len() as f64;
        let cramer: f64 = xs
            .windows(2)
            .map(|w| (cdf(&a, w[0]) - cdf(&b, w[0])).powi(2) * (w[1] - w[0]))
            .sum();
        let (n, m) = (5.0, 4.0);
        let want = n * m / (n + m) * 2.0 * cramer / s;
        assert!(
            (got.statistic - want).abs() < 1e-12 * want,
            "{} vs {want}",
            got.statistic
        );
        assert_eq!(got.p_value, 1.0);
    }

    /// Same distribution: not rejected; a shift of one standard deviation in one of three
    /// coordinates: rejected; the same seed gives the same p-value.
    #[test]
    fn the_permutation_test_rejects_a_shift_and_not_a_second_sample() {
        let mut rng = Rng::new(7);
        let mut draw = |n: usize, shift: f64| -> Vec<[f64; 3]> {
            (0..n)
                .map(|_| [rng.normal() + shift, rng.normal(), 2.0 * rng.normal()])
                .collect()
        };
        let (a, b, c) = (draw(40, 0.0), draw(120, 0.0), draw(120, 1.0));
        let same = energy_test(&a, &b, 499, &mut Rng::new(3)).unwrap();
        let shifted = energy_test(&a, &c, 499, &mut Rng::new(3)).unwrap();
        assert!(same.p_value > 0.05, "{same:?}");
        assert!(shifted.p_value < 0.01, "{shifted:?}");
        assert_eq!(energy_test(&a, &b, 499, &mut Rng::new(3)), Some(same));
    }

    /// The launcher's draws have the mean and covariance of its launches (to the sampling
    /// error of 20 000 draws), with and without the drag as a seventh dimension.
    #[test]
    fn launcher_draws_have_the_fitted_mean_and_covariance() {
        let mut rng = Rng::new(2);
        let mut drags = Vec::new();
        let starts: Vec<BallState> = (0..30)
            .map(|_| {
                let (a, b) = (rng.normal(), rng.normal());
                drags.push(0.1 + 0.01 * a + 0.005 * rng.normal());
                BallState {
                    p: [1.0 + 0.05 * a, 3.0 + 0.01 * rng.normal(), -0.2 + 0.03 * b],
                    v: [
                        0.3 * a,
                        -5.0 + 0.2 * rng.normal(),
                        1.5 + 0.1 * b + 0.05 * rng.normal(),
                    ],
                }
            })
            .collect();
        for with_drag in [false, true] {
            let ks: Vec<(&str, Vec<f64>)> = if with_drag {
                vec![("k", drags.clone())]
            } else {
                Vec::new()
            };
            let l = Launcher::fit(&starts, &ks).unwrap();
            let d = l.mean.len();
            assert_eq!(d, 6 + usize::from(with_drag));
            let draws: Vec<Draw> = (0..20_000).map(|_| l.sample(&mut rng)).collect();
            let states: Vec<BallState> = draws.iter().map(|d| d.state).collect();
            let drawn: Vec<(&str, Vec<f64>)> = if with_drag {
                vec![("k", draws.iter().map(|d| d.extra[0]).collect())]
            } else {
                Vec::new()
            };
            let again = Launcher::fit(&states, &drawn).unwrap();
            for i in 0..d {
                let sd = l.covariance[i * d + i].sqrt();
                assert!((again.mean[i] - l.mean[i]).abs() < 0.05 * sd, "mean {i}");
                for j in 0..d {
                    let (c, e) = (l.covariance[i * d + j], again.covariance[i * d + j]);
                    let scale = (l.covariance[i * d + i] * l.covariance[j * d + j]).sqrt();
                    assert!((c - e).abs() < 0.05 * scale, "cov {i},{j}: {c} vs {e}");
                }
            }
        }
        assert!(Launcher::fit(&starts[..1], &[]).is_none());
    }

    /// The launch on a plane behind or ahead of a state is where that state's path meets
    /// it: a path followed 0.25 s forwards and its launch taken back at the start's y gives
    /// the start and its time, and the other way round.
    #[test]
    fn a_launch_is_found_forwards_and_backwards_on_the_path() {
        let flight = Flight::with_drag_coefficient(0.4);
        let start = BallState {
            p: [0.9, 2.9, 0.3],
            v: [0.2, -4.0, 1.5],
        };
        let mut later = start;
        for _ in 0..250 {
            later = flight.rk4(&later, 1e-3);
        }
        let back = launch_at(&later, 0.25, &flight, 2.9).unwrap();
        assert!((back.t - 0.0).abs() < 1e-6, "{back:?}");
        for i in 0..3 {
            assert!((back.state.p[i] - start.p[i]).abs() < 1e-6, "{back:?}");
            assert!((back.state.v[i] - start.v[i]).abs() < 1e-5, "{back:?}");
        }
        let ahead = launch_at(&start, 0.0, &flight, later.p[1]).unwrap();
        assert!((ahead.t - 0.25).abs() < 1e-6 && (ahead.state.p[2] - later.p[2]).abs() < 1e-6);
        // A ball dropped straight down never reaches another y.
        let dropped = BallState {
            p: [0.9, 2.9, 0.3],
            v: [0.0; 3],
        };
        assert!(launch_at(&dropped, 0.0, &flight, 2.0).is_none());
    }

    /// A simulated flight is sampled every 10 ms, bounces on the table and ends past the
    /// plane it is asked to reach.
    #[test]
    fn a_simulated_flight_bounces_and_passes_the_robot() {
        let world = World::recorded();
        let start = BallState {
            p: [0.9, 3.0, -0.2],
            v: [0.0, -5.0, 1.5],
        };
        let f = simulate(&world, start, -0.3, 500);
        assert!(f.states.last().unwrap().p[1] < -0.3);
        assert!(f.states[f.states.len() - 2].p[1] >= -0.3);
        let k = f.first_bounce().expect("a bounce");
        assert!(f.states[k].p[2] - world.table.surface < 0.06);
        let mut s = start;
        for _ in 0..5 {
            world.step(&mut s, FLIGHT_PERIOD);
        }
        assert_eq!(f.states[5], s);
    }
}
