//! `pam plant`: print the physical effects of a plant (preset or file) with their
//! parameters, units, defaults and sources.
//!
//! ```text
//! pam plant [--preset ideal|realistic | --plant FILE] [--with E,..] [--without E,..]
//!           [--format text|toml|json]
//! ```

use std::io::Write;

use crate::cmd::args::PlantArgs;
use pam::plant::config::{Diagnosis, ParamSpec, ARM, EFFECTS};

/// Print the plant's effects: what each does, whether it is on, its parameters.
///
/// `--format toml` prints a complete plant file (every field) to start your own from;
/// `--format json` the same for scripts.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Examples:\n  pam plant --preset ideal\n  pam plant --format toml > my-arm.toml   # edit, then: pam record --plant my-arm.toml"
)]
pub struct Args {
    #[command(flatten)]
    pub plant: PlantArgs,
    /// The listing's format.
    #[arg(long, value_enum, default_value_t = PlantFormat::Text)]
    pub format: PlantFormat,
}

/// How `pam plant` prints a plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlantFormat {
    /// For people: every effect with its parameters, units and sources.
    Text,
    /// A complete plant file, every field.
    Toml,
    /// The same for scripts.
    Json,
}

fn values(v: &[f64]) -> String {
    if v.windows(2).all(|w| w[0] == w[1]) {
        format!("{}", v[0])
    } else {
        format!(
            "[{}]",
            v.iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )
    }
}

fn param_lines(
    out: &mut String,
    specs: &[ParamSpec],
    vals: &std::collections::BTreeMap<String, Vec<f64>>,
) {
    for s in specs {
        out.push_str(&format!(
            "    {:<18} {:>24} {:<10} {} (range {} to {})\n",
            s.name,
            values(&vals[s.name]),
            s.unit,
            s.doc,
            s.min,
            s.max
        ));
    }
}

/// The table-tennis world the arm plays in (`pam replay-balls`, the episodes), with the
/// sources of its geometry and constants.
fn world_text() -> String {
    use pam::world::ball::{World, BALL_MASS, BALL_RADIUS};
    use pam::world::kinematics::Arm;
    use pam::world::racket::{RACKET_RADIUS, RACKET_RESTITUTION};
    let arm = Arm::pamy1();
    let w = World::recorded();
    let t = &w.table;
    let v = |a: &[f64]| {
        a.iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    format!(
        "\ntable-tennis world (table frame of the recorded flights: x along the table's short edge, y along its long edge towards the launcher, z up; m):
  arm kinematics: joint 0 turns about the vertical through the base at ({}); joint 1 tilts {} m and joint 2 {} m above the base (arm upright at q = 0, positive q1, q2 tilt towards +x); joint 3 turns the forearm; the racket's centre at ({}) in the forearm's frame, its normal the frame's y axis
      source: the group's public MuJoCo model, intelligent-soft-robots/pam_mujoco, models/robot_templates/pamy1/body_template.xml (the chain) and models/pamy.xml (the base's place beside the recordings' table)
  racket: a disc of radius {RACKET_RADIUS} (a regulation blade is about 15 cm wide), restitution epsilon_R {RACKET_RESTITUTION} of Eq. 4.5 (pam_mujoco, src/recompute_state_after_contact.cpp)
  ball: radius {BALL_RADIUS}, mass {BALL_MASS} kg (ITTF Technical Leaflet T3), drag coefficient {:.3} (fitted to the 20 shipped flights: `pam replay-balls datasets/ball-flights --fit-drag`)
  table: surface at z = {}, x in {}..{}, y in {}..{} (pam_mujoco models/pamy.xml, body \"table\"; ITTF 1.525 x 2.74 m), net {} m high, bounce restitution {} normal and {} tangential (fitted to the shipped flights' first bounces); floor at z = {}
",
        v(&arm.base),
        arm.shoulder,
        arm.elbow,
        v(&arm.racket),
        w.flight.drag_coefficient(),
        t.surface,
        t.x[0],
        t.x[1],
        t.y[0],
        t.y[1],
        t.net_height,
        t.restitution,
        t.tangential,
        w.floor
    )
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let cfg = args.plant.load()?;
    let text = match args.format {
        PlantFormat::Toml => cfg.to_toml(),
        PlantFormat::Json => serde_json::to_string_pretty(&cfg)? + "\n",
        PlantFormat::Text => {
            let mut s = format!("plant: {} preset", cfg.preset);
            if let Some(p) = &args.plant.plant {
                s += &format!(" as modified by {}", p.display());
            }
            s += &format!(
                "\n\narm (always on; calibrated by default: {}):\n",
                pam::plant::config::ARM_UNKNOWN.join(", ")
            );
            param_lines(&mut s, ARM, &cfg.arm);
            s += "\neffects:\n";
            for e in EFFECTS {
                let c = &cfg.effects[e.name];
                let role = match e.diagnosis {
                    Diagnosis::Candidate { .. } => "a candidate `pam diagnose` tests for".into(),
                    Diagnosis::Base => "part of every base model".into(),
                    Diagnosis::Sensor => "a sensor effect, never part of a model".into(),
                    Diagnosis::NotDiagnosable(why) => format!("not diagnosed: {why}"),
                };
                s += &format!(
                    "  [{}] {:<15} scale {} ({})\n      {}\n      source: {}\n      diagnosis: {role}; calibrated by default: {}\n",
                    if c.enabled { "on " } else { "off" },
                    e.name,
                    c.scale,
                    e.scale_doc,
                    e.summary,
                    e.source,
                    match (e.default_free.is_empty(), e.refine_free.is_empty()) {
                        (true, true) => "nothing".to_string(),
                        (_, true) => e.default_free.join(", "),
                        _ => format!(
                            "{}, then {}",
                            e.default_free.join(", "),
                            e.refine_free.join(", ")
                        ),
                    }
                );
                param_lines(&mut s, e.params, &c.params);
            }
            s + &world_text()
        }
    };
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())?;
    out.flush()?;
    Ok(())
}
