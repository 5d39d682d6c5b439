//! `pam-sim2`: a second simulator of the 4-joint, 8-muscle PAM arm, written apart from pam's
//! own plant (no shared code, other equations for the base and every effect) so that pam's
//! diagnosis can be tested on data whose physics it does not contain. It writes a recording in
//! pam's time-series contract as CSV.
//!
//! ```text
//! pam-sim2 --seed S [--arm-seed A] [--duration 120] [--rate 100]
//!     [--hidden EFFECT[=STRENGTH],...] [--nominal-arm] [--excite mixed|holds|step] -o FILE.csv
//! ```
//!
//! `--seed` draws the arm, the excitation and the sensor noise; `--arm-seed` (default: the
//! seed) draws the arm and its effects' parameters alone, so that two recordings of one robot
//! can differ only in excitation and noise (train `--seed 1`, test `--seed 101 --arm-seed 1`).
//!
//! Output: `#` comment lines (seed, rate, excitation, the strength of every hidden effect, every
//! drawn parameter), then `t,q_0..q_3,p_0..p_7,p_des_0..p_des_7`, one row per control step;
//! angles in rad, pressures in bar gauge, `p_des` the command applied from its row until the
//! next. Same flags, same bytes. Exit 0 ok, 1 failure (I/O), 2 usage.
//!
//! Sources: "thesis" is /work/shared/thesis (ch. 2 and 3.1), "geometry" the group's public
//! MuJoCo model summarised in shared/notes/robot-geometry.md; everything else is marked
//! "plausible, chosen". Nominal values are given; "±x %" is the per-seed draw
//! (`nominal (1 + x U(-1, 1))`, switched off by `--nominal-arm`).
//!
//! # Base arm (always on)
//!
//! Muscles `2j` (agonist: shortens as `q_j` grows) and `2j+1` act on joint `j` through a pulley
//! of radius `r_j` = 0.037 m ±20 % (geometry). Muscle `i` has rest length `L_i` = 1 m (joint 0)
//! or 0.6 m (thesis) ±10 % and pretension contraction `k0_i` = 0.05 ±30 % at q = 0 (plausible,
//! chosen). Its contraction and shortening speed are `k = k0 ± r q / L`, `v = ± r dq/dt`.
//!
//! * **Valve and pneumatics** (per muscle; pam's plant uses a first-order lag with a rate
//!   limit and no coupling to the mechanics). The FPGA's pressure regulator opens the
//!   proportional valve by `u = clamp(K (p_cmd - p), -1, 1)`, `K` = 2.5 /bar ±30 %. The
//!   orifice flow follows an ISO 6358-style law with critical ratio b = 0.45:
//!   `phi(r) = 1` for `r <= b`, `sqrt(1 - ((r - b)/(1 - b))^2)` above, 0 at `r >= 1`.
//!   Filling (u > 0) from the supply `P_s` (6 bar gauge, plausible): `Q = u R_f (P_s/P_s0)
//!   phi(P/P_s)`; venting (u < 0) to the atmosphere: `Q = u R_v (P / 4.013 bar) phi(P_atm/P)`,
//!   with `P` absolute, `R_f` = 11 bar/s (1 m muscles) or 13 bar/s ±20 %, `R_v` = 1.6 `R_f`
//!   ±20 % (venting is faster than filling, and slows near atmospheric pressure). The volume
//!   grows with contraction, `V = V0 (1 + 1.5 k)` (plausible, chosen), so
//!   `dp/dt = Q (1 + 1.5 k0)/(1 + 1.5 k) - 1.2 P 1.5 (dk/dt)/(1 + 1.5 k)` (polytropic
//!   exponent 1.2): a fast contraction makes the pressure dip. `p >= 0`. The rates are chosen
//!   so that a 0 -> 3 bar step settles in about 200-300 ms (thesis Fig. 2.4a: 250 ms).
//! * **Force law** (an empirical surface in pressure and contraction; pam uses Chou-Hannaford
//!   with the Tondu-Lopez correction): `F = A p (1 - k / k_max(p)) + k_lock min(k, 0)^2`, with
//!   the pressure-dependent free contraction `k_max(p) = k_inf (1 - exp(-p / p_k))`:
//!   `A` = 2.0e-3 m^2 (1200 N at 6 bar, thesis), drawn ±20 % per pair and ±8 % per muscle;
//!   `k_inf` = 0.25 ±20 % (Festo: 25 % contraction at most); `p_k` = 1 bar ±30 % (plausible,
//!   chosen: a muscle at low pressure contracts little); `k_lock` = 3e5 N ±30 %: the locked
//!   braid of a stretched muscle stiffens quadratically, so the stretched antagonist stops
//!   ballistic motions (thesis 2.2.3).
//! * **Force-velocity** (pam: Hill's hyperbola, Eq. 2.1): `F (1 - c tanh(v / v0))`,
//!   `c` = 0.25 ±30 %, `v0` = 0.8 m/s ±30 % (plausible, chosen): less tension while
//!   shortening, more while lengthening. The tendon carries `max(F, 0)`.
//! * **Joints**: torque `tau_j = r_j (F_2j - F_2j+1) - b_j dq_j` with viscous damping
//!   `b` = [0.02, 0.025, 0.03, 0.02] N m s/rad ±30 % (plausible, chosen). Joint 0 (base,
//!   horizontal) and joint 3 (about the forearm axis, turning the racket) are single rigid
//!   bodies, `I_0` = 0.045 kg m^2 ±30 %, `I_3` = 0.008 kg m^2 ±30 % (plausible, chosen for the
//!   < 700 g arm, thesis 2.2.1). Joints 1-2 are a coupled planar two-link arm under gravity
//!   (q = 0 upright; pam: decoupled joints with `m g l sin q`): upper link of length
//!   `l1` = 0.405 m (geometry: 0.48 - 0.075 m), mass `m1` = 0.20 kg ±30 % at `d1` = 0.16 m
//!   ±20 %; forearm `m2` = 0.25 kg ±30 % at `d2` = 0.12 m ±20 %, an end mass (racket mount,
//!   joint 3's parts) `me` = 0.12 kg ±30 % at `le` = 0.45 m ±20 %; rods of 0.29 and 0.15 m for
//!   the links' own inertia. With `M2 = m2 + me`, `a = m2 d2 + me le`,
//!   `J2 = m2 0.15^2/12 + m2 d2^2 + me le^2`, `J1 = m1 0.29^2/12 + m1 d1^2`:
//!   `M11 = J1 + M2 l1^2 + J2 + 2 a l1 cos q2`, `M12 = J2 + a l1 cos q2`, `M22 = J2`,
//!   Coriolis `h1 = -a l1 sin q2 (2 dq1 dq2 + dq2^2)`, `h2 = a l1 sin q2 dq1^2`, gravity
//!   `g1 = g ((m1 d1 + M2 l1) sin q1 + a sin(q1 + q2))`, `g2 = g a sin(q1 + q2)`, and
//!   `M ddq = tau + g - h`. With these values joint 2's inertia is about 0.03 kg m^2, and a
//!   3 bar / 0 bar pair at rest gives about 17 N m, about 600 rad/s^2 (35 000 deg/s^2) before
//!   the force-velocity law and the stretched antagonist brake it (thesis: up to 28 000).
//! * **End stops** (pam: a stiff linear stop): a Hunt-Crossley contact beyond |q| = 1.5 rad
//!   (geometry: ±85 deg), `tau = -sgn(q) max(0, 3000 d^1.5 (1 + 0.8 sgn(q) dq))`,
//!   `d = |q| - 1.5` (plausible, chosen).
//! * **Sensors**: incremental encoders of 0.05 deg per count (thesis: 0.036-0.07 deg; pam uses
//!   0.036) that truncate, `q_m = res floor(q / res + phase_j)`, with a phase U(0, 1) per joint
//!   (0.5 nominal); pressure sensors with Gaussian noise of 0.008 bar and a 12-bit ADC over
//!   10 bar (plausible, chosen; pam has noise only).
//!
//! Integration: a fixed step of 0.2 ms on the grid `k 0.2 ms`, independent of the control
//! rate; a control instant that falls inside a step splits it. Pneumatics, forces and internal
//! states are explicit in the state at the step's start; the joints take a semi-implicit
//! Euler step whose damping slopes (viscous, friction, end stop) are treated implicitly.
//! The arm starts at rest, q = 0, pressures at the first command, and runs 2 s under it before
//! the first row.
//!
//! # Hidden effects (off unless named; STRENGTH 0-10, default 1, multiplies the named quantity)
//!
//! * `delay`: a transport delay `d` of the valve command, U(15, 25) ms per seed (20 ms
//!   nominal; thesis: the joint reacts about 2 control steps after a command), times the
//!   strength. The valve sees the mean of the held command over `[t - d, t + h - d]`, so any
//!   delay off the control and integration grids acts exactly (pam: the newest command at
//!   least `delay_ms` old).
//! * `sensor_delay`: encoder latency U(4, 9) ms (6.5 nominal) times the strength: the encoder
//!   reads the angle at `t - d_s`, interpolated between integration steps (pam: none).
//! * `hysteresis`: Bouc-Wen braid friction per muscle (pam: Dahl). With `x` the shortening
//!   displacement, `dz/dt = (v - beta |v| |z|^n sgn z - (1 - beta) v |z|^n) / x0`, and the
//!   tension loses `s h A p z`: `h` = 0.015 ±30 %, `x0` = 1 mm ±30 %, shape `beta` U(0.5, 0.9)
//!   and `n` U(1, 2) per muscle (plausible, chosen; thesis 2.2.3: hysteresis from friction
//!   between the braided strands). Strength multiplies `h`.
//! * `friction`: Stribeck-Coulomb joint friction with a smooth sign (pam: Karnopp
//!   stick-slip), `tau_f = -s (tc + (ts - tc) exp(-(dq/vs)^2)) tanh(dq / 0.015 rad/s)`,
//!   `tc` = [0.03, 0.05, 0.18, 0.14] N m ±30 % (joints 2 and 3 larger: cables run through the
//!   arm, thesis Fig. 2.10), `ts` = tc U(1.3, 1.7), `vs` = 0.1 rad/s ±30 %.
//! * `thermal`: a rubber temperature per muscle heated by the air flow through its port and
//!   cooling to ambient, `dT/dt = eta |Q| - T / tau_T`, `eta` = 0.2 K/bar ±30 %,
//!   `tau_T` = 40 s ±30 %; warm rubber is softer and contracts further,
//!   `k_inf (1 + s c_T T)`, `c_T` = 0.01 /K ±30 % (plausible, chosen; thesis 2.2.3 and 3.1:
//!   time-varying behaviour, unobserved temperature; pam: warm rubber pulls less, heated by
//!   pneumatic work). Strength multiplies `c_T`.
//! * `slack`: tendon play as a dead zone of tendon length (pam: play taken up at a fixed free
//!   speed). The muscle's free end `y` (its shortening displacement) is a state; the tendon
//!   pulls `k_t max(0, y - y_joint - s delta)` (`k_t` = 6e5 N/m, a 2 mm Dyneema tendon of
//!   about 0.5 m; `delta` = 1.5 mm ±30 %) and the massless end obeys
//!   `s c_r dy/dt = F(p, k0 + y/L, v) - tendon`, `c_r` = 40 N s/m ±30 % (the rubber's internal
//!   viscosity), integrated implicitly. The free end takes up the play at the speed `F / c_r`,
//!   so a muscle that pulls little (low pressure, near its full contraction) cannot follow a
//!   joint moving towards it: its tendon goes slack there first and carries nothing until the
//!   play is taken up. While taut the tendon carries `F - s c_r dy/dt` (the viscosity resists
//!   the shortening), and the play shifts the working contraction by `s delta / L`.
//! * `crosstalk`: supply droop with the total fill demand (pam: a divisor on each fill), the
//!   supply a first-order reservoir `dP_s/dt = (6 bar - P_s)/tau_s - s k_s sum(max(Q_i, 0)
//!   L_i/0.6 m)`, `tau_s` = 0.15 s ±30 %, `k_s` = 1.0 ±30 %, so all fills slow together
//!   (thesis 2.2.1: the muscles share one supply).
//! * `viscous_extra`: quadratic joint damping `-s b2 dq |dq|`, `b2` = [0.004, 0.006, 0.006,
//!   0.003] N m s^2/rad^2 ±30 % (plausible, chosen; pam: none).
//!
//! Every draw happens on every run in a fixed order, so naming an effect changes nothing but
//! that effect; strength 0 is the effect absent, byte for byte.
//!
//! # Excitation (see `excite.rs`)
//!
//! Per joint, in continuous time: a drive `u` and a co-contraction `c` (bar), commands
//! `c ± min(c, 3 - c) u` within 0-3 bar. `mixed`: segments of 3-9 s of random holds
//! (0.1-1.5 s, small or large, co-contraction 0.5-2.2 bar), smooth sums of four sines
//! (0.08 Hz up to 0.4-3 Hz, co-contraction drifting) and alternating steps (0.15-0.6 s), with
//! a feedback beyond 0.5 rad and a slow integral centring that keep the joints near ±1 rad.
//! `holds`: open-loop holds with switch times on a 0.1 s grid. `step`: 0 bar, then 0 -> 3 bar
//! on every muscle at 1 s, 1.5 bar at 2 s, agonist 2 / antagonist 1 bar at 3 s, 1.5 at 4 s,
//! 1 / 2 bar at 5 s, 1.5 from 6 s.

