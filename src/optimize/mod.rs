//! `bumpyield optimize`: the design of one site that does best on that site's own traffic, by a
//! derivative-free search from the `argmin` crate (Nelder–Mead for up to
//! [`MAX_NELDER_MEAD_KEYS`] keys, a particle swarm beyond), within the limits a planner sets
//! (comfort, bottoming out, a valid design).
//!
//! Every candidate crosses the same arrivals: the traffic is materialised once, and each unit's
//! streams are seeded by site, lane, day type and replication, never by the design, so two
//! candidates differ by their design alone. The search runs in a unit cube: each varied key maps
//! LO..HI onto 0..1, on a log scale where the range spans a decade or more (a load from 10 to
//! 500 Ω is searched as evenly in 10..50 as in 100..500). A point outside the cube is evaluated
//! at its nearest point inside, plus a penalty for the distance, so the bounds always hold. The
//! optimum is the best feasible design inside the ranges (the start design only when it lies in
//! them), and the sensitivity around it stays inside them too.

pub mod site;

use crate::scenario::inputs::{design_key_number, set_design_key_for};
use anyhow::{anyhow, bail, Result};
use argmin::core::{CostFunction, Executor};
use argmin::solver::neldermead::NelderMead;
use argmin::solver::particleswarm::ParticleSwarm;
use bumpyield_core::HarvesterDesign;
use rand::SeedableRng;
use site::{Evaluated, SiteEvaluator, SiteFigures};
use std::collections::BTreeMap;
use std::sync::Mutex;

/// Up to this many keys the search is Nelder–Mead's; beyond, a particle swarm's.
pub const MAX_NELDER_MEAD_KEYS: usize = 3;
/// Particles of the swarm: each of its rounds costs this many evaluations.
const SWARM_PARTICLES: usize = 20;
/// Nelder–Mead stops when its simplex's objectives differ by less than this share of the start
/// design's (in standard deviation): above the few 1e-6 by which the yearly energy of neighbouring
/// designs jitters (a crossing that just touches the bottom stop, or just does not).
const SIMPLEX_TOLERANCE: f64 = 1e-5;
/// The first simplex: the start point and one point this far along each key (of 0..1).
const SIMPLEX_STEP: f64 = 0.1;
/// Cost per unit of constraint violation (a share, or a distance out of the cube), against an
/// objective scaled so that the start design scores 1: a point 1 % over a limit loses as much as
/// a tenth of the start design's energy.
const PENALTY: f64 = 10.0;
/// The cost of a design that cannot be built or crossed: worse than any that can, however far
/// over both limits (two shares of at most 1 each).
const INVALID_COST: f64 = 3.0 * PENALTY;
/// Significant digits of a candidate's values: the outputs read as a designer writes them, and
/// a search that keeps stepping below them meets its own points again (from memory).
const DIGITS: usize = 5;
/// The one-at-a-time sensitivity: each key ×(1 − this) and ×(1 + this) at the optimum.
pub const SENSITIVITY_STEP: f64 = 0.1;

/// A varied design key and its range.
#[derive(Debug, Clone, PartialEq)]
pub struct Vary {
    pub key: String,
    pub lo: f64,
    pub hi: f64,
    /// Searched on a log scale (a positive range spanning a decade or more).
    pub log: bool,
}

impl Vary {
    /// `x` as a point of 0..1 (outside it when `x` is out of range).
    fn point_of(&self, x: f64) -> f64 {
        if self.log {
            (x.ln() - self.lo.ln()) / (self.hi.ln() - self.lo.ln())
        } else {
            (x - self.lo) / (self.hi - self.lo)
        }
    }

    /// The value at `u` of 0..1, to [`DIGITS`] significant digits, within LO..HI.
    fn value_at(&self, u: f64) -> f64 {
        let x = if self.log {
            (self.lo.ln() + u * (self.hi.ln() - self.lo.ln())).exp()
        } else {
            self.lo + u * (self.hi - self.lo)
        };
        rounded(x).clamp(self.lo, self.hi)
    }

    /// Whether `x` lies in LO..HI.
    pub fn contains(&self, x: f64) -> bool {
        (self.lo..=self.hi).contains(&x)
    }

    pub fn scale(&self) -> &'static str {
        if self.log {
            "log"
        } else {
            "linear"
        }
    }
}

/// `x` to [`DIGITS`] significant digits (the nearest float to that decimal).
fn rounded(x: f64) -> f64 {
    format!("{x:.prec$e}", prec = DIGITS - 1)
        .parse()
        .unwrap_or(x)
}

