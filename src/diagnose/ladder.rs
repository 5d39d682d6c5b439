//! The ladder: add the missing effects one at a time and show the held-out error falling.
//! A physics model's ladder is stepwise selection by refitting ([`by_refit`]); a GP's adds
//! what its screen finds significant ([`by_screen`]).

use serde::Serialize;

use super::candidates::{candidates, enable, gp_terms};
use super::model::{gp_errors, GP_CUTOFF_HZ};
use super::refit::{fit, missing, refit_check, Fit, RefitReport};
use super::{diagnose, mean_of, DiagnoseError, Model, Options, Report};
use crate::data::{Table, N_JOINTS};
use crate::model::dynamics::DynamicsModel;
use crate::model::physics::{
    calibrate, free_with, nrmse, rollout, CalibrateOptions, FitReport, ModelFileError,
    PhysicsModel, Prepared, Rollout,
};
use crate::rng::Rng;

/// One step of the ladder.
#[derive(Debug, Clone, Serialize)]
pub struct LadderStep {
    pub step: usize,
    /// The effect added (None for the starting model and for a removal).
    pub added: Option<String>,
    /// The effect removed: added at an earlier step, it no longer lowers the error once
    /// the effects added since are in the model (None for every other step).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub removed: Option<String>,
    pub effects: Vec<String>,
    /// Held-out horizon NRMSE per joint and its mean.
    pub nrmse: [f64; N_JOINTS],
    pub mean_nrmse: f64,
    /// Paired sign-flip test of the fall against the previous step.
    pub p_value: Option<f64>,
    /// For a removal: the validation gain of adding the effect back to the model without it
    /// (below the margin an addition must clear; -inf, and JSON null, when that refit failed).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gain_back: Option<f64>,
    pub accepted: bool,
    pub fit: Option<FitReport>,
}

