//! The plant configuration: every physical effect of the simulated arm, named, documented,
//! switchable and scalable, and the base arm parameters. One static table (`EFFECTS`, `ARM`)
//! is the single source for defaults, units, ranges, validation, the TOML format and the
//! output of `pam plant`.
//!
//! A plant file is TOML:
//! ```toml
//! preset = "realistic"          # or "ideal"; the base the rest overrides
//! [arm]
//! inertia = [0.05, 0.06, 0.03, 0.012]
//! [effects.delay]
//! enabled = true
//! scale = 1.0                   # multiplies the effect's strength
//! delay_ms = 20
//! [effects.thermal]
//! enabled = false
//! ```
//! Parameters marked per-joint (per-muscle) take one number (broadcast) or 4 (8) of them.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::data::{N_JOINTS, N_MUSCLES};

/// How many values a parameter has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Per {
    Scalar,
    Joint,
    Muscle,
}

impl Per {
    /// How many values the parameter holds.
    #[allow(clippy::len_without_is_empty)]
    pub fn len(self) -> usize {
        match self {
            Per::Scalar => 1,
            Per::Joint => N_JOINTS,
            Per::Muscle => N_MUSCLES,
        }
    }
}

#[derive(Debug)]
pub struct ParamSpec {
    pub name: &'static str,
    pub unit: &'static str,
    pub per: Per,
    /// One value (broadcast) or `per.len()` values.
    pub default: &'static [f64],
    pub min: f64,
    pub max: f64,
    pub doc: &'static str,
    /// The size a calibration takes as typical (its finite-difference step and the prior's
    /// width are fractions of it) when the value is 0; 0: a thousandth of the range.
    pub typical: f64,
}

impl ParamSpec {
    /// This parameter with the typical size `t` (see [`ParamSpec::typical`]).
    const fn typical(mut self, t: f64) -> ParamSpec {
        self.typical = t;
        self
    }
}

#[derive(Debug)]
pub struct EffectSpec {
    pub name: &'static str,
    pub summary: &'static str,
    /// What `scale` multiplies.
    pub scale_doc: &'static str,
    pub source: &'static str,
    /// On in the `ideal` preset (effects without unobserved state or sensor artefacts).
    pub in_ideal: bool,
    /// On in the `realistic` preset (every effect but those that change the arm's structure,
    /// so that pam's recordings stay comparable across versions).
    pub in_realistic: bool,
    /// The parameters `pam calibrate` frees by default when the effect is on (`EFFECT.PARAM`;
    /// a per-joint or per-muscle one frees every element).
    pub default_free: &'static [&'static str],
    /// Refinements of the effect's law that `pam calibrate` also frees by default, but only
    /// once the rest of the model has converged, from there: their defaults nest the law
    /// without them, so they can only lower the fit's error and never strand it in a worse
    /// minimum than the model without them. pam's arms all keep them at their defaults
    /// (`--perturb-arm` leaves them).
    pub refine_free: &'static [&'static str],
    /// What the diagnosis does with it.
    pub diagnosis: Diagnosis,
    pub params: &'static [ParamSpec],
}

/// The diagnosis's view of an effect: every effect is exactly one of these, so a new effect
/// is added here and in the simulator, and the calibration and diagnosis follow.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Diagnosis {
    /// A candidate the diagnosis tests for; `gp_terms` are the `pam fit-gp` features that
    /// carry it in a learned model (empty: a GP model is not tested for it); `strength` the
    /// parameters that set its size (0: no effect), which a refit also starts from weak.
    ///
    /// `limit`: a bound of one of its shape parameters at which its form becomes another
    /// candidate's, so that a fit ending there supports the other form as well.
    Candidate {
        gp_terms: &'static str,
        strength: &'static [&'static str],
        limit: Option<Limit>,
    },
    /// Part of every base model: calibrated, never reported as missing.
    Base,
    /// Acts on the sensors, never part of a model (the encoder's is reported as the floor).
    Sensor,
    /// Not diagnosed (yet), and why.
    NotDiagnosable(&'static str),
}

/// Where a candidate's form becomes another's: its parameter `param` at its lower bound
/// (`at_min`) or upper bound; `why` says what the form is there (a sentence for the report).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limit {
    pub param: &'static str,
    pub at_min: bool,
    pub becomes: &'static str,
    pub why: &'static str,
}

const fn p(
    name: &'static str,
    unit: &'static str,
    per: Per,
    default: &'static [f64],
    min: f64,
    max: f64,
    doc: &'static str,
) -> ParamSpec {
    ParamSpec {
        name,
        unit,
        per,
        default,
        min,
        max,
        doc,
        typical: 0.0,
    }
}

