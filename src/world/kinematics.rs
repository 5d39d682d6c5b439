//! Forward kinematics of the 4-joint arm to its racket (thesis Fig. 2.4b: two rotational
//! joints at the base, two at the elbow), in the table frame of the recorded flights.
//!
//! The chain is the one of the group's public MuJoCo model of the arm
//! (intelligent-soft-robots/pam_mujoco, models/pamy.xml and
//! models/robot_templates/pamy1/body_template.xml): joint 0 turns the arm about the base's
//! vertical axis; joint 1 (the shoulder) tilts it about the turned y axis, 0.075 m above the
//! base; joint 2 (the elbow) about the same direction, 0.48 m above the base when the arm is
//! upright; joint 3 turns the forearm (and the racket) about its own axis. At q = 0 the arm
//! stands upright; positive q1 and q2 tilt it towards the turned +x. The racket's centre is
//! where that model places the racket (0.19 m beyond the elbow along the forearm, offset
//! -0.075 m in x and 0.016 m in y of the forearm's frame); its face normal is the forearm
//! frame's y axis (the model's racket plate is in that frame's x-z plane). The base stands
//! where pamy.xml, the group's single-robot scene with the recordings' table, puts it:
//! (0.435, 0.1175, -0.0025), not turned.

/// A 3x3 rotation, row-major.
type Mat3 = [[f64; 3]; 3];

fn mul(a: &Mat3, b: &Mat3) -> Mat3 {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
}

fn apply(a: &Mat3, v: &[f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| (0..3).map(|k| a[i][k] * v[k]).sum())
}

