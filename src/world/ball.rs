//! The ball's flight, `dv/dt = -g e_z - k |v| v + |v| (c x v)` (gravity, quadratic air drag
//! and, where a flight's spin is fitted, the Magnus lift of a constant spin axis; the
//! thesis's simulation has no spin, `c = 0`), and its contacts with the table, the net and
//! the floor.
//!
//! The drag per unit mass is `k = rho C_d A / (2 m)` with the ball's cross-section `A = pi
//! r^2`. Integration is the classical Runge-Kutta method on fixed substeps; a contact within
//! a substep is located by bisection on the step length, so that the bounce happens at the
//! surface and not up to a substep below it. The table's bounce reverses the normal velocity
//! scaled by a restitution and scales the tangential velocity (the loss a spinning ball's
//! friction causes, without modelling the spin); the table's edges are not modelled (a ball
//! that crosses the surface's plane outside the rectangle falls on). The net and the floor
//! end the flight.

use std::f64::consts::PI;

/// The ball's radius (m): 40 mm diameter, ITTF Technical Leaflet T3 (the ball).
pub const BALL_RADIUS: f64 = 0.020;
/// The ball's mass (kg): 2.7 g, ITTF Technical Leaflet T3.
pub const BALL_MASS: f64 = 0.0027;
/// Air density (kg m^-3): dry air at 20 degC and 101.325 kPa.
pub const AIR_DENSITY: f64 = 1.204;
/// Standard gravity (m s^-2).
pub const GRAVITY: f64 = 9.806_65;
/// A smooth sphere's drag coefficient in the subcritical regime (Reynolds numbers 1e4-2e5,
/// which a 40 mm ball reaches at 0.4-75 m/s): about 0.47 (e.g. Hoerner, Fluid-Dynamic
/// Drag, 1965): where the fits start.
pub const SPHERE_DRAG_COEFFICIENT: f64 = 0.47;
/// The drag coefficient of the recorded flights: fitted to the 20 shipped ones
/// ([`crate::world::fit::fit_flights`], without spin: 0.384 +- 0.007; `pam replay-balls
/// datasets/ball-flights --fit-drag`).
pub const RECORDED_DRAG_COEFFICIENT: f64 = 0.38;

/// The ball's centre: position (m) and velocity (m/s) in the table frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BallState {
    pub p: [f64; 3],
    pub v: [f64; 3],
}

/// How the ball flies between contacts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Flight {
    /// g (m s^-2), along -z.
    pub gravity: f64,
    /// k (1/m): the drag's deceleration is `k |v|^2`.
    pub drag: f64,
    /// c (1/m): the spin axis times the Magnus coefficient, `rho C_L A / (2 m)`; the lift
    /// is `|v| (c x v)`, perpendicular to the flight (zero: no spin).
    pub lift: [f64; 3],
}

impl Flight {
    /// The flight of the ITTF ball with drag coefficient `cd`.
    pub fn with_drag_coefficient(cd: f64) -> Flight {
        Flight {
            gravity: GRAVITY,
            drag: AIR_DENSITY * cd * PI * BALL_RADIUS * BALL_RADIUS / (2.0 * BALL_MASS),
            lift: [0.0; 3],
        }
    }

    /// The drag coefficient `C_d = 2 m k / (rho A)` of the ITTF ball with this drag.
    pub fn drag_coefficient(&self) -> f64 {
        2.0 * BALL_MASS * self.drag / (AIR_DENSITY * PI * BALL_RADIUS * BALL_RADIUS)
    }

    /// `dv/dt` at velocity `v`.
    pub fn acceleration(&self, v: &[f64; 3]) -> [f64; 3] {
        let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let d = -self.drag * speed;
        let c = &self.lift;
        let cross = [
            c[1] * v[2] - c[2] * v[1],
            c[2] * v[0] - c[0] * v[2],
            c[0] * v[1] - c[1] * v[0],
        ];
        [
            d * v[0] + speed * cross[0],
            d * v[1] + speed * cross[1],
            d * v[2] + speed * cross[2] - self.gravity,
        ]
    }