mod arm;
mod excite;
mod physics;
mod record;
mod rng;

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

use arm::{Arm, Strengths, EFFECTS};
use excite::{Excitation, Mode};

struct Args {
    seed: u64,
    arm_seed: u64,
    duration: f64,
    rate: f64,
    hidden: Strengths,
    nominal: bool,
    mode: Mode,
    output: String,
}

const USAGE: &str = "usage: pam-sim2 --seed S [--arm-seed A] [--duration 120] [--rate 100] \
[--hidden EFFECT[=STRENGTH],...] [--nominal-arm] [--excite mixed|holds|step] -o FILE.csv";

fn parse_hidden(list: &str, into: &mut Strengths) -> Result<(), String> {
    for item in list.split(',').filter(|s| !s.trim().is_empty()) {
        let (name, strength) = match item.split_once('=') {
            Some((n, v)) => {
                let s: f64 = v
                    .trim()
                    .parse()
                    .map_err(|_| format!("--hidden: `{v}` is not a number"))?;
                if !(s.is_finite() && (0.0..=10.0).contains(&s)) {
                    return Err(format!(
                        "--hidden: strength {v} of `{n}` is outside 0 to 10"
                    ));
                }
                (n.trim(), s)
            }
            None => (item.trim(), 1.0),
        };
        let k = EFFECTS.iter().position(|e| *e == name).ok_or_else(|| {
            format!(
                "--hidden: unknown effect `{name}` (known: {})",
                EFFECTS.join(", ")
            )
        })?;
        into[k] = strength;
    }
    Ok(())
}