/// Parses `--vary KEY=LO..HI` for a site whose design is `base`: the key must be a number of
/// the design, LO below HI, and the design valid at both ends.
pub fn parse_vary(text: &str, base: &HarvesterDesign) -> Result<Vary> {
    let expected = "expected KEY=LO..HI, e.g. r_o=10..500";
    let (key, range) = text
        .split_once('=')
        .ok_or_else(|| anyhow!("--vary `{text}`: {expected}"))?;
    let key = key.trim().to_string();
    let (lo, hi) = range
        .split_once("..")
        .ok_or_else(|| anyhow!("--vary `{text}`: {expected}"))?;
    let number = |s: &str| -> Result<f64> {
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| {
                anyhow!(
                    "--vary `{text}`: `{}` is not a number: {expected}",
                    s.trim()
                )
            })
    };
    let (lo, hi) = (number(lo)?, number(hi)?);
    if design_key_number(base, &key).is_none() {
        // The design's own error names the keys it has (or says what the key holds).
        set_design_key_for(base, &key, toml::Value::Float(lo), &format!("--vary {key}"))?;
        bail!("--vary {key}: not a number of the design: expected a numeric design key");
    }
    if lo >= hi {
        bail!("--vary `{text}`: expected LO below HI");
    }
    for (end, value) in [("LO", lo), ("HI", hi)] {
        set_design_key_for(
            base,
            &key,
            toml::Value::Float(value),
            &format!("--vary `{text}`: {end} {value} is out of the key's bounds"),
        )?;
    }
    Ok(Vary {
        log: lo > 0.0 && hi / lo >= 10.0,
        key,
        lo,
        hi,
    })
}

/// What the search maximises.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Objective {
    /// The site's yearly energy to the load (kWh/yr), as `run` reports it.
    YearlyKwh,
    /// The site's net present value per `[economics]`, as `run` reckons it without a baseline:
    /// the bumps' cost to traffic does not depend on the harvester's design, so it is left out.
    Npv(NpvTerms),
}

/// What turns a yearly kWh into a net present value: NPV = kWh × `per_kwh` − `fixed`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NpvTerms {
    /// Electricity price times the present value factor of the lifetime.
    pub per_kwh: f64,
    /// The capital and the present value of the maintenance.
    pub fixed: f64,
}

impl NpvTerms {
    /// The terms of `economics` for a site of `lanes` lanes.
    pub fn of(e: &crate::scenario::economics::Economics, lanes: usize) -> Self {
        let lanes = lanes as f64;
        let pv = e.present_value_factor();
        Self {
            per_kwh: e.electricity_price_per_kwh * pv,
            fixed: e.capital_cost_per_lane * lanes + e.maintenance_per_lane_per_year * lanes * pv,
        }
    }
}

impl Objective {
    /// Its name on the command line and in optimize.json.
    pub fn name(self) -> &'static str {
        match self {
            Objective::YearlyKwh => "kwh",
            Objective::Npv(_) => "npv",
        }
    }

    /// What it is, with its unit, for the terminal.
    pub fn label(self) -> &'static str {
        match self {
            Objective::YearlyKwh => "kWh/year",
            Objective::Npv(_) => "NPV",
        }
    }

    fn of(self, figures: &SiteFigures) -> f64 {
        match self {
            Objective::YearlyKwh => figures.yearly_kwh,
            Objective::Npv(t) => figures.yearly_kwh * t.per_kwh - t.fixed,
        }
    }
}

/// The limits a candidate must keep to be feasible.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Largest share of crossings over the scenario's comfort threshold.
    pub max_comfort_share: f64,
    /// Largest share of crossings onto the bottom stop.
    pub max_bottoming_share: f64,
}

impl Limits {
    /// How far `figures` are over the limits (shares; 0 when feasible).
    fn violation(&self, figures: &SiteFigures) -> f64 {
        (figures.comfort_share - self.max_comfort_share).max(0.0)
            + (figures.bottoming_share - self.max_bottoming_share).max(0.0)
    }
}

/// Why an evaluation was made.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// The site's own design.
    Start,
    Search,
    Sensitivity,
}

impl Stage {
    pub fn name(self) -> &'static str {
        match self {
            Stage::Start => "start",
            Stage::Search => "search",
            Stage::Sensitivity => "sensitivity",
        }
    }
}

