//! The racket's contact with the ball and the rebound of thesis Eq. 4.5.
//!
//! The racket is a disc (its centre and face normal from [`super::kinematics`]). Within one
//! step both the ball and the racket's centre are taken to move on straight lines between
//! their states at the step's ends (over 10 ms gravity bends the ball's path by 0.5 mm), the
//! normal fixed at the normalised mean of the two; the contact is the first instant at
//! which the ball's surface reaches the face from the side it came from, with its centre
//! within the disc. Solving for that instant, rather than testing the step's ends, finds a
//! ball that crosses the racket within a step at any speed (no tunnelling).

use super::ball::BallState;
use super::kinematics::Racket;

/// The racket's disc radius (m): a regulation blade is about 15 cm wide (the ITTF sets no
/// size); the thesis's model gives none.
pub const RACKET_RADIUS: f64 = 0.075;
/// The racket's restitution `epsilon_R` of Eq. 4.5: 0.78, the value of the group's contact
/// model (intelligent-soft-robots/pam_mujoco, src/recompute_state_after_contact.cpp).
pub const RACKET_RESTITUTION: f64 = 0.78;

fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn lerp(a: &[f64; 3], b: &[f64; 3], t: f64) -> [f64; 3] {
    std::array::from_fn(|i| a[i] + t * (b[i] - a[i]))
}

/// Eq. 4.5: `b_out - x_r = epsilon_R (-b_in + x_r)` along the racket's normal `n` (unit),
/// with `x_r` the racket's velocity there; the tangential velocity is kept (no spin).
pub fn rebound(v_in: &[f64; 3], racket_v: &[f64; 3], n: &[f64; 3], restitution: f64) -> [f64; 3] {
    let (vn, rn) = (dot(v_in, n), dot(racket_v, n));
    let out_n = rn + restitution * (rn - vn);
    std::array::from_fn(|i| v_in[i] + (out_n - vn) * n[i])
}

/// A contact within a step: the fraction of the step at which it happens, the ball's
/// centre and the racket's state there (velocity the step's mean, normal as used).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RacketContact {
    pub fraction: f64,
    pub ball: [f64; 3],
    pub racket: Racket,
}