/// The base arm: not switchable. Figures from the thesis (ch. 2, 3.3.1) where it gives them,
/// otherwise plausible values chosen so that the arm shows the thesis's behaviour (stated in
/// each doc).
pub static ARM: &[ParamSpec] = &[
    p("control_hz", "Hz", Per::Scalar, &[100.0], 10.0, 1000.0,
      "control rate: desired pressures are applied and sensors read at this rate (thesis 2.2.2: 100 Hz)"),
    p("substep_ms", "ms", Per::Scalar, &[1.0], 0.05, 1.0,
      "fixed internal integration step (1 ms or finer)"),
    p("inertia", "kg m^2", Per::Joint, &[0.05, 0.06, 0.03, 0.012], 1e-3, 10.0,
      "link inertia about each joint axis (plausible for the < 700 g Igus arm; joint 2 set so min/max steps reach about 1500 deg/s and 28 000 deg/s^2, Fig. 2.8; at least a twelfth of the wrist's, which a calibration could otherwise drive towards a massless joint)"),
    p("lever", "m", Per::Joint, &[0.0845, 0.0507, 0.0507, 0.0507], 0.005, 0.5,
      "effective tendon lever arm: muscle shortening per radian (plausible; sets the joint range the McKibben law allows to about +-80 deg)"),
    p("muscle_length", "m", Per::Muscle, &[1.0, 1.0, 0.6, 0.6, 0.6, 0.6, 0.6, 0.6], 0.05, 3.0,
      "resting length of each PAM (thesis 2.2.3: two 1 m and six 0.6 m Festo PAMs)"),
    p("muscle_radius", "mm", Per::Scalar, &[10.0], 1.0, 50.0,
      "inner radius of the PAM (thesis: 20 mm diameter)"),
    p("rest_contraction", "1", Per::Muscle, &[0.10], 0.0, 0.2,
      "pretension: contraction ratio of each PAM at q = 0 (plausible)"),
    p("p_min", "bar", Per::Muscle, &[0.3], 0.0, 6.0,
      "lowest commanded pressure the valve accepts (per-muscle pressure range: the safety mechanism of thesis 2.2.3)"),
    p("p_max", "bar", Per::Muscle, &[3.0], 0.0, 6.0,
      "highest commanded pressure the valve accepts (thesis: operated at 0 to 3 bar)"),
    p("joint_limit", "deg", Per::Joint, &[90.0], 10.0, 180.0,
      "nominal joint range +-limit (reference simulators: about +-90 deg); a stiff end stop acts 10 deg beyond it"),
];