/// One candidate design and what it gave.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    pub stage: Stage,
    /// The varied keys' values, in `--vary` order.
    pub values: Vec<f64>,
    /// None when the design could not be evaluated (`note` says why).
    pub figures: Option<SiteFigures>,
    pub objective: Option<f64>,
    pub feasible: bool,
    /// Why a candidate is not feasible, in words (empty when it is).
    pub note: String,
}

/// What stopped a search before its optimiser did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stop {
    Budget,
    Interrupted,
}

/// The search's state between the optimiser's calls.
struct Log {
    evaluations: Vec<Evaluation>,
    /// Evaluation index by the values' bits: a point met again is not simulated again.
    seen: BTreeMap<Vec<u64>, usize>,
    stop: Option<Stop>,
    error: Option<anyhow::Error>,
}

/// A search over the varied keys of one site's design.
pub struct Search<'a> {
    evaluator: &'a SiteEvaluator<'a>,
    varied: &'a [Vary],
    start_design: HarvesterDesign,
    objective: Objective,
    limits: Limits,
    /// The start design's objective (or 1 when it is 0): the costs' scale.
    scale: f64,
    max_evaluations: usize,
    /// Called with each new evaluation, as it is made.
    progress: &'a (dyn Fn(usize, &Evaluation) + Sync),
    log: Mutex<Log>,
}

/// How a search ended.
pub struct SearchOutcome {
    /// Every evaluation in order: the start, the search, the sensitivity.
    pub evaluations: Vec<Evaluation>,
    /// The best feasible evaluation (the start's if none did better), None if none is feasible.
    pub optimum: Option<usize>,
    /// Evaluations of the start and the search (the sensitivity's apart).
    pub search_evaluations: usize,
    pub method: &'static str,
    /// The search stopped at `--max-evaluations`, not because it converged.
    pub hit_budget: bool,
    /// Per key, at the optimum: the evaluations at −10 % and +10 % (None for a side the
    /// optimum, on the range's end, has no room for).
    pub sensitivity: Vec<[Option<usize>; 2]>,
    pub interrupted: bool,
}

impl<'a> Search<'a> {
    /// A search from `start_design` (evaluated first; its figures are `start`).
    pub fn new(
        evaluator: &'a SiteEvaluator<'a>,
        varied: &'a [Vary],
        start_design: HarvesterDesign,
        objective: Objective,
        max_evaluations: usize,
        progress: &'a (dyn Fn(usize, &Evaluation) + Sync),
    ) -> Self {
        Self {
            evaluator,
            varied,
            start_design,
            objective,
            limits: Limits {
                max_comfort_share: 1.0,
                max_bottoming_share: 1.0,
            },
            scale: 1.0,
            max_evaluations,
            progress,
            log: Mutex::new(Log {
                evaluations: Vec::new(),
                seen: BTreeMap::new(),
                stop: None,
                error: None,
            }),
        }
    }

    /// Evaluates the start design as it is: its figures, or why it could not be evaluated.
    pub fn start(&mut self) -> Result<std::result::Result<SiteFigures, String>> {
        let values = self
            .varied
            .iter()
            .map(|v| design_key_number(&self.start_design, &v.key).unwrap_or(f64::NAN))
            .collect();
        let figures = match self.evaluator.evaluate(&self.start_design)? {
            Evaluated::Figures(f) => f,
            Evaluated::Failed(message) => return Ok(Err(message)),
            Evaluated::Interrupted => return Ok(Err("interrupted".into())),
        };
        let objective = self.objective.of(&figures);
        if objective.abs() > 0.0 {
            self.scale = objective.abs();
        }
        let log = self.log.get_mut().map_err(|_| anyhow!("internal: log"))?;
        log.evaluations.push(Evaluation {
            stage: Stage::Start,
            values,
            figures: Some(figures.clone()),
            objective: Some(objective),
            feasible: true,
            note: String::new(),
        });
        (self.progress)(1, &log.evaluations[0]);
        Ok(Ok(figures))
    }