    /// One classical Runge-Kutta step of length `h` (no contacts).
    pub fn rk4(&self, s: &BallState, h: f64) -> BallState {
        let add = |a: &[f64; 3], b: &[f64; 3], c: f64| -> [f64; 3] {
            [a[0] + c * b[0], a[1] + c * b[1], a[2] + c * b[2]]
        };
        let (p1, v1) = (s.v, self.acceleration(&s.v));
        let v2 = add(&s.v, &v1, h / 2.0);
        let (p2, a2) = (v2, self.acceleration(&v2));
        let v3 = add(&s.v, &a2, h / 2.0);
        let (p3, a3) = (v3, self.acceleration(&v3));
        let v4 = add(&s.v, &a3, h);
        let (p4, a4) = (v4, self.acceleration(&v4));
        let mut out = *s;
        for i in 0..3 {
            out.p[i] += h / 6.0 * (p1[i] + 2.0 * p2[i] + 2.0 * p3[i] + p4[i]);
            out.v[i] += h / 6.0 * (v1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
        }
        out
    }
}

/// The table: a rectangle of playing surface at height `surface`, with the net across its
/// middle (y between the ends), and how the ball bounces on it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Table {
    /// The surface's x range (m).
    pub x: [f64; 2],
    /// The surface's y range (m): the ends.
    pub y: [f64; 2],
    /// z of the playing surface (m).
    pub surface: f64,
    /// The normal velocity after a bounce over the one before, reversed.
    pub restitution: f64,
    /// The tangential velocity after a bounce over the one before.
    pub tangential: f64,
    /// The net's top above the surface (m); it reaches `net_overhang` beyond each side line.
    pub net_height: f64,
    pub net_overhang: f64,
}

impl Table {
    /// The table of the recorded flights (the 2019 set-up of the thesis's chapter 4), in
    /// their frame: the plate of the group's public MuJoCo scene (intelligent-soft-robots/
    /// pam_mujoco, models/pamy.xml, body "table": centre (0.8, 1.7, -0.475), half-sizes
    /// (0.7625, 1.37, 0.02)), so the surface is at z = -0.455 with x in 0.0375..1.5625 and y
    /// in 0.33..3.07 (ITTF: 1.525 x 2.74 m); the recorded bounces' lowest centres, 0.02-0.035
    /// m above it, agree. The net is the ITTF's, 15.25 cm high, 15.25 cm beyond each side
    /// line. The bounce is fitted to the 20 shipped flights' first bounces
    /// ([`crate::world::fit::fit_table_bounce`]: 0.942 +- 0.003 normal, 0.68 +- 0.01
    /// tangential; the group's contact model, pam_mujoco
    /// src/recompute_state_after_contact.cpp, has 0.92 and 0.73).
    pub fn recorded() -> Table {
        Table {
            x: [0.0375, 1.5625],
            y: [0.33, 3.07],
            surface: -0.455,
            restitution: 0.94,
            tangential: 0.68,
            net_height: 0.1525,
            net_overhang: 0.1525,
        }
    }

    /// The middle of the table in y, where the net stands.
    pub fn net_y(&self) -> f64 {
        0.5 * (self.y[0] + self.y[1])
    }

    fn over(&self, p: &[f64; 3]) -> bool {
        (self.x[0]..=self.x[1]).contains(&p[0]) && (self.y[0]..=self.y[1]).contains(&p[1])
    }
}

/// What ended a flight.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// The ball's centre crossed the net's plane below its top, within its width.
    Net,
    /// The ball reached the floor.
    Floor,
}

/// A bounce on the table.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounce {
    /// The time into the step (s).
    pub t: f64,
    /// The ball's centre at the contact.
    pub p: [f64; 3],
    /// The velocity before and after.
    pub v_in: [f64; 3],
    pub v_out: [f64; 3],
}