pub static EFFECTS: &[EffectSpec] = &[
    EffectSpec {
        name: "delay",
        summary: "transport delay between the commanded pressure and the valve (communication, FPGA cycle, tubing)",
        scale_doc: "multiplies delay_ms",
        source: "thesis 2.2.2 and DESIGN.md: the joint first reacts about 2 control steps after a commanded step",
        in_ideal: false,
        in_realistic: true,
        default_free: &["delay.delay_ms"],
        refine_free: &[],
        diagnosis: Diagnosis::Candidate { gp_terms: "p_des[t-1..t-3]", strength: &["delay_ms"], limit: None },
        params: &[p("delay_ms", "ms", Per::Scalar, &[12.0], 0.0, 200.0,
                    "dead time before a new command reaches the valve")],
    },
    EffectSpec {
        name: "pressure_lag",
        summary: "valve and air volume: pressure follows its command with a first-order lag and a flow-rate limit",
        scale_doc: "multiplies tau_ms",
        source: "thesis Fig. 2.4a: a 0 -> 3 bar step settles within about 250 ms; reference simulators use 16-44 ms first-order lags",
        in_ideal: true,
        in_realistic: true,
        default_free: &["pressure_lag.tau_ms", "pressure_lag.max_rate"],
        refine_free: &[],
        diagnosis: Diagnosis::Base,
        params: &[
            p("tau_ms", "ms", Per::Muscle, &[52.0, 52.0, 40.0, 40.0, 40.0, 40.0, 40.0, 40.0], 0.1, 2000.0,
              "time constant of the pressure loop (larger for the 1 m muscles: more air volume)"),
            p("max_rate", "bar/s", Per::Scalar, &[30.0], 0.1, 1000.0,
              "largest rate of pressure change the proportional valve's flow allows"),
        ],
    },
    EffectSpec {
        name: "air",
        summary: "compressible air in valve and muscle (off in both presets, whose pressure loop is linear): the valve's flow is choked or subsonic (St Venant-Wantzel), so filling slows as the pressure nears the supply and venting, proportional to the muscle's absolute pressure, slows towards atmosphere and has its own rate; and a contracting muscle grows in volume (McKibben geometry, with the tubing's dead volume), which lowers its pressure polytropically",
        scale_doc: "multiplies the pressure change caused by the volume change",
        source: "St Venant-Wantzel orifice flow and polytropic muscle volume as in Richer & Hurmuzlu 2000 (A high performance pneumatic force actuator system, part I); McKibben volume V = b^3 sin^2(theta) cos(theta) / (4 pi n^2) of Chou & Hannaford 1996; supply 6 bar as for Festo valves",
        in_ideal: false,
        in_realistic: false,
        default_free: &["air.vent_ratio", "air.dead_volume"],
        refine_free: &[],
        diagnosis: Diagnosis::NotDiagnosable("it reshapes the pressure loop the first calibration stage fits, so a refit with it is a new base rather than an added effect; calibrate with --with air when your valves fill from a fixed supply"),
        params: &[
            p("supply", "bar", Per::Scalar, &[6.0], 1.0, 20.0,
              "supply pressure (gauge) the valve fills from"),
            p("vent_ratio", "1", Per::Scalar, &[1.0], 0.1, 10.0,
              "the valve's choked venting flow over its choked filling flow, both at 1.5 bar (where pressure_lag's tau_ms and max_rate keep their meaning)"),
            p("dead_volume", "1", Per::Scalar, &[0.2], 0.0, 20.0,
              "volume of valve and tubing as a fraction of the muscle's at rest contraction: the larger, the less a contraction lowers the pressure (plausible for a valve, fittings and tubing)"),
            p("polytropic", "1", Per::Scalar, &[1.2], 1.0, 1.4,
              "polytropic exponent of the air in the muscle: 1 isothermal, 1.4 adiabatic"),
        ],
    },
    EffectSpec {
        name: "mckibben",
        summary: "force-length-pressure law of a braided PAM (Chou-Hannaford with Tondu-Lopez correction): F = p A0 (a (1 - eps k)^2 - b) - rubber (k - k0) - threshold, falling with contraction k",
        scale_doc: "multiplies the length dependence around the rest contraction (0 = force independent of length)",
        source: "Chou & Hannaford 1996; Tondu & Lopez 2000; thesis 2.2.3: 1200 N at 6 bar, stretched antagonist pulls harder",
        in_ideal: true,
        in_realistic: true,
        default_free: &["mckibben.epsilon", "mckibben.rubber_stiffness"],
        refine_free: &["mckibben.threshold", "mckibben.braid_angle"],
        diagnosis: Diagnosis::Base,
        params: &[
            p("braid_angle", "deg", Per::Scalar, &[27.5], 5.0, 54.0,
              "initial braid angle alpha0: a = 3/tan^2(alpha0), b = 1/sin^2(alpha0) (27.5 deg gives about 1200 N at 6 bar)"),
            p("epsilon", "1", Per::Scalar, &[1.41], 0.0, 3.0,
              "Tondu-Lopez correction: maximal contraction 25% as for Festo muscles"),
            p("threshold", "N", Per::Muscle, &[0.0], 0.0, 1000.0,
              "tension each muscle's rubber tube holds back before the braid pulls: the muscle pulls only above a threshold pressure (off in pam's arm)").typical(50.0),
            p("rubber_stiffness", "N", Per::Scalar, &[250.0], 0.0, 1e5,
              "elastic resistance of the rubber tube to contraction, per unit contraction: a muscle at low pressure shortens less and loses tension sooner"),
            p("stretch_stiffness", "N", Per::Scalar, &[60000.0], 0.0, 1e7,
              "stiffness of the locked braid when a muscle is stretched beyond its rest length, per unit of negative contraction: the stretched antagonist stops fast motions (thesis 2.2.3)"),
        ],
    },
    EffectSpec {
        name: "force_velocity",
        summary: "Hill-type force-velocity damping of the muscle (Eq. 2.1): tension falls while shortening, rises while lengthening",
        scale_doc: "divides v_max (stronger damping)",
        source: "thesis Eq. 2.1 (Hill); coefficients plausible",
        in_ideal: true,
        in_realistic: true,
        default_free: &["force_velocity.v_max"],
        refine_free: &[],
        diagnosis: Diagnosis::Base,
        params: &[
            p("v_max", "m/s", Per::Scalar, &[5.0], 0.05, 100.0, "shortening velocity at which tension vanishes"),
            p("curvature", "1", Per::Scalar, &[1.0], 0.05, 10.0, "Hill's a/F0: smaller is a more curved hyperbola"),
            p("eccentric_gain", "1", Per::Scalar, &[0.3], 0.0, 2.0, "extra tension fraction approached while lengthening fast"),
        ],
    },
    EffectSpec {
        name: "hysteresis",
        summary: "braid hysteresis: friction between the braid strands, an internal state z in [-1, 1] per muscle that follows the direction of length change, in a Bouc-Wen form dz/dl = (1 - |z|^n (beta sgn(dl z) + 1 - beta)) / length_scale whose default shape (beta = 1, n = 1) is Dahl's model; the diagnosis and `--with` fit Dahl's, and `pam calibrate --model M --free hysteresis.shape,hysteresis.exponent` refines the shape of a model that has it",
        scale_doc: "multiplies friction",
        source: "thesis 2.2.3 (hysteresis caused by friction between the braided strands, [26]); Dahl 1976; Bouc 1967 and Wen 1976 (the shape, normalised to beta + gamma = 1 so that |z| saturates at 1)",
        in_ideal: false,
        in_realistic: true,
        default_free: &["hysteresis.friction", "hysteresis.length_scale"],
        // The Bouc-Wen shape is not freed by default: refined from the Dahl fit on the second
        // simulator's Bouc-Wen braids (`sim2 --hidden hysteresis=2 --seed 1`), it lands within
        // their per-muscle shapes (beta 0.86 +- 0.05 against 0.55-0.90, n 1.34 +- 0.09 against
        // 1.02-2.00) but predicts the held-out recording no better (25-step NRMSE +0.7 %),
        // and freed with the other parameters it doubles the fit's time for no gain.
        refine_free: &[],
        diagnosis: Diagnosis::Candidate {
            gp_terms: "p[t-1..t-2]",
            strength: &["friction"],
            limit: Some(Limit {
                param: "length_scale",
                at_min: true,
                becomes: "friction",
                why: "a braid hysteresis with no characteristic length, of any Bouc-Wen shape, is Coulomb friction (here the braid's, scaled by pressure): a force that switches with the direction of motion, with no hysteresis loop",
            }),
        },
        params: &[
            p("friction", "1", Per::Scalar, &[0.06], 0.0, 1.0,
              "braid friction force as a fraction of p*A0 (the force scale of the muscle)"),
            p("length_scale", "mm", Per::Scalar, &[0.8], 0.01, 50.0,
              "length change over which z saturates after a reversal (Dahl's characteristic length)"),
            p("shape", "1", Per::Scalar, &[1.0], 0.5, 1.0,
              "Bouc-Wen beta (gamma = 1 - beta): how fast z leaves saturation after a reversal, at dz/dl = 2 beta / length_scale: 1 (Dahl) twice as fast as it passes z = 0, 0.5 as fast (straight unloading branches; below 0.5 a saturated z would leave ever more slowly, and not at all at 0)"),
            p("exponent", "1", Per::Scalar, &[1.0], 0.5, 4.0,
              "Bouc-Wen n: how sharply z saturates; 1 (Dahl) exponentially in the length change, larger n keeps the slope near 1 / length_scale longer and turns more sharply (n = 2: z = tanh of the length change)"),
        ],
    },
    EffectSpec {
        name: "slack",
        summary: "cable slack: each tendon has play, and an unloaded muscle shortens only at a finite speed, so a fast motion towards a muscle loses its tension until the slack is taken up",
        scale_doc: "multiplies slack and divides free_speed",
        source: "thesis 3.2.1 (elongation and slack of the cables as unobserved dependencies); values plausible",
        in_ideal: false,
        in_realistic: true,
        default_free: &["slack.slack", "slack.free_speed"],
        refine_free: &[],
        diagnosis: Diagnosis::Candidate { gp_terms: "dq[t-1],p[t-1]", strength: &["slack"], limit: None },
        params: &[
            p("slack", "mm", Per::Scalar, &[2.0], 0.0, 50.0, "play of each tendon"),
            p("free_speed", "m/s", Per::Scalar, &[1.5], 0.001, 100.0, "largest speed at which an unloaded muscle takes up slack"),
        ],
    },
    EffectSpec {
        name: "viscous",
        summary: "viscous joint friction tau = -b dq",
        scale_doc: "multiplies damping",
        source: "thesis 2.2.1 (cable-driven joints; joints 2 and 3 have more friction, Fig. 2.10); values plausible",
        in_ideal: true,
        in_realistic: true,
        default_free: &["viscous.damping"],
        refine_free: &[],
        diagnosis: Diagnosis::Candidate { gp_terms: "dq[t]", strength: &["damping"], limit: None },
        params: &[p("damping", "N m s/rad", Per::Joint, &[0.01, 0.015, 0.03, 0.02], 0.0, 10.0, "viscous coefficient per joint")],
    },
    EffectSpec {
        name: "drag",
        summary: "quadratic joint damping tau = -c dq |dq|: air drag on the links and the racket, and the cables' drag in their sheaths, growing with the square of the speed (viscous damping grows with the speed itself)",
        scale_doc: "multiplies coefficient",
        source: "air drag F = rho C_d A v^2 / 2 (rho 1.2 kg/m^3, C_d about 1.2) on a racket of about 0.025 m^2 about 0.4 m from the axis: c = rho C_d A r^3 / 2, about 1e-3 N m s^2/rad^2; the cables' share plausible",
        in_ideal: false,
        in_realistic: false,
        default_free: &["drag.coefficient"],
        refine_free: &[],
        diagnosis: Diagnosis::Candidate { gp_terms: "dq[t]", strength: &["coefficient"], limit: None },
        params: &[p("coefficient", "N m s^2/rad^2", Per::Joint, &[0.002, 0.002, 0.001, 0.0005], 0.0, 1.0,
                    "quadratic damping coefficient per joint")],
    },
    EffectSpec {
        name: "friction",
        summary: "Coulomb friction with stiction (Karnopp stick-slip, Stribeck decay): the joint sticks until the applied torque exceeds the breakaway torque",
        scale_doc: "multiplies coulomb and stiction",
        source: "thesis 2.2.3 (stiction in the joints), Fig. 2.10 (joints 2 and 3 have more friction: cables run through the arm)",
        in_ideal: false,
        in_realistic: true,
        default_free: &["friction.coulomb", "friction.stiction", "friction.stribeck_velocity"],
        refine_free: &[],
        diagnosis: Diagnosis::Candidate { gp_terms: "dq[t]", strength: &["coulomb", "stiction"], limit: None },
        params: &[
            p("coulomb", "N m", Per::Joint, &[0.04, 0.06, 0.25, 0.18], 0.0, 50.0, "sliding friction torque"),
            p("stiction", "N m", Per::Joint, &[0.06, 0.09, 0.38, 0.27], 0.0, 50.0, "breakaway torque (at least coulomb)"),
            p("stribeck_velocity", "rad/s", Per::Scalar, &[0.1], 1e-4, 10.0, "velocity over which friction falls from stiction to coulomb"),
        ],
    },
    EffectSpec {
        name: "gravity",
        summary: "gravity on the vertically actuated joints: tau = m g l sin(q), q = 0 upright",
        scale_doc: "multiplies mgl",
        source: "thesis 2.2.1 (six PAMs pull in the vertical direction; joint 0 is horizontal); values plausible for < 700 g moving mass",
        in_ideal: true,
        in_realistic: true,
        default_free: &["gravity.mgl"],
        refine_free: &[],
        diagnosis: Diagnosis::Base,
        params: &[p("mgl", "N m", Per::Joint, &[0.0, 0.9, 0.35, 0.06], 0.0, 100.0, "mass x gravity x distance to the centre of mass")],
    },
    EffectSpec {
        name: "two_link",
        summary: "rigid-body coupling of shoulder and elbow, as on any serial arm (off in both presets, whose joints are independent): joints 1 and 2 form a planar two-link arm, M(q) ddq + h(q, dq) = tau + g(q), M11 = I1 + I2 + 2 c cos q2, M12 = I2 + c cos q2, M22 = I2, the forearm's gravity mgl2 sin(q1 + q2) on both joints (with it on, arm.inertia[1] is the upper link's own inertia, the forearm counted as a point mass at the elbow, and arm.inertia[2] the forearm's about the elbow)",
        scale_doc: "multiplies moment",
        source: "standard two-link manipulator dynamics (e.g. Spong, Hutchinson & Vidyasagar, Robot Modeling and Control, ch. 7: the planar elbow manipulator); geometry: the group's public MuJoCo model of the arm (intelligent-soft-robots/pam_mujoco, pamy1 body template: the pitch joints 0.075 m and 0.48 m above the base, so an upper link of 0.405 m)",
        in_ideal: false,
        in_realistic: false,
        default_free: &["two_link.moment"],
        refine_free: &[],
        diagnosis: Diagnosis::Candidate { gp_terms: "", strength: &["moment"], limit: None },
        params: &[p("moment", "kg m^2", Per::Scalar, &[0.0145], 0.0, 10.0,
                    "c = (first moment of the forearm about the elbow) x (upper link length): 0.0145 = (0.35 N m / g) x 0.405 m; kept below 0.95 sqrt(I1 I2) so that M stays positive definite")],
    },
    EffectSpec {
        name: "thermal",
        summary: "thermal drift of the rubber: an unobserved temperature per muscle, heated by pneumatic work (and, where set, the air flowing through its port) and cooling to ambient; warm rubber pulls less, and may contract further",
        scale_doc: "multiplies force_coefficient",
        source: "thesis 2.2.3 and 3.1 (time-varying behaviour through temperature; unobserved temperature)",
        in_ideal: false,
        in_realistic: true,
        default_free: &[
            "thermal.force_coefficient",
            "thermal.contraction_coefficient",
            "thermal.time_constant",
            "thermal.flow_heating",
        ],
        refine_free: &[],
        diagnosis: Diagnosis::Candidate { gp_terms: "t[t]", strength: &["force_coefficient"], limit: None },
        params: &[
            p("heating", "K/J", Per::Scalar, &[0.02], 0.0, 10.0, "temperature rise per joule of pneumatic work"),
            p("time_constant", "s", Per::Scalar, &[200.0], 1.0, 1e5, "cooling time constant to ambient"),
            p("force_coefficient", "1/K", Per::Scalar, &[0.006], 0.0, 0.1, "relative loss of tension per kelvin above ambient"),
            p("contraction_coefficient", "1/K", Per::Scalar, &[0.0], -0.1, 0.1,
              "relative fall of the Tondu-Lopez epsilon per kelvin: warm, softer rubber lets a muscle contract further (its maximal contraction 1/epsilon grows), so a contracted muscle pulls more and a stretched one less (off in pam's arm)").typical(0.005),
            p("flow_heating", "K/bar", Per::Scalar, &[0.0], 0.0, 100.0,
              "temperature rise per bar of pressure change: heating by the air flowing through the muscle's port, beside the pneumatic work (off in pam's arm)").typical(0.2),
        ],
    },
    EffectSpec {
        name: "crosstalk",
        summary: "supply cross-talk: all muscles fill from one supply, so the inflow demanded by the others slows a muscle's filling",
        scale_doc: "multiplies coupling",
        source: "thesis 2.2.1 (the PAMs share the same air pressure supply)",
        in_ideal: false,
        in_realistic: true,
        default_free: &["crosstalk.coupling"],
        refine_free: &[],
        diagnosis: Diagnosis::NotDiagnosable("no signature of a shared supply yet: it slows every fill at once, like a longer pressure lag"),
        params: &[p("coupling", "1", Per::Scalar, &[0.25], 0.0, 10.0,
                    "filling slows by 1 / (1 + coupling * total demanded inflow / max_rate)")],
    },
    EffectSpec {
        name: "encoder_delay",
        summary: "latency of the joint encoders (their electronics and bus): the measured angles lag the arm by a dead time, while the pressure sensors do not; the mechanics here see the pressures that long late, which is the same to the measurements wherever the pressures do not depend on the motion (every effect but air), and lets a model anchored at measured rows predict from them",
        scale_doc: "multiplies delay_ms",
        source: "sim2's encoder latency (4-9 ms); the valve's dead time is `delay`: this one lags the angles behind the measured pressures, that one the pressures behind the commands",
        in_ideal: false,
        in_realistic: false,
        default_free: &["encoder_delay.delay_ms"],
        refine_free: &[],
        diagnosis: Diagnosis::NotDiagnosable("not yet a candidate: refitted on the training recording's last 30 %, a latency stands in for a thermal drift that grows over the recording (pam's arm with friction and drift: p 9e-22 on the validation split, 0.3 % on the held-out test), and on the second simulator it was significant in 2 of 6 cases (at twice its 4-9 ms; the largest gain in all 6, the valves' delay never flagged); calibrate with --with encoder_delay when your encoders lag"),
        params: &[p("delay_ms", "ms", Per::Scalar, &[6.0], 0.0, 100.0,
                    "dead time by which the measured angles lag the measured pressures")],
    },
    EffectSpec {
        name: "quantization",
        summary: "encoder quantisation of the measured joint angles",
        scale_doc: "multiplies resolution",
        source: "thesis 2.2.1 (about 0.07 deg) and 3.3 (0.036 deg)",
        in_ideal: false,
        in_realistic: true,
        default_free: &[],
        refine_free: &[],
        diagnosis: Diagnosis::Sensor,
        params: &[p("resolution", "deg", Per::Joint, &[0.036], 1e-6, 10.0, "angle per encoder count")],
    },
    EffectSpec {
        name: "pressure_noise",
        summary: "white Gaussian noise of the pressure sensors",
        scale_doc: "multiplies sigma",
        source: "plausible for the piezo-resistive pressure sensors of the robot",
        in_ideal: false,
        in_realistic: true,
        default_free: &[],
        refine_free: &[],
        diagnosis: Diagnosis::Sensor,
        params: &[p("sigma", "bar", Per::Scalar, &[0.008], 0.0, 1.0, "standard deviation per sample")],
    },
];