    /// Runs the search within `limits` (the start's feasibility judged by them too), then the
    /// sensitivity at the optimum. `seed` drives the particle swarm.
    pub fn run(mut self, limits: Limits, seed: u64) -> Result<SearchOutcome> {
        self.limits = limits;
        {
            let log = self.log.get_mut().map_err(|_| anyhow!("internal: log"))?;
            let start = log
                .evaluations
                .first_mut()
                .ok_or_else(|| anyhow!("internal: the start design was not evaluated"))?;
            if let Some(f) = &start.figures {
                start.feasible = limits.violation(f) == 0.0;
                start.note = over_limits(f, &limits);
            }
            // The search meets the start design again where it starts (when it lies in range).
            let same = candidate(&self.start_design, self.varied, &start.values)
                .is_ok_and(|d| d == self.start_design);
            if same {
                let key = start.values.iter().map(|v| v.to_bits()).collect();
                log.seen.insert(key, 0);
            }
        }
        let start_point: Vec<f64> = self
            .varied
            .iter()
            .map(|v| {
                let x = design_key_number(&self.start_design, &v.key).unwrap_or(v.lo);
                v.point_of(x).clamp(0.0, 1.0)
            })
            .collect();
        let method = if self.varied.len() <= MAX_NELDER_MEAD_KEYS {
            self.nelder_mead(&start_point)?;
            "nelder-mead"
        } else {
            self.particle_swarm(seed)?;
            "particle-swarm"
        };
        let mut log = self
            .log
            .into_inner()
            .map_err(|_| anyhow!("internal: log"))?;
        if let Some(error) = log.error.take() {
            return Err(error);
        }
        let search_evaluations = log.evaluations.len();
        let optimum = best(&log.evaluations, self.varied);
        let mut outcome = SearchOutcome {
            evaluations: log.evaluations,
            optimum,
            search_evaluations,
            method,
            hit_budget: log.stop == Some(Stop::Budget),
            sensitivity: Vec::new(),
            interrupted: log.stop == Some(Stop::Interrupted),
        };
        if !outcome.interrupted {
            if let Some(at) = optimum {
                let sensitivity = Sensitivity {
                    evaluator: self.evaluator,
                    varied: self.varied,
                    start_design: &self.start_design,
                    objective: self.objective,
                    limits,
                    progress: self.progress,
                };
                sensitivity.run(&mut outcome, at)?;
            }
        }
        Ok(outcome)
    }

    fn nelder_mead(&self, start: &[f64]) -> Result<()> {
        let mut simplex = vec![start.to_vec()];
        for i in 0..start.len() {
            let mut p = start.to_vec();
            p[i] = if p[i] + SIMPLEX_STEP <= 1.0 {
                p[i] + SIMPLEX_STEP
            } else {
                p[i] - SIMPLEX_STEP
            };
            simplex.push(p);
        }
        let solver = NelderMead::new(simplex)
            .with_sd_tolerance(SIMPLEX_TOLERANCE)
            .map_err(|e| anyhow!("internal: Nelder–Mead: {e}"))?;
        Executor::new(Costs(self), solver)
            .configure(|state| state.max_iters(self.max_evaluations as u64))
            .run()
            .map_err(|e| anyhow!("the Nelder–Mead search failed: {e}"))?;
        Ok(())
    }

    fn particle_swarm(&self, seed: u64) -> Result<()> {
        let n = self.varied.len();
        let rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let solver = ParticleSwarm::new((vec![0.0; n], vec![1.0; n]), SWARM_PARTICLES)
            .with_rng_generator(rng);
        Executor::new(Costs(self), solver)
            .configure(|state| state.max_iters(self.max_evaluations as u64))
            .run()
            .map_err(|e| anyhow!("the particle swarm search failed: {e}"))?;
        Ok(())
    }

    /// The cost of a point of the cube's space: the objective scaled by the start's, negated
    /// (argmin minimises), plus the penalties; infinite once the search was stopped, which
    /// ends it without an error (Nelder–Mead's first simplex would not survive one).
    fn cost_of(&self, point: &[f64]) -> f64 {
        let inside: Vec<f64> = point.iter().map(|u| u.clamp(0.0, 1.0)).collect();
        let outside: f64 = point.iter().zip(&inside).map(|(u, c)| (u - c).abs()).sum();
        let values: Vec<f64> = self
            .varied
            .iter()
            .zip(&inside)
            .map(|(v, &u)| v.value_at(u))
            .collect();
        match self.evaluation(&values) {
            Some(e) => self.cost(&e) + PENALTY * outside,
            None => f64::INFINITY,
        }
    }

    fn cost(&self, e: &Evaluation) -> f64 {
        match (&e.figures, e.objective) {
            (Some(f), Some(objective)) => {
                -objective / self.scale + PENALTY * self.limits.violation(f)
            }
            _ => INVALID_COST,
        }
    }

