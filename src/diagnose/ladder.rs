//! The ladder: add the missing effects one at a time and show the held-out error falling.
//! A physics model's ladder is forward selection by refitting ([`by_refit`]); a GP's adds
//! what its screen finds significant ([`by_screen`]).

use serde::Serialize;

use super::candidates::{candidates, enable, gp_terms};
use super::model::{gp_errors, GP_CUTOFF_HZ};
use super::refit::{fit, missing, refit_check, RefitReport};
use super::{diagnose, mean_of, Model, Options, Report};
use crate::data::{Table, N_JOINTS};
use crate::dynamics::DynamicsModel;
use crate::physics::{
    calibrate, default_free_of, nrmse, rollout, CalibrateOptions, FitReport, PhysicsModel,
    Prepared, Rollout,
};
use crate::rng::Rng;

/// One step of the ladder.
#[derive(Debug, Clone, Serialize)]
pub struct LadderStep {
    pub step: usize,
    /// The effect added (None for the starting model).
    pub added: Option<String>,
    pub effects: Vec<String>,
    /// Held-out horizon NRMSE per joint and its mean.
    pub nrmse: [f64; N_JOINTS],
    pub mean_nrmse: f64,
    /// Paired sign-flip test of the fall against the previous step.
    pub p_value: Option<f64>,
    pub accepted: bool,
    pub fit: Option<FitReport>,
}

/// Mean squared range-normalised horizon error per block of the held-out data.
fn block_mse(data: &Prepared, r: &Rollout, block: usize) -> Vec<f64> {
    let ranges: [f64; N_JOINTS] = std::array::from_fn(|j| data.range_of_joint(j));
    let mut out = Vec::new();
    let (mut s, mut k) = (0.0, 0usize);
    for i in 0..data.n {
        if r.valid[i] {
            for j in 0..N_JOINTS {
                let e = (data.q[i][j] - r.q[i][j]) / ranges[j];
                if e.is_finite() {
                    s += e * e;
                    k += 1;
                }
            }
        }
        if (i + 1) % block == 0 && k > 0 {
            out.push(s / k as f64);
            s = 0.0;
            k = 0;
        }
    }
    out
}

/// One-sided paired sign-flip test that `after` is below `before` on average.
fn paired_test(before: &[f64], after: &[f64], b: usize, rng: &mut Rng) -> f64 {
    let d: Vec<f64> = before.iter().zip(after).map(|(x, y)| x - y).collect();
    let obs: f64 = d.iter().sum();
    let mut ge = 0;
    for _ in 0..b {
        let s: f64 = d
            .iter()
            .map(|x| if rng.below(2) == 0 { *x } else { -*x })
            .sum();
        if s >= obs {
            ge += 1;
        }
    }
    (1 + ge) as f64 / (1 + b) as f64
}