pub fn effect_spec(name: &str) -> Option<&'static EffectSpec> {
    EFFECTS.iter().find(|e| e.name == name)
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EffectConfig {
    pub enabled: bool,
    pub scale: f64,
    pub params: BTreeMap<String, Vec<f64>>,
}

/// A full, validated plant configuration: every effect and arm parameter present.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlantConfig {
    pub preset: String,
    pub arm: BTreeMap<String, Vec<f64>>,
    pub effects: BTreeMap<String, EffectConfig>,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ConfigError {
    #[error("unknown preset `{0}` (known: ideal, realistic)")]
    UnknownPreset(String),
    #[error("unknown effect `{0}` (known: {1})")]
    UnknownEffect(String, String),
    #[error("effect `{effect}` has no parameter `{param}` (known: {known})")]
    UnknownParam {
        effect: String,
        param: String,
        known: String,
    },
    #[error("`{what}` = {value} is out of range [{min}, {max}]")]
    OutOfRange {
        what: String,
        value: f64,
        min: f64,
        max: f64,
    },
    #[error("`{what}` takes 1 or {n} values, got {got}")]
    WrongLength { what: String, n: usize, got: usize },
    #[error("{0}")]
    Invalid(String),
    #[error("line {line}: {msg}")]
    Toml { line: usize, msg: String },
}