    /// The evaluation of `values`, from memory or made now; None once the search is stopped.
    fn evaluation(&self, values: &[f64]) -> Option<Evaluation> {
        let key: Vec<u64> = values.iter().map(|v| v.to_bits()).collect();
        {
            let log = self.log.lock().ok()?;
            if let Some(&i) = log.seen.get(&key) {
                return Some(log.evaluations[i].clone());
            }
            if log.stop.is_some() || log.error.is_some() {
                return None;
            }
            if log.evaluations.len() >= self.max_evaluations {
                drop(log);
                self.stop(Stop::Budget);
                return None;
            }
        }
        let made = evaluate(
            self.evaluator,
            self.varied,
            &self.start_design,
            values,
            Stage::Search,
            (self.objective, &self.limits),
        );
        let mut log = self.log.lock().ok()?;
        match made {
            Ok(Some(e)) => {
                let index = log.evaluations.len();
                log.seen.insert(key, index);
                log.evaluations.push(e.clone());
                (self.progress)(log.evaluations.len(), &e);
                Some(e)
            }
            Ok(None) => {
                log.stop = Some(Stop::Interrupted);
                None
            }
            Err(error) => {
                log.error = Some(error);
                None
            }
        }
    }

    fn stop(&self, why: Stop) {
        if let Ok(mut log) = self.log.lock() {
            log.stop.get_or_insert(why);
        }
    }
}

/// The search as argmin's problem: the cost of a point of the cube.
struct Costs<'s, 'a>(&'s Search<'a>);

impl CostFunction for Costs<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, point: &Self::Param) -> std::result::Result<f64, argmin::core::Error> {
        Ok(self.0.cost_of(point))
    }
}

/// The design with `values` set, evaluated (None when interrupted).
fn evaluate(
    evaluator: &SiteEvaluator<'_>,
    varied: &[Vary],
    start_design: &HarvesterDesign,
    values: &[f64],
    stage: Stage,
    (objective, limits): (Objective, &Limits),
) -> Result<Option<Evaluation>> {
    let mut evaluation = Evaluation {
        stage,
        values: values.to_vec(),
        figures: None,
        objective: None,
        feasible: false,
        note: String::new(),
    };
    let design = match candidate(start_design, varied, values) {
        Ok(design) => design,
        Err(e) => {
            evaluation.note = format!("not a valid design: {e:#}");
            return Ok(Some(evaluation));
        }
    };
    match evaluator.evaluate(&design)? {
        Evaluated::Figures(f) => {
            evaluation.objective = Some(objective.of(&f));
            evaluation.feasible = limits.violation(&f) == 0.0;
            evaluation.note = over_limits(&f, limits);
            evaluation.figures = Some(f);
        }
        Evaluated::Failed(message) => evaluation.note = format!("a crossing failed: {message}"),
        Evaluated::Interrupted => return Ok(None),
    }
    Ok(Some(evaluation))
}

/// The start design with the varied keys set to `values`.
fn candidate(
    start_design: &HarvesterDesign,
    varied: &[Vary],
    values: &[f64],
) -> Result<HarvesterDesign> {
    let mut design = start_design.clone();
    for (v, &x) in varied.iter().zip(values) {
        design = set_design_key_for(
            &design,
            &v.key,
            toml::Value::Float(x),
            &format!("{} = {x}", v.key),
        )?;
    }
    Ok(design)
}

/// Which limits `f` is over, in words (empty when none).
fn over_limits(f: &SiteFigures, limits: &Limits) -> String {
    let mut over = Vec::new();
    if f.comfort_share > limits.max_comfort_share {
        over.push(format!(
            "comfort share {} over {}",
            percent(f.comfort_share),
            percent(limits.max_comfort_share)
        ));
    }
    if f.bottoming_share > limits.max_bottoming_share {
        over.push(format!(
            "bottoming share {} over {}",
            percent(f.bottoming_share),
            percent(limits.max_bottoming_share)
        ));
    }
    over.join("; ")
}

/// A share as a percentage to 0.01 %.
pub fn percent(share: f64) -> String {
    format!("{:.2} %", 100.0 * share)
}

/// Whether every varied key's value lies in its range.
pub fn in_ranges(varied: &[Vary], values: &[f64]) -> bool {
    varied.iter().zip(values).all(|(v, &x)| v.contains(x))
}