/// The ladder: add the most evident significant effect, refit on `train` (a physics model
/// is recalibrated with the effect switched on; a GP is refitted with the features that
/// carry it, [`gp_terms`]), keep the step if a paired sign-flip test over blocks says the
/// held-out error fell (p <= alpha and at least 2 %), else try the next candidate; stop when
/// no candidate is left. The error is the horizon NRMSE for a physics model and the
/// one-step NRMSE for a GP.
#[allow(clippy::too_many_arguments)]
pub fn by_screen(
    model: &Model,
    train: &Table,
    test: &Table,
    opts: &Options,
    train_path: &str,
    model_path: &str,
    max_steps: usize,
    mut log: impl FnMut(&str),
) -> Result<(Vec<LadderStep>, Model, Vec<Report>), String> {
    let cutoff = match model {
        Model::Physics(m) => m.cutoff_hz,
        Model::Gp(_) => GP_CUTOFF_HZ,
    };
    let test_data = Prepared::from_table(test, cutoff)?;
    let train_data = Prepared::from_table(train, cutoff)?;
    let evaluate = |m: &Model| -> Result<([f64; N_JOINTS], Vec<f64>), String> {
        match m {
            Model::Physics(pm) => {
                let r = rollout(&pm.config()?, &test_data, Some(opts.horizon.max(1)));
                Ok((nrmse(&test_data, &r), block_mse(&test_data, &r, opts.block)))
            }
            Model::Gp(g) => gp_errors(g, test, &test_data, opts.block),
        }
    };
    let mut current = model.clone();
    let (first, mut prev_blocks) = evaluate(&current)?;
    let effects_of = |m: &Model, added: &[String]| match m {
        Model::Physics(pm) => pm.effects(),
        Model::Gp(_) => added.to_vec(),
    };
    let mut added: Vec<String> = Vec::new();
    let mut steps = vec![LadderStep {
        step: 0,
        added: None,
        effects: effects_of(&current, &added),
        nrmse: first,
        mean_nrmse: mean_of(&first),
        p_value: None,
        accepted: true,
        fit: match &current {
            Model::Physics(pm) => pm.fit.clone(),
            Model::Gp(_) => None,
        },
    }];
    let mut reports = Vec::new();
    let mut rng = Rng::stream(opts.seed, 0x1add);
    let mut tried: Vec<String> = Vec::new();
    for _ in 1..=max_steps {
        let rep = diagnose(&current, test, opts, Some(train_path), model_path)?;
        // A GP can also take lagged states for a missing state.
        let addable = |name: &str| {
            candidates().any(|c| c == name)
                || (name == "missing-state" && matches!(current, Model::Gp(_)))
        };
        let queue: Vec<String> = rep
            .effects
            .iter()
            .filter(|e| e.significant && addable(&e.name) && !tried.contains(&e.name))
            .map(|e| e.name.clone())
            .collect();
        reports.push(rep);
        if queue.is_empty() {
            log("ladder: no further significant effect; stop");
            break;
        }
        // The strongest candidate first; a rejected one gives way to the next.
        let mut taken = false;
        for e in queue {
            tried.push(e.clone());
            log(&format!(
                "ladder step {}: adding {e}, {}",
                steps.len(),
                if matches!(current, Model::Gp(_)) {
                    "refitting"
                } else {
                    "recalibrating"
                }
            ));
            let (next, fit) = match &current {
                Model::Physics(pm) => {
                    let mut cfg = pm.config()?;
                    enable(&mut cfg, &e);
                    let mut free = pm.free.clone();
                    free.extend(default_free_of(&cfg, &e));
                    let copts = CalibrateOptions {
                        horizon: pm.horizon,
                        ..CalibrateOptions::default()
                    };
                    let (fitted, fit) = calibrate(&cfg, &train_data, &mut free, &copts, |_, _| {})?;
                    let mut m = PhysicsModel::new(&fitted, free, pm.cutoff_hz, pm.horizon);
                    m.fit = Some(fit.clone());
                    m.data = pm.data.clone();
                    m.provenance = pm.provenance.clone();
                    (Model::Physics(m), Some(fit))
                }
                Model::Gp(g) => {
                    let refit = crate::data::features::FeatureSpec::parse(&g.features)
                        .and_then(|spec| spec.extended(gp_terms(&e)))
                        .and_then(|spec| DynamicsModel::fit(train, &g.fit_spec(spec)));
                    match refit {
                        Ok(mut m) => {
                            m.provenance = g.provenance.clone();
                            m.provenance
                                .insert("training_data".into(), train_path.to_string());
                            (Model::Gp(m), None)
                        }
                        Err(why) => {
                            log(&format!("ladder: cannot add {e} to the GP: {why}"));
                            continue;
                        }
                    }
                }
            };
            let (after, blocks) = match (evaluate(&next), &next) {
                (Ok(v), _) => v,
                (Err(why), Model::Gp(_)) => {
                    log(&format!("ladder: cannot evaluate the GP with {e}: {why}"));
                    continue;
                }
                (Err(why), _) => return Err(why),
            };
            let p = paired_test(&prev_blocks, &blocks, 999, &mut rng);
            let last = steps.iter().rev().find(|s| s.accepted).expect("step 0");
            let gain = 1.0 - mean_of(&after) / mean_of(&last.nrmse);
            let accepted = p <= opts.alpha && gain >= 0.02;
            let mut with = added.clone();
            with.push(e.clone());
            let mut effects = effects_of(&next, &with);
            effects.sort();
            steps.push(LadderStep {
                step: steps.len(),
                added: Some(e.clone()),
                effects,
                nrmse: after,
                mean_nrmse: mean_of(&after),
                p_value: Some(p),
                accepted,
                fit,
            });
            if !accepted {
                log(&format!(
                    "ladder: adding {e} does not lower the held-out error significantly \
                     (p = {p:.3}, {:.1}%)",
                    100.0 * gain
                ));
                continue;
            }
            current = next;
            added = with;
            prev_blocks = blocks;
            taken = true;
            break;
        }
        if !taken {
            log("ladder: no significant effect lowers the held-out error; stop");
            break;
        }
    }
    Ok((steps, current, reports))
}