fn broadcast(v: &[f64], n: usize) -> Vec<f64> {
    if v.len() == 1 {
        vec![v[0]; n]
    } else {
        v.to_vec()
    }
}

fn defaults(specs: &[ParamSpec]) -> BTreeMap<String, Vec<f64>> {
    specs
        .iter()
        .map(|s| (s.name.to_string(), broadcast(s.default, s.per.len())))
        .collect()
}

fn known(specs: &[ParamSpec]) -> String {
    specs.iter().map(|s| s.name).collect::<Vec<_>>().join(", ")
}

/// What a plant file may say, before validation. Numbers or arrays of numbers.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    preset: Option<String>,
    #[serde(default)]
    arm: BTreeMap<String, toml::Value>,
    #[serde(default)]
    effects: BTreeMap<String, RawEffect>,
}

#[derive(Debug, Deserialize)]
struct RawEffect {
    enabled: Option<bool>,
    scale: Option<f64>,
    #[serde(flatten)]
    params: BTreeMap<String, toml::Value>,
}

fn numbers(what: &str, v: &toml::Value) -> Result<Vec<f64>, ConfigError> {
    let one = |x: &toml::Value| match x {
        toml::Value::Float(f) => Ok(*f),
        toml::Value::Integer(i) => Ok(*i as f64),
        _ => Err(ConfigError::Invalid(format!(
            "`{what}` must be a number or an array of numbers"
        ))),
    };
    match v {
        toml::Value::Array(a) => a.iter().map(one).collect(),
        x => Ok(vec![one(x)?]),
    }
}