fn parse(argv: &[String]) -> Result<Args, String> {
    let mut seed = None;
    let mut arm_seed = None;
    let mut duration = 120.0;
    let mut rate = 100.0;
    let mut hidden = [0.0; 8];
    let mut nominal = false;
    let mut mode = Mode::Mixed;
    let mut output = None;
    let mut it = argv.iter();
    while let Some(a) = it.next() {
        let (flag, inline) = match a.split_once('=') {
            Some((f, v)) if f.starts_with("--") => (f, Some(v.to_string())),
            _ => (a.as_str(), None),
        };
        let mut value = |name: &str| -> Result<String, String> {
            match &inline {
                Some(v) => Ok(v.clone()),
                None => it
                    .next()
                    .cloned()
                    .ok_or_else(|| format!("{name} needs a value")),
            }
        };
        match flag {
            "--seed" => {
                let v = value("--seed")?;
                seed = Some(
                    v.parse::<u64>()
                        .map_err(|_| format!("--seed: `{v}` is not a whole number"))?,
                );
            }
            "--arm-seed" => {
                let v = value("--arm-seed")?;
                arm_seed = Some(
                    v.parse::<u64>()
                        .map_err(|_| format!("--arm-seed: `{v}` is not a whole number"))?,
                );
            }
            "--duration" => {
                let v = value("--duration")?;
                duration = v
                    .parse::<f64>()
                    .ok()
                    .filter(|d| d.is_finite() && *d > 0.0 && *d <= 86_400.0)
                    .ok_or_else(|| {
                        format!("--duration: `{v}` is not a duration in (0, 86400] s")
                    })?;
            }
            "--rate" => {
                let v = value("--rate")?;
                rate = v
                    .parse::<f64>()
                    .ok()
                    .filter(|r| (20.0..=1000.0).contains(r))
                    .ok_or_else(|| format!("--rate: `{v}` is not a rate from 20 to 1000 Hz"))?;
            }
            "--hidden" => parse_hidden(&value("--hidden")?, &mut hidden)?,
            "--excite" => {
                let v = value("--excite")?;
                mode = Mode::parse(&v)
                    .ok_or_else(|| format!("--excite: `{v}` is not mixed, holds or step"))?;
            }
            "--nominal-arm" if inline.is_none() => nominal = true,
            "-o" | "--output" => output = Some(value("-o")?),
            "-h" | "--help" => return Err(String::new()),
            _ => return Err(format!("unknown argument `{a}`")),
        }
    }
    let seed = seed.ok_or("--seed is required")?;
    let arm_seed = arm_seed.unwrap_or(seed);
    let output = output.ok_or("-o FILE.csv is required")?;
    if (duration * rate).round() < 1.0 {
        return Err("--duration times --rate gives no row".into());
    }
    Ok(Args {
        seed,
        arm_seed,
        duration,
        rate,
        hidden,
        nominal,
        mode,
        output,
    })
}