/// What happened during one step.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct StepEvents {
    /// The bounces on the table.
    pub bounces: [Option<Bounce>; 2],
    /// The flight ended (the state is where it ended, the velocity zero).
    pub stop: Option<Stop>,
}

/// The floor of the recorded set-up (m, z): pam_mujoco, models/template.xml, geom "floor".
pub const RECORDED_FLOOR: f64 = -1.2;

/// The ball, the table and the floor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct World {
    pub flight: Flight,
    pub table: Table,
    /// z of the floor (m).
    pub floor: f64,
    pub radius: f64,
    /// Runge-Kutta substeps per step.
    pub substeps: usize,
}

impl World {
    /// The ITTF ball over the recorded table, with the recorded flights' drag, 1 ms
    /// substeps for 10 ms steps.
    pub fn recorded() -> World {
        World {
            flight: Flight::with_drag_coefficient(RECORDED_DRAG_COEFFICIENT),
            table: Table::recorded(),
            floor: RECORDED_FLOOR,
            radius: BALL_RADIUS,
            substeps: 10,
        }
    }
}

/// Bisection steps that locate a contact within a substep (to 2^-50 of it).
const BISECTIONS: usize = 50;

impl World {
    /// Advances the ball by `dt`: `substeps` Runge-Kutta steps, each contact located within
    /// its substep by bisection. A bounce continues the flight from the surface with the
    /// reflected velocity; the net or the floor stop it there.
    pub fn step(&self, s: &mut BallState, dt: f64) -> StepEvents {
        let mut events = StepEvents::default();
        let h = dt / self.substeps.max(1) as f64;
        let mut elapsed = 0.0;
        let mut nb = 0;
        for _ in 0..self.substeps.max(1) {
            let mut left = h;
            // At most a few contacts per substep (a bounce, then the rest of the substep).
            for _ in 0..4 {
                if left <= 0.0 {
                    break;
                }
                let next = self.flight.rk4(s, left);
                match self.first_contact(s, &next, left) {
                    None => {
                        *s = next;
                        elapsed += left;
                        left = 0.0;
                    }
                    Some((tau, at, what)) => {
                        elapsed += tau;
                        left -= tau;
                        *s = at;
                        match what {
                            Contact::Table => {
                                let t = &self.table;
                                let v_in = s.v;
                                s.p[2] = t.surface + self.radius;
                                s.v = [
                                    t.tangential * s.v[0],
                                    t.tangential * s.v[1],
                                    -t.restitution * s.v[2],
                                ];
                                if nb < events.bounces.len() {
                                    events.bounces[nb] = Some(Bounce {
                                        t: elapsed,
                                        p: s.p,
                                        v_in,
                                        v_out: s.v,
                                    });
                                    nb += 1;
                                }
                            }
                            Contact::Net => {
                                s.v = [0.0; 3];
                                events.stop = Some(Stop::Net);
                                return events;
                            }
                            Contact::Floor => {
                                s.p[2] = self.floor + self.radius;
                                s.v = [0.0; 3];
                                events.stop = Some(Stop::Floor);
                                return events;
                            }
                        }
                    }
                }
            }
        }
        events
    }