/// The first contact of a ball of radius `ball_radius` moving from `b0` to `b1` with a disc
/// racket of radius `radius` moving from `r0` to `r1` over a step of `dt`, if any.
pub fn contact(
    b0: &BallState,
    b1: &BallState,
    r0: &Racket,
    r1: &Racket,
    dt: f64,
    ball_radius: f64,
    radius: f64,
) -> Option<RacketContact> {
    let sum: [f64; 3] = std::array::from_fn(|i| r0.n[i] + r1.n[i]);
    let len = dot(&sum, &sum).sqrt();
    if len < 1e-9 {
        return None;
    }
    let n: [f64; 3] = std::array::from_fn(|i| sum[i] / len);
    let rel = |t: f64| -> [f64; 3] {
        let (b, c) = (lerp(&b0.p, &b1.p, t), lerp(&r0.p, &r1.p, t));
        std::array::from_fn(|i| b[i] - c[i])
    };
    let (d0, d1) = (dot(&rel(0.0), &n), dot(&rel(1.0), &n));
    // The side the ball comes from; contact where its surface reaches the face.
    let side = if d0 >= 0.0 { 1.0 } else { -1.0 };
    let (s0, s1) = (side * d0, side * d1);
    let t = if s0 <= ball_radius {
        // Touching at the start: a contact only if the two approach.
        if s1 >= s0 {
            return None;
        }
        0.0
    } else if s1 <= ball_radius {
        (s0 - ball_radius) / (s0 - s1)
    } else {
        return None;
    };
    let r = rel(t);
    let along = dot(&r, &n);
    let in_plane: [f64; 3] = std::array::from_fn(|i| r[i] - along * n[i]);
    if dot(&in_plane, &in_plane).sqrt() > radius {
        return None;
    }
    let v: [f64; 3] = std::array::from_fn(|i| (r1.p[i] - r0.p[i]) / dt);
    Some(RacketContact {
        fraction: t,
        ball: lerp(&b0.p, &b1.p, t),
        racket: Racket {
            p: lerp(&r0.p, &r1.p, t),
            v,
            n,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn norm(v: &[f64; 3]) -> f64 {
        dot(v, v).sqrt()
    }

    /// A still racket: the normal velocity reversed and scaled by epsilon_R, the tangential
    /// kept; a racket moving into the ball adds (1 + epsilon_R) times its normal speed.
    #[test]
    fn the_rebound_is_eq_4_5() {
        let n = [0.0, 1.0, 0.0];
        let out = rebound(&[0.3, -4.0, 1.0], &[0.0; 3], &n, 0.78);
        assert!((out[1] - 0.78 * 4.0).abs() < 1e-12 && out[0] == 0.3 && out[2] == 1.0);
        let out = rebound(&[0.3, -4.0, 1.0], &[0.5, 2.0, 0.0], &n, 0.78);
        assert!((out[1] - (2.0 + 0.78 * 6.0)).abs() < 1e-12, "{out:?}");
        assert_eq!((out[0], out[2]), (0.3, 1.0));
    }

    /// In the racket's frame a rebound never adds speed (energy), and the ball's momentum
    /// changes only along the normal, by (1 + epsilon_R) times its approach.
    #[test]
    fn the_rebound_takes_energy_in_the_rackets_frame_and_pushes_along_the_normal() {
        let mut rng = Rng::new(3);
        for _ in 0..200 {
            let v: [f64; 3] = std::array::from_fn(|_| 20.0 * rng.uniform() - 10.0);
            let rv: [f64; 3] = std::array::from_fn(|_| 10.0 * rng.uniform() - 5.0);
            let raw: [f64; 3] = std::array::from_fn(|_| rng.normal());
            let n: [f64; 3] = std::array::from_fn(|i| raw[i] / norm(&raw));
            let eps = rng.uniform();
            let out = rebound(&v, &rv, &n, eps);
            let rel_in: [f64; 3] = std::array::from_fn(|i| v[i] - rv[i]);
            let rel_out: [f64; 3] = std::array::from_fn(|i| out[i] - rv[i]);
            assert!(norm(&rel_out) <= norm(&rel_in) + 1e-12);
            let dv: [f64; 3] = std::array::from_fn(|i| out[i] - v[i]);
            let along = dot(&dv, &n);
            let perp: [f64; 3] = std::array::from_fn(|i| dv[i] - along * n[i]);
            assert!(norm(&perp) < 1e-12);
            assert!((along + (1.0 + eps) * dot(&rel_in, &n)).abs() < 1e-12);
        }
    }

    fn racket_at(p: [f64; 3]) -> Racket {
        Racket {
            p,
            v: [0.0; 3],
            n: [0.0, 1.0, 0.0],
        }
    }

    /// A ball at 20 m/s relative to the racket crosses its plane within one 10 ms step (20
    /// cm, from 10 cm before to 10 cm behind): the step's ends see it on either side, never
    /// touching; the contact is found at the instant its surface reaches the face. Beside
    /// the disc, or moving away, there is none.
    #[test]
    fn a_fast_ball_does_not_tunnel_and_a_ball_beside_the_disc_misses() {
        let r = 0.02;
        let still = racket_at([0.0, 0.0, 0.0]);
        let b0 = BallState {
            p: [0.01, 0.1, 0.02],
            v: [0.0, -20.0, 0.0],
        };
        let b1 = BallState {
            p: [0.01, -0.1, 0.02],
            ..b0
        };
        let c = contact(&b0, &b1, &still, &still, 0.01, r, RACKET_RADIUS).expect("a contact");
        // The surface reaches the face when the centre is 2 cm in front: 8 of 20 cm.
        assert!((c.fraction - 0.4).abs() < 1e-12, "{c:?}");
        assert!((c.ball[1] - r).abs() < 1e-12);
        // The racket moving at 10 m/s into a ball at 10 m/s, 20 cm apart at the start: the
        // surfaces meet after 18 of the 20 cm of closing.
        let ball_slow = BallState {
            p: [0.01, 0.0, 0.02],
            ..b0
        };
        let (m0, m1) = (racket_at([0.0, -0.1, 0.0]), racket_at([0.0, 0.0, 0.0]));
        let b_start = BallState {
            p: [0.01, 0.1, 0.02],
            ..b0
        };
        let c = contact(&b_start, &ball_slow, &m0, &m1, 0.01, r, RACKET_RADIUS).unwrap();
        assert!((c.fraction - 0.9).abs() < 1e-12, "{c:?}");
        assert!((c.racket.v[1] - 10.0).abs() < 1e-12);
        // 8 cm beside the centre: outside the 7.5 cm disc.
        let side = |b: &BallState| BallState {
            p: [b.p[0] + 0.07, b.p[1], b.p[2]],
            ..*b
        };
        assert!(contact(
            &side(&b0),
            &side(&b1),
            &still,
            &still,
            0.01,
            r,
            RACKET_RADIUS
        )
        .is_none());
        // Moving away from the face it touches: none.
        let touching = BallState {
            p: [0.0, 0.015, 0.0],
            v: [0.0, 1.0, 0.0],
        };
        let away = BallState {
            p: [0.0, 0.025, 0.0],
            ..touching
        };
        assert!(contact(&touching, &away, &still, &still, 0.01, r, RACKET_RADIUS).is_none());
        // Passing in front without reaching the face: none.
        let pass0 = BallState {
            p: [-0.3, 0.05, 0.0],
            v: [30.0, 0.0, 0.0],
        };
        let pass1 = BallState {
            p: [0.3, 0.05, 0.0],
            ..pass0
        };
        assert!(contact(&pass0, &pass1, &still, &still, 0.01, r, RACKET_RADIUS).is_none());
    }
}