/// The whole CSV text.
fn render(args: &Args, arm: &Arm, rows: &[record::Row]) -> String {
    let mut s = String::with_capacity(rows.len() * 200 + 4096);
    s += "# pam-sim2: a second simulator of the 4-joint PAM arm, independent of pam's plant\n";
    let _ = writeln!(s, "# seed = {}", args.seed);
    let _ = writeln!(s, "# arm_seed = {}", args.arm_seed);
    let _ = writeln!(s, "# rate = {} Hz", args.rate);
    let _ = writeln!(s, "# duration = {} s", args.duration);
    let _ = writeln!(s, "# excite = {}", args.mode.name());
    let _ = writeln!(s, "# nominal_arm = {}", args.nominal);
    let hidden: Vec<String> = EFFECTS
        .iter()
        .zip(&args.hidden)
        .map(|(e, v)| format!("{e}={v}"))
        .collect();
    let _ = writeln!(s, "# hidden = {}", hidden.join(","));
    for line in arm.describe() {
        s += &line;
        s.push('\n');
    }
    s += "t,q_0,q_1,q_2,q_3,p_0,p_1,p_2,p_3,p_4,p_5,p_6,p_7";
    for i in 0..8 {
        let _ = write!(s, ",p_des_{i}");
    }
    s.push('\n');
    for r in rows {
        let _ = write!(s, "{}", r.t);
        for v in r.q.iter().chain(&r.p).chain(&r.p_des) {
            let _ = write!(s, ",{v}");
        }
        s.push('\n');
    }
    s
}