fn rot_z(t: f64) -> Mat3 {
    let (s, c) = t.sin_cos();
    [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
}

fn rot_y(t: f64) -> Mat3 {
    let (s, c) = t.sin_cos();
    [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
}

fn add(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn sub(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The arm's geometry (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arm {
    /// Where joint 0's axis meets the base, in the table frame.
    pub base: [f64; 3],
    /// The shoulder's (joint 1's) height above the base.
    pub shoulder: f64,
    /// The elbow's (joint 2's) height above the base with the arm upright.
    pub elbow: f64,
    /// The racket's centre relative to the elbow, in the forearm's frame.
    pub racket: [f64; 3],
}

/// The racket at one instant: centre, its velocity and the face normal (unit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Racket {
    pub p: [f64; 3],
    pub v: [f64; 3],
    pub n: [f64; 3],
}

impl Arm {
    /// The arm of the thesis (the group's pamy1 model, placed as in its pamy.xml scene).
    pub fn pamy1() -> Arm {
        Arm {
            base: [0.435, 0.1175, -0.0025],
            shoulder: 0.075,
            elbow: 0.48,
            racket: [-0.075, 0.016, 0.615 - 0.425],
        }
    }

    /// The racket for joint angles `q` (rad) and velocities `dq` (rad/s). The velocity is the
    /// geometric Jacobian's, `sum_i dq_i w_i x (p - a_i)` with each joint's world axis `w_i`
    /// through a point `a_i` on it.
    pub fn racket(&self, q: &[f64; 4], dq: &[f64; 4]) -> Racket {
        let r0 = rot_z(q[0]);
        let r1 = mul(&r0, &rot_y(q[1]));
        let r2 = mul(&r1, &rot_y(q[2]));
        let r3 = mul(&r2, &rot_z(q[3]));
        let shoulder = add(&self.base, &[0.0, 0.0, self.shoulder]);
        let elbow = add(
            &shoulder,
            &apply(&r1, &[0.0, 0.0, self.elbow - self.shoulder]),
        );
        let p = add(&elbow, &apply(&r3, &self.racket));
        let n = apply(&r3, &[0.0, 1.0, 0.0]);
        let axes = [
            ([0.0, 0.0, 1.0], self.base),
            (apply(&r0, &[0.0, 1.0, 0.0]), shoulder),
            (apply(&r1, &[0.0, 1.0, 0.0]), elbow),
            (apply(&r2, &[0.0, 0.0, 1.0]), elbow),
        ];
        let mut v = [0.0; 3];
        for (i, (w, a)) in axes.iter().enumerate() {
            let u = cross(w, &sub(&p, a));
            for k in 0..3 {
                v[k] += dq[i] * u[k];
            }
        }
        Racket { p, v, n }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use std::f64::consts::FRAC_PI_2;

    fn close(a: &[f64; 3], b: &[f64; 3], tol: f64) -> bool {
        (0..3).all(|i| (a[i] - b[i]).abs() <= tol)
    }

    /// Poses computed by hand from the chain's numbers.
    #[test]
    fn hand_computed_poses() {
        let arm = Arm::pamy1();
        let b = arm.base;
        let at = |q: [f64; 4]| arm.racket(&q, &[0.0; 4]);
        // Upright: 0.67 m above the base, offset (-0.075, 0.016), facing +y.
        let r = at([0.0; 4]);
        assert!(
            close(&r.p, &add(&b, &[-0.075, 0.016, 0.67]), 1e-12),
            "{r:?}"
        );
        assert!(close(&r.n, &[0.0, 1.0, 0.0], 1e-12));
        // Joint 0 at 90 deg: (x, y) -> (-y, x).
        let r = at([FRAC_PI_2, 0.0, 0.0, 0.0]);
        assert!(
            close(&r.p, &add(&b, &[-0.016, -0.075, 0.67]), 1e-12),
            "{r:?}"
        );
        assert!(close(&r.n, &[-1.0, 0.0, 0.0], 1e-12));
        // The shoulder at 90 deg: the arm horizontal towards +x, (x, z) -> (z, -x) about
        // the shoulder: the elbow 0.405 m and the racket 0.595 m out, 0.075 m up.
        let r = at([0.0, FRAC_PI_2, 0.0, 0.0]);
        assert!(
            close(&r.p, &add(&b, &[0.595, 0.016, 0.075 + 0.075]), 1e-12),
            "{r:?}"
        );
        // The elbow at 90 deg: the forearm horizontal from 0.48 m up.
        let r = at([0.0, 0.0, FRAC_PI_2, 0.0]);
        assert!(
            close(&r.p, &add(&b, &[0.19, 0.016, 0.48 + 0.075]), 1e-12),
            "{r:?}"
        );
        // The forearm turned 90 deg: the offset (-0.075, 0.016) -> (-0.016, -0.075), and the
        // face turned to -x.
        let r = at([0.0, 0.0, 0.0, FRAC_PI_2]);
        assert!(
            close(&r.p, &add(&b, &[-0.016, -0.075, 0.67]), 1e-12),
            "{r:?}"
        );
        assert!(close(&r.n, &[-1.0, 0.0, 0.0], 1e-12));
    }

    /// At random poses: the velocity is the central difference of the position along `dq`,
    /// the normal stays a unit vector, and the racket stays within the arm's reach of the
    /// shoulder.
    #[test]
    fn the_velocity_is_the_derivative_of_the_position() {
        let arm = Arm::pamy1();
        let mut rng = Rng::new(11);
        for _ in 0..50 {
            let q: [f64; 4] = std::array::from_fn(|_| 3.0 * rng.uniform() - 1.5);
            let dq: [f64; 4] = std::array::from_fn(|_| 20.0 * rng.uniform() - 10.0);
            let r = arm.racket(&q, &dq);
            let h = 1e-6;
            let plus = arm.racket(&std::array::from_fn(|i| q[i] + h * dq[i]), &[0.0; 4]);
            let minus = arm.racket(&std::array::from_fn(|i| q[i] - h * dq[i]), &[0.0; 4]);
            let fd: [f64; 3] = std::array::from_fn(|k| (plus.p[k] - minus.p[k]) / (2.0 * h));
            assert!(close(&r.v, &fd, 1e-6), "{:?} against {fd:?}", r.v);
            let norm = (r.n[0] * r.n[0] + r.n[1] * r.n[1] + r.n[2] * r.n[2]).sqrt();
            assert!((norm - 1.0).abs() < 1e-12);
            // Distance from the shoulder to the racket: at most the upper arm and the
            // racket's offset from the elbow.
            let shoulder = add(&arm.base, &[0.0, 0.0, arm.shoulder]);
            let d = sub(&r.p, &shoulder);
            let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            assert!(len <= 0.405 + (0.075f64.powi(2) + 0.016f64.powi(2) + 0.19f64.powi(2)).sqrt());
        }
    }

    /// The placement against real data: over the joints' +-85 deg (a 25-step grid, the
    /// forearm not turned), the racket's centre comes within 10 cm (a racket's half-width)
    /// of the recorded paths of 17 of the 20 shipped flights and within 20 cm of every one.
    /// The balls pass at the edge of the arm's reach, 0.6 m from the base's axis.
    #[test]
    fn the_recorded_balls_pass_within_the_rackets_reach() {
        let arm = Arm::pamy1();
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/ball-flights");
        let lim = 85f64.to_radians();
        let g = 24;
        let grid = |k: usize| -lim + 2.0 * lim * k as f64 / g as f64;
        let mut poses = Vec::new();
        for a in 0..=g {
            for b in 0..=g {
                for c in 0..=g {
                    poses.push(arm.racket(&[grid(a), grid(b), grid(c), 0.0], &[0.0; 4]).p);
                }
            }
        }
        let (mut near, mut n) = (0, 0);
        for (path, f) in crate::world::flights::read_flight_dir(&dir).unwrap() {
            let closest = poses
                .iter()
                .flat_map(|p| f.states.iter().map(move |s| sub(&s.p, p)))
                .map(|d| (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt())
                .fold(f64::INFINITY, f64::min);
            assert!(closest < 0.2, "{path:?}: {closest}");
            near += usize::from(closest < 0.1);
            n += 1;
        }
        assert_eq!(n, 20);
        assert!(near >= 17, "{near} of 20 within 10 cm");
    }
}