impl LadderStep {
    /// What the step changed: `+effect`, `-effect` or `start`, with `gap` between the sign
    /// and the name (the text report writes `+ friction`, the plot `+friction`).
    pub fn label(&self, gap: &str) -> String {
        match (&self.added, &self.removed) {
            (Some(a), _) => format!("+{gap}{a}"),
            (None, Some(r)) => format!("-{gap}{r}"),
            (None, None) => "start".to_string(),
        }
    }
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
) -> Result<(Vec<LadderStep>, Model, Vec<Report>), DiagnoseError> {
    let cutoff = match model {
        Model::Physics(m) => m.cutoff_hz,
        Model::Gp(_) => GP_CUTOFF_HZ,
    };
    let test_data = Prepared::from_table(test, cutoff)?;
    let train_data = Prepared::from_table(train, cutoff)?;
    let evaluate = |m: &Model| -> Result<([f64; N_JOINTS], Vec<f64>), DiagnoseError> {
        match m {
            Model::Physics(pm) => {
                let r = rollout(&pm.config()?, &test_data, Some(opts.horizon.max(1)));
                Ok((nrmse(&test_data, &r), block_mse(&test_data, &r, opts.block)))
            }
            Model::Gp(g) => Ok(gp_errors(g, test, &test_data, opts.block)?),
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
        removed: None,
        effects: effects_of(&current, &added),
        nrmse: first,
        mean_nrmse: mean_of(&first),
        p_value: None,
        gain_back: None,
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
                    let mut free = free_with(&cfg, &pm.free, &e);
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
                        .map_err(DiagnoseError::from)
                        .and_then(|spec| Ok(DynamicsModel::fit(train, &g.fit_spec(spec))?));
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
                removed: None,
                effects,
                nrmse: after,
                mean_nrmse: mean_of(&after),
                p_value: Some(p),
                gain_back: None,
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

/// The ladder of a physics model by stepwise selection: at each step every remaining
/// candidate is refitted and tested on the training recording's validation split
/// ([`refit_check`]), the one named (the significant one with the largest gain, unless it
/// gave way at its limit) is added and the model recalibrated on the whole training
/// recording, and the held-out test error is reported;
/// it stops when no candidate's Holm-corrected gain is significant. After each addition,
/// every effect the ladder added before is tested by the same rule as if it were added
/// back to the model without it ([`backward_check`]); the weakest one that no longer
/// passes, with an estimated gain below the margin, is removed (a step of its own) and not
/// offered again. Forward selection alone keeps an effect that stood in for one found later
/// (a delay that took up part of a drift). `max_steps` bounds the additions (a removal
/// follows the addition it answers).
/// Returns the steps, the final model and each forward step's refit check.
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
) -> Result<(Vec<LadderStep>, PhysicsModel, Vec<RefitReport>), DiagnoseError> {
    let test_d = Prepared::from_table(test, model.cutoff_hz)?;
    let train_d = Prepared::from_table(train, model.cutoff_hz)?;
    let h = model.horizon.max(1);
    let test_nrmse = |m: &PhysicsModel| -> Result<[f64; N_JOINTS], ModelFileError> {
        Ok(nrmse(&test_d, &rollout(&m.config()?, &test_d, Some(h))))
    };
    let first = test_nrmse(model)?;
    let mut steps = vec![LadderStep {
        step: 0,
        added: None,
        removed: None,
        effects: model.effects(),
        nrmse: first,
        mean_nrmse: mean_of(&first),
        p_value: None,
        gain_back: None,
        accepted: true,
        fit: model.fit.clone(),
    }];
    // A step's model (fitted on the whole training recording, `current`'s data and
    // provenance) and its row with the held-out error.
    let settle = |current: &PhysicsModel,
                  (fitted, free, rep): Fit,
                  step: usize,
                  added: Option<String>,
                  removed: Option<String>,
                  p_value: Option<f64>,
                  gain_back: Option<f64>|
     -> Result<(PhysicsModel, LadderStep), ModelFileError> {
        let mut next = PhysicsModel::new(&fitted, free, current.cutoff_hz, current.horizon);
        next.fit = Some(rep.clone());
        next.data = current.data.clone();
        next.provenance = current.provenance.clone();
        let after = test_nrmse(&next)?;
        let mut effects = next.effects();
        effects.sort();
        let row = LadderStep {
            step,
            added,
            removed,
            effects,
            nrmse: after,
            mean_nrmse: mean_of(&after),
            p_value,
            gain_back,
            accepted: true,
            fit: Some(rep),
        };
        Ok((next, row))
    };
    let mut current = model.clone();
    let mut checks = Vec::new();
    // What the ladder added (in order) and removed (never offered again).
    let mut added: Vec<String> = Vec::new();
    let mut removed: Vec<String> = Vec::new();
    let mut step = 0;
    while added.len() + removed.len() < max_steps {
        step += 1;
        let cands: Vec<&str> = missing(&current)
            .into_iter()
            .filter(|c| !removed.iter().any(|r| r == c))
            .collect();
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
        let (next, done) = settle(
            &current,
            (fitted, free, rep),
            step,
            Some(e.clone()),
            None,
            p,
            None,
        )?;
        steps.push(done);
        current = next;
        added.push(e);
        if added.len() < 2 {
            continue;
        }
        let earlier = &added[..added.len() - 1];
        log(&format!(
            "ladder step {step}: checking that {} still lower{} the error",
            earlier.join(", "),
            if earlier.len() == 1 { "s" } else { "" }
        ));
        let Some((a, p, gain, without)) = backward_check(
            &current, earlier, train, test, alpha, min_gain, budget, progress,
        )?
        else {
            continue;
        };
        step += 1;
        let back = if gain.is_finite() {
            format!(
                "it lowers the validation error by {:.1} %, p Holm {p:.2}: no longer \
                 significant, and below the {:.0} % an addition must clear",
                100.0 * gain,
                100.0 * min_gain
            )
        } else {
            "its refit failed: it is not shown to lower the error".to_string()
        };
        log(&format!(
            "ladder step {step}: removing {a} (added back, {back}), recalibrating on the whole \
             training recording"
        ));
        let (fitted, free, rep) = match fit(&without.config()?, &without, None, &train_d, budget) {
            Ok(f) => f,
            Err(why) => {
                log(&format!(
                    "ladder: the model without {a} cannot be fitted on the whole recording \
                     ({why}); stop"
                ));
                break;
            }
        };
        let (next, done) = settle(
            &current,
            (fitted, free, rep),
            step,
            None,
            Some(a.clone()),
            Some(p),
            Some(gain),
        )?;
        steps.push(done);
        current = next;
        added.retain(|x| *x != a);
        removed.push(a);
    }
    Ok((steps, current, checks))
}

/// `model` without the effect `e`: switched off, its free parameters dropped.
fn without_effect(model: &PhysicsModel, e: &str) -> Result<PhysicsModel, ModelFileError> {
    let mut cfg = model.config()?;
    if let Some(spec) = cfg.effects.get_mut(e) {
        spec.enabled = false;
    }
    let free = model
        .free
        .iter()
        .filter(|f| f.effect != e)
        .cloned()
        .collect();
    let mut m = PhysicsModel::new(&cfg, free, model.cutoff_hz, model.horizon);
    m.fit = model.fit.clone();
    m.data = model.data.clone();
    m.provenance = model.provenance.clone();
    Ok(m)
}

/// The backward half of a stepwise step: each of `earlier` (effects in `model`) is added
/// back to the model without it by [`refit_check`], the rule it was added by. An effect is
/// dropped when it no longer passes that rule and its estimated validation gain is below
/// the margin `min_gain` an addition must prove: the burden of proof is on an addition,
/// and a removal needs the estimate itself to say the effect is not worth it (an effect
/// that stood in for one found later has lost its gain; a true one whose gain the shorter
/// validation split cannot prove keeps it). Returns the one with the smallest gain among
/// those (with its corrected p-value, its gain and the model without it), or None.
#[allow(clippy::too_many_arguments)]
fn backward_check(
    model: &PhysicsModel,
    earlier: &[String],
    train: &Table,
    test: &Table,
    alpha: f64,
    min_gain: f64,
    budget: &CalibrateOptions,
    progress: &mut (dyn FnMut(usize, usize, &str) + Send),
) -> Result<Option<(String, f64, f64, PhysicsModel)>, DiagnoseError> {
    let mut backs = Vec::new();
    let mut withouts = Vec::new();
    for a in earlier {
        let without = without_effect(model, a)?;
        let back = refit_check(
            &without,
            train,
            Some(test),
            &[a.as_str()],
            alpha,
            min_gain,
            budget,
            progress,
        )?;
        // A failed fit counts as not significant (p = 1) and no gain, as in the forward
        // check.
        backs.push(back.candidates.first().map_or(
            Back {
                significant: false,
                p: 1.0,
                gain: f64::NEG_INFINITY,
            },
            |c| Back {
                significant: c.significant,
                p: c.p_holm,
                gain: c.gain,
            },
        ));
        withouts.push(without);
    }
    Ok(weakest(&backs, min_gain).map(|k| {
        let without = withouts.swap_remove(k);
        (earlier[k].clone(), backs[k].p, backs[k].gain, without)
    }))
}

/// An effect added back to the model without it: significant by the addition's rule, its
/// corrected p-value and its validation gain.
struct Back {
    significant: bool,
    p: f64,
    gain: f64,
}

/// Which of `backs` to drop: among those not significant whose gain is below `min_gain`
/// (a NaN gain counts as none), the one with the smallest gain.
fn weakest(backs: &[Back], min_gain: f64) -> Option<usize> {
    let gain = |b: &Back| {
        if b.gain.is_nan() {
            f64::NEG_INFINITY
        } else {
            b.gain
        }
    };
    (0..backs.len())
        .filter(|&k| !backs[k].significant && gain(&backs[k]) < min_gain)
        .min_by(|&a, &b| gain(&backs[a]).total_cmp(&gain(&backs[b])))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::record_random as record;
    use crate::model::physics::default_free_of;
    use crate::plant::PlantConfig;

    #[test]
    fn a_removal_needs_the_gain_below_the_margin_not_only_a_failed_test() {
        let b = |significant, p, gain| Back {
            significant,
            p,
            gain,
        };
        // A delay whose 19 % gain the validation split cannot prove (p 0.18) stays; of two
        // below the margin the one with less gain goes; a significant one never does.
        assert_eq!(weakest(&[b(false, 0.18, 0.19)], 0.05), None);
        assert_eq!(weakest(&[b(true, 0.001, 0.01)], 0.05), None);
        let two = [
            b(false, 0.18, 0.19),
            b(false, 0.9, 0.02),
            b(false, 1.0, -0.01),
        ];
        assert_eq!(weakest(&two, 0.05), Some(2));
        assert_eq!(weakest(&two[..2], 0.05), Some(1));
        // A fit that failed or gave no number counts as no gain.
        let failed = [b(false, 1.0, 0.01), b(false, 1.0, f64::NAN)];
        assert_eq!(weakest(&failed, 0.05), Some(1));
    }

    #[test]
    fn the_backward_check_removes_the_effect_that_is_not_there_and_keeps_the_one_that_is() {
        // The arm has Coulomb friction and no delay; the model has both (as a ladder that
        // took a delay for part of the friction would), each with its own free parameters.
        let mut truth = PlantConfig::preset("ideal").unwrap();
        enable(&mut truth, "friction");
        truth.effects.get_mut("friction").unwrap().scale = 2.0;
        let (train, test) = (record(&truth, 16.0, 3), record(&truth, 8.0, 4));
        let mut cfg = truth.clone();
        enable(&mut cfg, "delay");
        let mut free = default_free_of(&cfg, "friction");
        free.extend(default_free_of(&cfg, "delay"));
        let model = PhysicsModel::new(&cfg, free, 10.0, 25);
        let budget = CalibrateOptions {
            max_iter: 8,
            ..CalibrateOptions::default()
        };
        let earlier = ["friction".to_string(), "delay".to_string()];
        let check = |m: &PhysicsModel, earlier: &[String]| {
            backward_check(
                m,
                earlier,
                &train,
                &test,
                0.01,
                0.05,
                &budget,
                &mut |_, _, _| {},
            )
            .unwrap()
        };
        let (removed, p, gain, without) = check(&model, &earlier).expect("the delay is not needed");
        assert_eq!(removed, "delay");
        assert!(p > 0.01 && gain < 0.05, "p {p}, gain {gain}");
        assert!(!without.effects().iter().any(|e| e == "delay"));
        assert!(without.free.iter().all(|f| f.effect != "delay"));
        assert!(without.effects().iter().any(|e| e == "friction"));
        // Friction alone: it is still needed, nothing is removed.
        let kept = check(&without_effect(&model, "delay").unwrap(), &earlier[..1]);
        assert!(kept.is_none(), "friction removed");
    }
}