/// Writes the file whole or not at all: a regular file goes through a temporary file beside
/// it; `-` is stdout; anything else that exists and is not a regular file (a device, a FIFO)
/// is written directly.
fn write_output(path: &str, text: &str) -> Result<(), String> {
    if path == "-" {
        let mut out = std::io::stdout().lock();
        return out
            .write_all(text.as_bytes())
            .and_then(|_| out.flush())
            .map_err(|e| format!("stdout: {e}"));
    }
    let p = Path::new(path);
    if let Ok(meta) = std::fs::metadata(p) {
        if meta.is_dir() {
            return Err(format!("{path}: is a directory"));
        }
        if !meta.is_file() {
            return std::fs::write(p, text).map_err(|e| format!("{path}: {e}"));
        }
    }
    let dir = match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => Path::new(".").to_path_buf(),
    };
    let name = p
        .file_name()
        .ok_or_else(|| format!("{path}: not a file name"))?
        .to_string_lossy()
        .into_owned();
    let tmp = dir.join(format!(".{name}.pam-sim2-{}.tmp", std::process::id()));
    let result = std::fs::write(&tmp, text).and_then(|_| std::fs::rename(&tmp, p));
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(format!("{path}: {e}"));
    }
    Ok(())
}

fn main() {
    let argv: Vec<String> = std::env::args().skip(1).collect();
    let args = match parse(&argv) {
        Ok(a) => a,
        Err(e) if e.is_empty() => {
            println!("{USAGE}\neffects: {}", EFFECTS.join(", "));
            return;
        }
        Err(e) => {
            eprintln!("pam-sim2: error: {e}\n{USAGE}");
            std::process::exit(2);
        }
    };
    let arm = Arm::draw(args.arm_seed, args.nominal);
    let mut excitation = Excitation::new(args.mode, args.seed, args.duration);
    let rows = record::record(
        &arm,
        &args.hidden,
        args.seed,
        args.duration,
        args.rate,
        &mut excitation,
    );
    let text = render(&args, &arm, &rows);
    if let Err(e) = write_output(&args.output, &text) {
        eprintln!("pam-sim2: error: {e}");
        std::process::exit(1);
    }
}