fn set_param(
    specs: &[ParamSpec],
    map: &mut BTreeMap<String, Vec<f64>>,
    owner: &str,
    name: &str,
    value: &toml::Value,
) -> Result<(), ConfigError> {
    let Some(spec) = specs.iter().find(|s| s.name == name) else {
        return Err(ConfigError::UnknownParam {
            effect: owner.to_string(),
            param: name.to_string(),
            known: known(specs),
        });
    };
    let what = format!("{owner}.{name}");
    let v = numbers(&what, value)?;
    let n = spec.per.len();
    if v.len() != 1 && v.len() != n {
        return Err(ConfigError::WrongLength {
            what,
            n,
            got: v.len(),
        });
    }
    map.insert(name.to_string(), broadcast(&v, n));
    Ok(())
}

/// The arm's own parameters that a lab cannot read off a datasheet (the rest, lengths,
/// radius, pressure range and joint limits, are known from the design).
pub static ARM_UNKNOWN: &[&str] = &["arm.inertia", "arm.lever", "arm.rest_contraction"];

/// The base model's parameters that a lab cannot read off a datasheet (`arm.NAME` or
/// `EFFECT.NAME`): [`ARM_UNKNOWN`] and the calibrated-by-default parameters of every effect
/// of the `ideal` preset (pressure lags and flow limit, the force law's coefficients,
/// force-velocity, viscous damping, gravity). What differs from robot to robot of one
/// design, what `pam record --perturb-arm` draws anew and what `pam calibrate` learns by
/// default.
pub fn unknown_to_a_lab() -> impl Iterator<Item = &'static str> {
    ARM_UNKNOWN.iter().copied().chain(
        EFFECTS
            .iter()
            .filter(|e| e.in_ideal)
            .flat_map(|e| e.default_free.iter().copied()),
    )
}

impl PlantConfig {
    /// This arm with every value of [`unknown_to_a_lab`] multiplied by its own factor drawn
    /// uniformly in `[1 - fraction, 1 + fraction]` (seeded; element by element for per-joint
    /// and per-muscle values) and clamped to the parameter's range: another robot of the
    /// same design. `fraction` 0 is the identity.
    pub fn perturbed(&self, fraction: f64, seed: u64) -> Result<PlantConfig, ConfigError> {
        if !(0.0..1.0).contains(&fraction) {
            return Err(ConfigError::Invalid(format!(
                "the arm perturbation {fraction} must lie in [0, 1)"
            )));
        }
        let mut c = self.clone();
        if fraction == 0.0 {
            return Ok(c);
        }
        let mut rng = crate::rng::Rng::stream(seed, 0xa11);
        for name in unknown_to_a_lab() {
            let (group, param) = name.split_once('.').expect("GROUP.NAME");
            let (spec, values) = if group == "arm" {
                (ARM.iter().find(|s| s.name == param), c.arm.get_mut(param))
            } else {
                (
                    effect_spec(group).and_then(|e| e.params.iter().find(|s| s.name == param)),
                    c.effects
                        .get_mut(group)
                        .and_then(|e| e.params.get_mut(param)),
                )
            };
            let (Some(spec), Some(values)) = (spec, values) else {
                unreachable!("unknown_to_a_lab names a parameter of the tables: {name}");
            };
            for v in values.iter_mut() {
                let f = 1.0 + fraction * (2.0 * rng.uniform() - 1.0);
                *v = (*v * f).clamp(spec.min, spec.max);
            }
        }
        c.validate()?;
        Ok(c)
    }