/// The ladder of a physics model by forward selection: at each step every remaining
/// candidate is refitted and tested on the training recording's validation split
/// ([`refit_check`]), the significant one with the largest gain is added and the model
/// recalibrated on the whole training recording, and the held-out test error is reported;
/// it stops when no candidate's Holm-corrected gain is significant. Returns the steps, the
/// final model and each step's refit check.
#[allow(clippy::too_many_arguments)]
pub fn by_refit(
    model: &PhysicsModel,
    train: &Table,
    test: &Table,
    alpha: f64,
    min_gain: f64,
    budget: &CalibrateOptions,
    max_steps: usize,
    progress: &mut (dyn FnMut(usize, usize, &str) + Send),
    log: &mut dyn FnMut(&str),
) -> Result<(Vec<LadderStep>, PhysicsModel, Vec<RefitReport>), String> {
    let test_d = Prepared::from_table(test, model.cutoff_hz)?;
    let train_d = Prepared::from_table(train, model.cutoff_hz)?;
    let h = model.horizon.max(1);
    let test_nrmse = |m: &PhysicsModel| -> Result<[f64; N_JOINTS], String> {
        Ok(nrmse(&test_d, &rollout(&m.config()?, &test_d, Some(h))))
    };
    let first = test_nrmse(model)?;
    let mut steps = vec![LadderStep {
        step: 0,
        added: None,
        effects: model.effects(),
        nrmse: first,
        mean_nrmse: mean_of(&first),
        p_value: None,
        accepted: true,
        fit: model.fit.clone(),
    }];
    let mut current = model.clone();
    let mut checks = Vec::new();
    for step in 1..=max_steps {
        let cands = missing(&current);
        if cands.is_empty() {
            log("ladder: every candidate is in the model; stop");
            break;
        }
        log(&format!(
            "ladder step {step}: refitting {} candidates on the training split",
            cands.len()
        ));
        let check = refit_check(
            &current,
            train,
            Some(test),
            &cands,
            alpha,
            min_gain,
            budget,
            progress,
        )?;
        let best = check.significant().next().map(|c| c.effect.clone());
        let p = check.significant().next().map(|c| c.p_holm);
        checks.push(check);
        let Some(e) = best else {
            log("ladder: no candidate's corrected gain is significant; stop");
            break;
        };
        log(&format!(
            "ladder step {step}: adding {e}, recalibrating on the whole training recording"
        ));
        let (fitted, free, rep) =
            match fit(&current.config()?, &current, Some(&e), &train_d, budget) {
                Ok(f) => f,
                Err(why) => {
                    log(&format!(
                        "ladder: {e} cannot be fitted on the whole recording ({why}); stop"
                    ));
                    break;
                }
            };
        let mut next = PhysicsModel::new(&fitted, free, current.cutoff_hz, current.horizon);
        next.fit = Some(rep.clone());
        next.data = current.data.clone();
        next.provenance = current.provenance.clone();
        let after = test_nrmse(&next)?;
        let mut effects = next.effects();
        effects.sort();
        steps.push(LadderStep {
            step,
            added: Some(e),
            effects,
            nrmse: after,
            mean_nrmse: mean_of(&after),
            p_value: p,
            accepted: true,
            fit: Some(rep),
        });
        current = next;
    }
    Ok((steps, current, checks))
}