    /// The earliest contact between `s` and `next` (one Runge-Kutta step of length `h`):
    /// its time, the state there and what it is. A crossing of the surface's plane counts
    /// only over the table, a crossing of the net's plane only below its top and within its
    /// width; otherwise the flight goes on past that point.
    fn first_contact(
        &self,
        s: &BallState,
        next: &BallState,
        h: f64,
    ) -> Option<(f64, BallState, Contact)> {
        let t = &self.table;
        let r = self.radius;
        let side = (s.p[1] - t.net_y()).signum();
        // Each contact's distance to go: a crossing from > 0 to <= 0 within the step.
        let gap = |b: &BallState, what: Contact| match what {
            Contact::Table => b.p[2] - r - t.surface,
            Contact::Floor => b.p[2] - r - self.floor,
            Contact::Net => side * (b.p[1] - t.net_y()),
        };
        let counts = |at: &BallState, what: Contact| match what {
            Contact::Table => t.over(&at.p),
            Contact::Floor => true,
            Contact::Net => {
                at.p[2] - r <= t.surface + t.net_height
                    && at.p[0] >= t.x[0] - t.net_overhang
                    && at.p[0] <= t.x[1] + t.net_overhang
            }
        };
        let mut found: Vec<(f64, BallState, Contact)> = Vec::new();
        for what in [Contact::Table, Contact::Net, Contact::Floor] {
            if gap(s, what) > 0.0 && gap(next, what) <= 0.0 {
                let (tau, at) = self.bisect(s, h, &|b| gap(b, what));
                if counts(&at, what) {
                    found.push((tau, at, what));
                }
            }
        }
        found.into_iter().min_by(|a, b| a.0.total_cmp(&b.0))
    }