    pub fn preset(name: &str) -> Result<PlantConfig, ConfigError> {
        let ideal = match name {
            "ideal" => true,
            "realistic" => false,
            other => return Err(ConfigError::UnknownPreset(other.to_string())),
        };
        Ok(PlantConfig {
            preset: name.to_string(),
            arm: defaults(ARM),
            effects: EFFECTS
                .iter()
                .map(|e| {
                    (
                        e.name.to_string(),
                        EffectConfig {
                            enabled: if ideal { e.in_ideal } else { e.in_realistic },
                            scale: 1.0,
                            params: defaults(e.params),
                        },
                    )
                })
                .collect(),
        })
    }

    /// Parses a plant file's text: the preset, then the file's overrides, then validation.
    pub fn from_toml(text: &str) -> Result<PlantConfig, ConfigError> {
        let raw: RawFile = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].lines().count().max(1))
                .unwrap_or(0);
            ConfigError::Toml {
                line,
                msg: e
                    .message()
                    .lines()
                    .next()
                    .unwrap_or("invalid TOML")
                    .to_string(),
            }
        })?;
        let mut cfg = PlantConfig::preset(raw.preset.as_deref().unwrap_or("realistic"))?;
        for (k, v) in &raw.arm {
            set_param(ARM, &mut cfg.arm, "arm", k, v)?;
        }
        for (name, raw_e) in &raw.effects {
            let spec = effect_spec(name).ok_or_else(|| {
                ConfigError::UnknownEffect(
                    name.clone(),
                    EFFECTS
                        .iter()
                        .map(|e| e.name)
                        .collect::<Vec<_>>()
                        .join(", "),
                )
            })?;
            let e = cfg.effects.get_mut(name).expect("every effect is present");
            if let Some(en) = raw_e.enabled {
                e.enabled = en;
            }
            if let Some(s) = raw_e.scale {
                e.scale = s;
            }
            for (k, v) in &raw_e.params {
                set_param(spec.params, &mut e.params, name, k, v)?;
            }
        }
        cfg.validate()?;
        Ok(cfg)
    }

    /// Switches effects on or off by name (for `--with` / `--without`).
    pub fn set_enabled(&mut self, name: &str, enabled: bool) -> Result<(), ConfigError> {
        match self.effects.get_mut(name) {
            Some(e) => {
                e.enabled = enabled;
                Ok(())
            }
            None => Err(ConfigError::UnknownEffect(
                name.to_string(),
                EFFECTS
                    .iter()
                    .map(|e| e.name)
                    .collect::<Vec<_>>()
                    .join(", "),
            )),
        }
    }

    /// Set an effect's `scale` (what it multiplies: see the effect's `scale_doc`).
    pub fn set_scale(&mut self, name: &str, scale: f64) -> Result<(), ConfigError> {
        if !(0.0..=100.0).contains(&scale) {
            return Err(ConfigError::OutOfRange {
                what: format!("{name}.scale"),
                value: scale,
                min: 0.0,
                max: 100.0,
            });
        }
        match self.effects.get_mut(name) {
            Some(e) => {
                e.scale = scale;
                Ok(())
            }
            None => {
                // The same error as for an unknown name in `set_enabled`.
                self.set_enabled(name, true)
            }
        }
    }

    pub fn validate(&self) -> Result<(), ConfigError> {
        let check = |what: String, v: f64, s: &ParamSpec| {
            if !(v >= s.min && v <= s.max) {
                Err(ConfigError::OutOfRange {
                    what,
                    value: v,
                    min: s.min,
                    max: s.max,
                })
            } else {
                Ok(())
            }
        };
        for s in ARM {
            for &v in &self.arm[s.name] {
                check(format!("arm.{}", s.name), v, s)?;
            }
        }
        for spec in EFFECTS {
            let e = &self.effects[spec.name];
            if !(e.scale >= 0.0 && e.scale <= 100.0) {
                return Err(ConfigError::OutOfRange {
                    what: format!("{}.scale", spec.name),
                    value: e.scale,
                    min: 0.0,
                    max: 100.0,
                });
            }
            for s in spec.params {
                for &v in &e.params[s.name] {
                    check(format!("{}.{}", spec.name, s.name), v, s)?;
                }
            }
        }
        let (lo, hi) = (&self.arm["p_min"], &self.arm["p_max"]);
        if let Some(m) = (0..N_MUSCLES).find(|&m| lo[m] >= hi[m]) {
            return Err(ConfigError::Invalid(format!(
                "arm.p_min ({}) must be below arm.p_max ({}) for muscle {m}",
                lo[m], hi[m]
            )));
        }
        let f = &self.effects["friction"].params;
        if let Some(j) = (0..N_JOINTS).find(|&j| f["stiction"][j] < f["coulomb"][j]) {
            return Err(ConfigError::Invalid(format!(
                "friction.stiction must be at least friction.coulomb (joint {j})"
            )));
        }
        Ok(())
    }

    /// The value of an effect's parameter, 0-th element (scalars).
    pub fn scalar(&self, effect: &str, param: &str) -> f64 {
        self.effects[effect].params[param][0]
    }

    pub fn enabled(&self, effect: &str) -> bool {
        self.effects[effect].enabled
    }

    /// Canonical TOML of the whole configuration (provenance; reads back to the same config).
    pub fn to_toml(&self) -> String {
        let mut s = format!("preset = \"{}\"\n\n[arm]\n", self.preset);
        let list = |v: &[f64]| {
            if v.len() == 1 {
                fmt_f(v[0])
            } else {
                format!(
                    "[{}]",
                    v.iter().map(|x| fmt_f(*x)).collect::<Vec<_>>().join(", ")
                )
            }
        };
        for (k, v) in &self.arm {
            s += &format!("{k} = {}\n", list(v));
        }
        for (name, e) in &self.effects {
            s += &format!(
                "\n[effects.{name}]\nenabled = {}\nscale = {}\n",
                e.enabled,
                fmt_f(e.scale)
            );
            for (k, v) in &e.params {
                s += &format!("{k} = {}\n", list(v));
            }
        }
        s
    }
}