/// The best feasible evaluation inside the ranges: the highest objective, the earliest of
/// equals (a start design outside the ranges is never the optimum, however well it does).
fn best(evaluations: &[Evaluation], varied: &[Vary]) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (i, e) in evaluations.iter().enumerate() {
        if !in_ranges(varied, &e.values) {
            continue;
        }
        if let (true, Some(objective)) = (e.feasible, e.objective) {
            if best.is_none_or(|(_, b)| objective > b) {
                best = Some((i, objective));
            }
        }
    }
    best.map(|(i, _)| i)
}

/// The one-at-a-time sensitivity at the optimum.
struct Sensitivity<'a> {
    evaluator: &'a SiteEvaluator<'a>,
    varied: &'a [Vary],
    start_design: &'a HarvesterDesign,
    objective: Objective,
    limits: Limits,
    progress: &'a (dyn Fn(usize, &Evaluation) + Sync),
}

impl Sensitivity<'_> {
    /// Each key −10 % and +10 % of its value at `at`, the others held, inside its `--vary`
    /// range: a side past the range's end is evaluated at the end, and not at all when the
    /// optimum lies on that end.
    fn run(&self, outcome: &mut SearchOutcome, at: usize) -> Result<()> {
        let optimum = outcome.evaluations[at].values.clone();
        for (i, v) in self.varied.iter().enumerate() {
            let mut pair = [None, None];
            for (slot, factor) in pair
                .iter_mut()
                .zip([1.0 - SENSITIVITY_STEP, 1.0 + SENSITIVITY_STEP])
            {
                let mut values = optimum.clone();
                values[i] = rounded(optimum[i] * factor).clamp(v.lo, v.hi);
                if values[i] == optimum[i] {
                    continue;
                }
                let made = evaluate(
                    self.evaluator,
                    self.varied,
                    self.start_design,
                    &values,
                    Stage::Sensitivity,
                    (self.objective, &self.limits),
                )?;
                let Some(e) = made else {
                    outcome.interrupted = true;
                    return Ok(());
                };
                *slot = Some(outcome.evaluations.len());
                outcome.evaluations.push(e);
                (self.progress)(
                    outcome.evaluations.len(),
                    &outcome.evaluations[outcome.evaluations.len() - 1],
                );
            }
            outcome.sensitivity.push(pair);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vary(text: &str) -> Result<Vary> {
        parse_vary(text, &HarvesterDesign::thesis())
    }

    #[test]
    fn a_range_over_a_decade_is_searched_on_a_log_scale() {
        let r_o = vary("r_o=10..500").expect("r_o");
        assert!(r_o.log);
        assert!((r_o.point_of(r_o.value_at(0.5)) - 0.5).abs() < 1e-4);
        // The middle of 10..500 on a log scale is √5000 ≈ 70.711 Ω, to 5 digits.
        assert_eq!(r_o.value_at(0.5), 70.711);
        let e = vary("e=0.1..0.9").expect("e");
        assert!(!e.log);
        assert_eq!(e.value_at(0.5), 0.5);
        assert_eq!(e.value_at(1.0), 0.9);
    }

    #[test]
    fn a_bad_range_says_what_was_expected() {
        let message = |t: &str| format!("{:#}", vary(t).expect_err(t));
        assert!(message("r_o").contains("expected KEY=LO..HI"));
        assert!(message("r_o=a..5").contains("`a` is not a number"));
        assert!(message("r_o=500..10").contains("expected LO below HI"));
        assert!(message("r_o=-5..10").contains("LO -5 is out of the key's bounds"));
        assert!(message("x_o=1..10").contains("unknown key `design.x_o`"));
        assert!(message("mmr=0..1").contains("true or false"));
    }

    #[test]
    fn the_best_evaluation_is_the_best_feasible_one() {
        let e = |objective: f64, feasible: bool| Evaluation {
            stage: Stage::Search,
            values: vec![],
            figures: None,
            objective: Some(objective),
            feasible,
            note: String::new(),
        };
        assert_eq!(
            best(&[e(1.0, true), e(3.0, false), e(2.0, true)], &[]),
            Some(2)
        );
        assert_eq!(best(&[e(1.0, false)], &[]), None);
        assert_eq!(best(&[e(2.0, true), e(2.0, true)], &[]), Some(0));
        // A start design outside the range is never the optimum, however well it does.
        let r_o = [vary("r_o=10..50").expect("r_o")];
        let at = |r_o: f64, objective: f64| Evaluation {
            values: vec![r_o],
            ..e(objective, true)
        };
        assert_eq!(best(&[at(103.0, 2.0), at(50.0, 1.0)], &r_o), Some(1));
        assert_eq!(best(&[at(103.0, 2.0)], &r_o), None);
    }
}