    /// The step length in (0, h] at which `g` of the Runge-Kutta step from `s` reaches 0
    /// (g(s) > 0 >= g(step h)), and the state there.
    fn bisect(&self, s: &BallState, h: f64, g: &dyn Fn(&BallState) -> f64) -> (f64, BallState) {
        let (mut lo, mut hi) = (0.0, h);
        for _ in 0..BISECTIONS {
            let mid = 0.5 * (lo + hi);
            if g(&self.flight.rk4(s, mid)) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        (hi, self.flight.rk4(s, hi))
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Contact {
    Table,
    Net,
    Floor,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world(flight: Flight) -> World {
        World {
            flight,
            table: Table {
                x: [0.0, 1.525],
                y: [-1.37, 1.37],
                surface: 0.0,
                restitution: 0.9,
                tangential: 0.8,
                net_height: 0.1525,
                net_overhang: 0.1525,
            },
            floor: -0.76,
            radius: BALL_RADIUS,
            substeps: 10,
        }
    }

    fn no_drag() -> Flight {
        Flight {
            gravity: GRAVITY,
            drag: 0.0,
            lift: [0.0; 3],
        }
    }

    /// Without drag the flight is the parabola `p0 + v0 t - g t^2 / 2 e_z`, which the
    /// Runge-Kutta method integrates exactly (a polynomial of degree 2).
    #[test]
    fn without_drag_the_flight_is_the_closed_form_parabola() {
        let w = world(no_drag());
        let mut s = BallState {
            p: [0.7, 1.0, 0.3],
            v: [0.2, -4.0, 2.0],
        };
        let s0 = s;
        let dt = 0.01;
        for k in 1..=20 {
            let e = w.step(&mut s, dt);
            assert_eq!(e, StepEvents::default());
            let t = k as f64 * dt;
            for i in 0..3 {
                let g = if i == 2 { GRAVITY } else { 0.0 };
                let p = s0.p[i] + s0.v[i] * t - 0.5 * g * t * t;
                let v = s0.v[i] - g * t;
                assert!(
                    (s.p[i] - p).abs() < 1e-12,
                    "p[{i}] at {t}: {} against {p}",
                    s.p[i]
                );
                assert!((s.v[i] - v).abs() < 1e-12, "v[{i}] at {t}");
            }
        }
    }

    /// Falling from rest with drag: `v(t) = -v_t tanh(g t / v_t)` and `z(t) = z0 - (v_t^2 /
    /// g) ln cosh(g t / v_t)`, with the terminal speed `v_t = sqrt(g / k)`.
    #[test]
    fn a_fall_from_rest_with_drag_follows_the_closed_form() {
        let flight = Flight::with_drag_coefficient(SPHERE_DRAG_COEFFICIENT);
        let mut w = world(flight);
        w.floor = -1e6;
        w.table.x = [10.0, 11.0]; // not below the ball
        let mut s = BallState {
            p: [0.0, 5.0, 50.0],
            v: [0.0; 3],
        };
        let vt = (GRAVITY / flight.drag).sqrt();
        let dt = 0.01;
        for k in 1..=300 {
            w.step(&mut s, dt);
            let t = k as f64 * dt;
            let v = -vt * (GRAVITY * t / vt).tanh();
            let z = 50.0 - vt * vt / GRAVITY * (GRAVITY * t / vt).cosh().ln();
            assert!(
                (s.v[2] - v).abs() < 1e-9,
                "v at {t}: {} against {v}",
                s.v[2]
            );
            assert!(
                (s.p[2] - z).abs() < 1e-9,
                "z at {t}: {} against {z}",
                s.p[2]
            );
        }
        // After 3 s it is near its terminal speed of about 8.9 m/s.
        assert!(vt > 8.0 && vt < 10.0, "{vt}");
        assert!((s.v[2] + vt).abs() < 0.05 * vt);
    }

    /// Without gravity, drag alone: `v(t) = v0 / (1 + k v0 t)`, `x(t) = ln(1 + k v0 t) / k`.
    #[test]
    fn drag_alone_slows_the_ball_as_the_closed_form() {
        let flight = Flight {
            gravity: 0.0,
            drag: 0.13,
            lift: [0.0; 3],
        };
        let mut w = world(flight);
        w.table.x = [10.0, 11.0];
        let mut s = BallState {
            p: [0.0, 3.0, 1.0],
            v: [0.0, -20.0, 0.0],
        };
        let (k, v0) = (0.13, 20.0);
        for step in 1..=50 {
            w.step(&mut s, 0.01);
            let t = step as f64 * 0.01;
            let v = v0 / (1.0 + k * v0 * t);
            let y = 3.0 - (1.0 + k * v0 * t).ln() / k;
            assert!(
                (s.v[1] + v).abs() < 1e-9 && (s.p[1] - y).abs() < 1e-9,
                "at {t}"
            );
        }
    }

    /// A ball dropped onto the table without drag lands at `t = sqrt(2 h / g)`, at the
    /// surface, and rises to `e^2 h`; its horizontal velocity is scaled by the tangential
    /// factor.
    #[test]
    fn a_bounce_happens_at_the_surface_at_the_closed_form_time() {
        let w = world(no_drag());
        let h = 0.3;
        let mut s = BallState {
            p: [0.7, 0.5, BALL_RADIUS + h],
            v: [0.0, -1.0, 0.0],
        };
        let t_hit = (2.0 * h / GRAVITY).sqrt();
        let dt = 0.01;
        let mut t = 0.0;
        let mut bounce = None;
        let mut apex: f64 = 0.0;
        for _ in 0..60 {
            let e = w.step(&mut s, dt);
            if let Some(b) = e.bounces[0] {
                assert!(bounce.is_none(), "one bounce");
                assert!(
                    (b.v_in[2] + (2.0 * GRAVITY * h).sqrt()).abs() < 1e-9,
                    "{b:?}"
                );
                assert_eq!(b.v_out[2], -0.9 * b.v_in[2]);
                bounce = Some((t + b.t, b.p));
            }
            assert!(e.stop.is_none());
            t += dt;
            if bounce.is_some() {
                apex = apex.max(s.p[2] - BALL_RADIUS);
            }
        }
        let (tb, p) = bounce.expect("a bounce");
        assert!((tb - t_hit).abs() < 1e-12, "{tb} against {t_hit}");
        assert!((p[2] - BALL_RADIUS).abs() < 1e-15);
        assert!((p[1] - (0.5 - t_hit)).abs() < 1e-12);
        assert!((s.v[1] + 0.8).abs() < 1e-12, "tangential {}", s.v[1]);
        // The apex is reached between samples: within a step's worth of the parabola's top.
        let top = 0.9f64.powi(2) * h;
        assert!(
            apex <= top + 1e-12 && apex > top - 0.5 * GRAVITY * dt * dt,
            "{apex} against {top}"
        );
    }

    /// A ball that crosses the surface's plane beside the table falls to the floor; one
    /// that meets the net below its top stops there; one that passes above it flies on.
    #[test]
    fn beside_the_table_to_the_floor_and_into_the_net_or_over_it() {
        let w = world(no_drag());
        let mut s = BallState {
            p: [2.0, 0.5, 0.2],
            v: [0.0; 3],
        };
        let mut stop = None;
        for _ in 0..100 {
            let e = w.step(&mut s, 0.01);
            assert!(e.bounces[0].is_none());
            if e.stop.is_some() {
                stop = e.stop;
                break;
            }
        }
        assert_eq!(stop, Some(Stop::Floor));
        assert!((s.p[2] - (w.floor + BALL_RADIUS)).abs() < 1e-12);
        // Low and fast at the net: stopped at its plane.
        let mut low = BallState {
            p: [0.7, 1.0, 0.1],
            v: [0.0, -10.0, 0.0],
        };
        let mut stop = None;
        for _ in 0..20 {
            if let Some(st) = w.step(&mut low, 0.01).stop {
                stop = Some(st);
                break;
            }
        }
        assert_eq!(stop, Some(Stop::Net));
        assert!(low.p[1].abs() < 1e-12);
        // High: over the net and on.
        let mut high = BallState {
            p: [0.7, 1.0, 0.5],
            v: [0.0, -10.0, 0.0],
        };
        for _ in 0..15 {
            assert!(w.step(&mut high, 0.01).stop.is_none());
        }
        assert!(high.p[1] < 0.0);
    }

    /// Lift alone (no gravity, no drag) is perpendicular to the flight: the speed stays,
    /// and with the spin axis perpendicular to the velocity the ball turns on a circle of
    /// radius `1 / |c|` (`|v|^2 |c| = |v|^2 / R`).
    #[test]
    fn lift_alone_turns_the_ball_on_a_circle_at_constant_speed() {
        let flight = Flight {
            gravity: 0.0,
            drag: 0.0,
            lift: [0.5, 0.0, 0.0],
        };
        let mut s = BallState {
            p: [0.0, 0.0, 0.0],
            v: [0.0, -4.0, 0.0],
        };
        // The centre: at distance R = 2 m along the lift at the start, c x v = (0, 0, -2).
        let centre = [0.0, 0.0, -2.0];
        for _ in 0..300 {
            s = flight.rk4(&s, 0.001);
            let speed = (s.v[1] * s.v[1] + s.v[2] * s.v[2]).sqrt();
            let r = ((s.p[1] - centre[1]).powi(2) + (s.p[2] - centre[2]).powi(2)).sqrt();
            assert!(
                (speed - 4.0).abs() < 1e-9 && (r - 2.0).abs() < 1e-9,
                "{speed} {r}"
            );
        }
    }

    /// With drag the mechanical energy falls at every step, and the ITTF ball's k is
    /// rho C_d pi r^2 / (2 m), about 0.11 /m.
    #[test]
    fn drag_only_takes_energy_and_its_coefficient_round_trips() {
        let flight = Flight::with_drag_coefficient(SPHERE_DRAG_COEFFICIENT);
        assert!((flight.drag - 0.1318).abs() < 1e-3, "{}", flight.drag);
        assert!((flight.drag_coefficient() - SPHERE_DRAG_COEFFICIENT).abs() < 1e-12);
        let mut w = world(flight);
        w.table.x = [10.0, 11.0];
        w.floor = -1e6;
        let energy = |s: &BallState| {
            0.5 * (s.v[0] * s.v[0] + s.v[1] * s.v[1] + s.v[2] * s.v[2]) + GRAVITY * s.p[2]
        };
        let mut s = BallState {
            p: [0.0, 3.0, 0.2],
            v: [0.3, -6.0, 3.0],
        };
        let mut e0 = energy(&s);
        for _ in 0..100 {
            w.step(&mut s, 0.01);
            let e = energy(&s);
            assert!(e < e0);
            e0 = e;
        }
    }
}