/// f64 for TOML: always with a decimal point or exponent, shortest round-trip digits.
fn fmt_f(x: f64) -> String {
    let s = format!("{x:?}");
    if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        format!("{s}.0")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_differ_only_in_switches() {
        let r = PlantConfig::preset("realistic").unwrap();
        let i = PlantConfig::preset("ideal").unwrap();
        for e in EFFECTS {
            assert_eq!(r.enabled(e.name), e.in_realistic, "{}", e.name);
        }
        assert!(!r.enabled("two_link") && r.enabled("thermal"));
        assert!(!i.enabled("thermal") && !i.enabled("hysteresis") && i.enabled("mckibben"));
        for (k, e) in &r.effects {
            assert_eq!(e.params, i.effects[k].params);
        }
        r.validate().unwrap();
    }

    #[test]
    fn toml_round_trip_and_overrides() {
        let c = PlantConfig::from_toml(
            "preset = \"ideal\"\n[arm]\ninertia = 0.02\n[effects.delay]\nenabled = true\ndelay_ms = 20\n",
        )
        .unwrap();
        assert_eq!(c.arm["inertia"], vec![0.02; 4]);
        assert!(c.enabled("delay") && !c.enabled("thermal"));
        assert_eq!(c.scalar("delay", "delay_ms"), 20.0);
        assert_eq!(PlantConfig::from_toml(&c.to_toml()).unwrap(), c);
    }

    #[test]
    fn bad_files_say_what_is_wrong() {
        let e = PlantConfig::from_toml("[effects.warp]\nenabled = true\n").unwrap_err();
        assert!(
            matches!(e, ConfigError::UnknownEffect(ref n, _) if n == "warp"),
            "{e}"
        );
        let e = PlantConfig::from_toml("[effects.delay]\ndelay_ms = -3\n").unwrap_err();
        assert!(e.to_string().contains("delay.delay_ms"), "{e}");
        let e = PlantConfig::from_toml("[effects.delay]\nlag = 3\n").unwrap_err();
        assert!(matches!(e, ConfigError::UnknownParam { .. }), "{e}");
        let e = PlantConfig::from_toml("[arm]\ninertia = [1, 2]\n").unwrap_err();
        assert!(
            matches!(e, ConfigError::WrongLength { n: 4, got: 2, .. }),
            "{e}"
        );
        let e = PlantConfig::from_toml("[arm\n").unwrap_err();
        assert!(matches!(e, ConfigError::Toml { line: 1, .. }), "{e}");
        let e = PlantConfig::from_toml("[arm]\np_min = 3.5\n").unwrap_err();
        assert!(e.to_string().contains("p_min"), "{e}");
    }

    #[test]
    fn a_perturbed_arm_moves_only_what_a_lab_cannot_read_off_a_datasheet() {
        let base = PlantConfig::preset("ideal").unwrap();
        assert_eq!(base.perturbed(0.0, 3).unwrap(), base);
        let a = base.perturbed(0.3, 3).unwrap();
        assert_eq!(a, base.perturbed(0.3, 3).unwrap(), "same seed, same arm");
        assert_ne!(
            a,
            base.perturbed(0.3, 4).unwrap(),
            "another seed, another arm"
        );
        let listed =
            |group: &str, name: &str| unknown_to_a_lab().any(|u| u == format!("{group}.{name}"));
        let (mut moved, mut max_dev) = (0, 0.0f64);
        let mut compare = |group: &str, name: &str, was: &[f64], now: &[f64]| {
            for (x, y) in was.iter().zip(now) {
                if listed(group, name) {
                    if *x != 0.0 {
                        let dev = (y / x - 1.0).abs();
                        assert!(dev <= 0.3 + 1e-12, "{group}.{name}: {x} -> {y}");
                        max_dev = max_dev.max(dev);
                        moved += usize::from(dev > 0.0);
                    }
                } else {
                    assert_eq!(x, y, "{group}.{name} is on the datasheet and must not move");
                }
            }
        };
        for (name, v) in &base.arm {
            compare("arm", name, v, &a.arm[name]);
        }
        for (e, c) in &base.effects {
            assert_eq!(c.enabled, a.effects[e].enabled);
            for (name, v) in &c.params {
                compare(e, name, v, &a.effects[e].params[name]);
            }
        }
        // inertia 4 + lever 4 + rest contraction 8 + tau 8 + max_rate, epsilon, rubber
        // stiffness, v_max 1 each + damping 4 + gravity 3 (on joint 0 it is 0) values drawn.
        assert_eq!(moved, 35);
        assert!(max_dev > 0.2, "the draws span the range: {max_dev}");
        assert!(base.perturbed(1.0, 1).is_err());
    }
}
