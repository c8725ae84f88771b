//! Scenario files (`scenario.toml` in a scenario folder): sites and their lanes, designs and
//! vehicles, traffic per site and day type, and the calendar. Every key and default is in
//! `scenarios/README.md`; every default applied is recorded for `summary.json`.

//!
//! Stage 1: [`Scenario::load`] parses and checks, and nothing else: no process is started and
//! no file is written (SUMO runs in the traffic stage).

pub mod calendar;
pub mod comfort;
pub mod economics;
pub mod inputs;
pub mod scan;
pub mod sumo;

use crate::traffic::synthetic::{
    named_profile, normalised, DailyTraffic, SpeedDistribution, PROFILES,
};
use crate::traffic::LaneTraffic;
use crate::units::{speed_value, SpeedUnit};
use anyhow::{anyhow, bail, Context, Result};
use bumpyield_core::{
    CrossingOptions, HarvesterDesign, Tyre, Vehicle, DESIGN_NAMES, VEHICLE_NAMES,
};
use calendar::{Calendar, BUILT_IN_DAY_TYPES};
use inputs::{design_from_table, load_design, load_vehicle, vehicle_from_table};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use sumo::{check_sumo, RawPlacement, RawSumo, SumoInputs, SumoSetup};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    scenario: RawMeta,
    calendar: RawCalendar,
    #[serde(default)]
    designs: BTreeMap<String, toml::Table>,
    #[serde(default)]
    vehicles: BTreeMap<String, toml::Table>,
    #[serde(default)]
    site: Vec<RawSite>,
    #[serde(default)]
    traffic: Vec<RawTraffic>,
    #[serde(default)]
    recorded: Vec<RawRecorded>,
    sumo: Option<RawSumo>,
    scan: Option<scan::RawScan>,
    economics: Option<economics::RawEconomics>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRecorded {
    file: String,
    day_type: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMeta {
    name: String,
    seed: Option<u64>,
    comfort: Option<comfort::RawComfort>,
    comfort_threshold_g: Option<f64>,
    rtol: Option<f64>,
    crossing_model: Option<CrossingModel>,
    table_tol: Option<f64>,
}

/// How a run gets each crossing's figures (`[scenario] crossing_model`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CrossingModel {
    /// From crossing tables where they pay off and validate, the ODE elsewhere.
    Table,
    /// Every crossing from the ODE.
    Exact,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCalendar {
    year: i32,
    replications: Option<u32>,
    #[serde(default)]
    holidays: Vec<String>,
    #[serde(default)]
    dates: BTreeMap<String, String>,
    monthly_factors: Option<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSite {
    id: String,
    name: Option<String>,
    design: Option<String>,
    tyre: Option<Tyre>,
    lanes: Option<Vec<RawLane>>,
    sumo: Option<RawPlacement>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLane {
    id: String,
    direction: Option<Direction>,
}

/// Direction of travel over a lane's harvester: `reverse` sees the profile mirrored (docs/model.md §5).
#[derive(Deserialize, Debug, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    Forward,
    Reverse,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTraffic {
    site: String,
    lane: Option<String>,
    day_types: Vec<String>,
    vehicles_per_day: Option<f64>,
    hourly: Option<Vec<f64>>,
    profile: Option<String>,
    min_headway_s: Option<f64>,
    mix: BTreeMap<String, f64>,
    speed: RawSpeed,
    #[serde(default)]
    speed_by_class: BTreeMap<String, RawSpeed>,
}

#[derive(Deserialize, Clone)]
#[serde(deny_unknown_fields)]
struct RawSpeed {
    mean: toml::Value,
    sd: toml::Value,
    min: toml::Value,
    max: toml::Value,
}

/// A harvester lane: one unit, its direction and its traffic per day type.
#[derive(Debug, Clone)]
pub struct Lane {
    pub id: String,
    pub direction: Direction,
    /// Synthetic and recorded traffic per day type (SUMO's comes in the traffic stage).
    pub traffic: BTreeMap<String, LaneTraffic>,
    /// What gives the lane its vehicles per day type, in words (for warnings).
    pub sources: BTreeMap<String, String>,
}

impl Lane {
    fn new(id: String, direction: Direction) -> Self {
        Self {
            id,
            direction,
            traffic: BTreeMap::new(),
            sources: BTreeMap::new(),
        }
    }
}

/// A place with harvesters, one per lane.
#[derive(Debug, Clone)]
pub struct Site {
    pub id: String,
    pub name: String,
    /// Key into [`Scenario::designs`].
    pub design: String,
    pub tyre: Tyre,
    pub lanes: Vec<Lane>,
}

/// A scenario, resolved and checked.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub name: String,
    pub file: PathBuf,
    /// SHA-256 of the scenario file's bytes.
    pub hash: String,
    pub seed: u64,
    /// What makes a crossing uncomfortable (`[scenario] comfort`).
    pub comfort: comfort::Comfort,
    pub options: CrossingOptions,
    pub crossing_model: CrossingModel,
    /// Relative error a crossing table may make in energies and tyre work (10 × for peaks).
    pub table_tol: f64,
    pub calendar: Calendar,
    pub replications: u32,
    pub designs: BTreeMap<String, HarvesterDesign>,
    pub vehicles: BTreeMap<String, Vehicle>,
    pub sites: Vec<Site>,
    /// Every default that was applied, as `key = value`.
    pub defaults: Vec<String>,
    /// What was accepted but deserves a look (said on standard error, kept in summary.json;
    /// `--strict` makes them fail the run).
    pub warnings: Vec<String>,
    /// The `[sumo]` table, checked; SUMO runs in the traffic stage.
    pub sumo: Option<SumoSetup>,
    /// The `[scan]` table, checked (its defaults when the scenario has none): what
    /// `bumpyield scan` makes candidates of.
    pub scan: scan::ScanSettings,
    /// The `[economics]` table, checked (as written, for [`Scenario::with_baseline`]).
    pub economics: Option<economics::Economics>,
    raw_economics: Option<economics::RawEconomics>,
    /// The unit the outputs give speeds in: that of the scenario's first `[[traffic]]` speed,
    /// else of `[sumo] bumps.speed`, km/h when it writes none (SUMO and recorded traffic).
    pub speed_unit: SpeedUnit,
}

/// Default `table_tol`: a crossing table within 1e-4 of the exact energies (issue #14).
pub const DEFAULT_TABLE_TOL: f64 = 1e-4;
/// Accepted `table_tol`: no tighter than the ODE's own convergence, no looser than 1 %.
const TABLE_TOLS: std::ops::RangeInclusive<f64> = 1e-6..=1e-2;

/// Default solver tolerance of a run: energies converged to about 1e-7 (scenarios/README.md,
/// `rtol`).
pub const RUN_RTOL: f64 = 1e-6;
/// Accepted `rtol`: looser than 1e-3 the stops chatter (a pickup at 2.2 m/s on campus-lot at
/// 3e-3); tighter than 1e-12 buys nothing, the energy balance closing to about 1e-8 whatever
/// the rtol (docs/performance.md, "Energy balance and rtol").
pub const RTOLS: std::ops::RangeInclusive<f64> = 1e-12..=1e-3;

impl Scenario {
    /// `run --with-baseline`: SUMO's runs are compared with a baseline (the scenario's
    /// `[sumo] baseline`, else the network without bumps), and `[economics]` then needs the
    /// prices of the cost to traffic.
    pub fn with_baseline(&mut self) -> Result<()> {
        let Some(sumo) = self.sumo.as_mut() else {
            bail!("--with-baseline: needs a [sumo] scenario with `sumo.bumps` (the baseline is SUMO's traffic without them)");
        };
        sumo.enable_baseline(&mut self.defaults)?;
        if let Some(raw) = &self.raw_economics {
            // Its defaults were recorded at load.
            self.economics = Some(economics::Economics::checked(raw, true, &mut |_, _| {})?);
        }
        Ok(())
    }

    /// Loads `path`: a scenario folder (with `scenario.toml`) or the file itself; `seed`, when
    /// given, replaces the scenario's (it drives synthetic traffic and SUMO's runs alike).
    pub fn load(path: &Path, seed: Option<u64>) -> Result<Self> {
        let (file, bytes, raw) = read_raw(path, seed)?;
        let dir = file.parent().unwrap_or(Path::new(".")).to_path_buf();
        resolve(raw, &file, &dir, hex(&Sha256::digest(&bytes)))
            .with_context(|| file.display().to_string())
    }
}

impl Scenario {
    /// The design of site `site` (its key into [`Scenario::designs`]).
    pub fn site_design(&self, site: usize) -> HarvesterDesign {
        self.designs[&self.sites[site].design].clone()
    }
}

/// Reads a scenario file (or a folder's scenario.toml) as written; `seed` replaces its seed.
fn read_raw(path: &Path, seed: Option<u64>) -> Result<(PathBuf, Vec<u8>, RawScenario)> {
    let file = if path.is_dir() {
        path.join("scenario.toml")
    } else {
        path.to_path_buf()
    };
    inputs::check_input_file(&file, "scenario", true)?;
    let bytes =
        std::fs::read(&file).with_context(|| format!("cannot read scenario {}", file.display()))?;
    let text = String::from_utf8(bytes.clone())
        .map_err(|_| anyhow!("{}: not UTF-8 text", file.display()))?;
    let mut raw: RawScenario = toml::from_str(&text)
        .map_err(|e| anyhow!("{}: {}", file.display(), e.to_string().trim_end()))?;
    if seed.is_some() {
        raw.scenario.seed = seed;
    }
    Ok((file, bytes, raw))
}

/// The seed of a scenario that names none.
const DEFAULT_SEED: u64 = 0;

/// Each site's id and its place on the SUMO network, as the scenario gives them.
fn sumo_placements(sites: &[RawSite]) -> Vec<(String, Option<RawPlacement>)> {
    sites
        .iter()
        .map(|s| (s.id.clone(), s.sumo.clone()))
        .collect()
}

/// Lower-case hex of a digest.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Largest volumes accepted: a lane carries at most about 2 400 vehicles an hour; these bounds
/// leave room for any real count and stop a typo (1e20) from exhausting memory.
const MAX_VEHICLES_PER_DAY: f64 = 100_000.0;
const MAX_VEHICLES_PER_HOUR: f64 = 10_000.0;
const MAX_REPLICATIONS: u32 = 1_000;
const MAX_HEADWAY_S: f64 = 3_600.0;
const YEARS: std::ops::RangeInclusive<i32> = 1900..=2200;
const MAX_MONTHLY_FACTOR: f64 = 10.0;
/// The name of the all-vehicles row of site_days.csv: no vehicle may take it.
pub const ALL_VEHICLES: &str = "all";

fn resolve(mut raw: RawScenario, file: &Path, dir: &Path, hash: String) -> Result<Scenario> {
    let bump_speed = raw
        .sumo
        .as_ref()
        .and_then(|s| s.bumps.as_ref())
        .map(|b| &b.speed);
    let speed_unit = raw
        .traffic
        .iter()
        .map(|t| &t.speed.mean)
        .chain(bump_speed)
        .find_map(SpeedUnit::of_written)
        .unwrap_or(SpeedUnit::Kmh);
    if let Some(sumo) = &raw.sumo {
        // `[sumo] sites_from`: one site per induction loop of that file, after the [[site]]s.
        for (id, placement) in sumo::sites_from(sumo, dir)? {
            raw.site.push(RawSite {
                id,
                name: None,
                design: None,
                tyre: None,
                lanes: None,
                sumo: Some(placement),
            });
        }
    }
    let scan = scan::check_scan(raw.scan.as_ref(), raw.sumo.is_some())?;
    let mut defaults = Vec::new();
    let mut warnings = Vec::new();
    let mut default = |key: &str, value: String| defaults.push(format!("{key} = {value}"));
    let seed = raw.scenario.seed.unwrap_or_else(|| {
        default("scenario.seed", DEFAULT_SEED.to_string());
        DEFAULT_SEED
    });
    let comfort = comfort::resolve_comfort(
        raw.scenario.comfort.as_ref(),
        raw.scenario.comfort_threshold_g,
        &mut default,
    )?;
    let rtol = raw.scenario.rtol.unwrap_or_else(|| {
        default("scenario.rtol", format!("{RUN_RTOL:e}"));
        RUN_RTOL
    });
    if !RTOLS.contains(&rtol) {
        bail!(
            "key `scenario.rtol`: expected a solver tolerance from {:e} to {:e}, got {rtol}",
            RTOLS.start(),
            RTOLS.end()
        );
    }
    let crossing_model = raw.scenario.crossing_model.unwrap_or_else(|| {
        default("scenario.crossing_model", "table".into());
        CrossingModel::Table
    });
    let table_tol = raw.scenario.table_tol.unwrap_or_else(|| {
        default("scenario.table_tol", format!("{DEFAULT_TABLE_TOL:e}"));
        DEFAULT_TABLE_TOL
    });
    if !TABLE_TOLS.contains(&table_tol) {
        bail!(
            "key `scenario.table_tol`: expected a relative error from {:e} to {:e}, got {table_tol}",
            TABLE_TOLS.start(),
            TABLE_TOLS.end()
        );
    }
    if !YEARS.contains(&raw.calendar.year) {
        bail!(
            "key `calendar.year`: expected a year from {} to {}, got {}",
            YEARS.start(),
            YEARS.end(),
            raw.calendar.year
        );
    }
    let replications = raw.calendar.replications.unwrap_or_else(|| {
        default("calendar.replications", "1".into());
        1
    });
    if !(1..=MAX_REPLICATIONS).contains(&replications) {
        bail!("key `calendar.replications`: expected 1 to {MAX_REPLICATIONS}, got {replications}");
    }
    let factors = match raw.calendar.monthly_factors {
        None => {
            default("calendar.monthly_factors", "1 for every month".into());
            [1.0; 12]
        }
        Some(f) => f.try_into().map_err(|f: Vec<f64>| {
            anyhow!(
                "key `calendar.monthly_factors`: expected 12 numbers, got {}",
                f.len()
            )
        })?,
    };
    if let Some(bad) = factors
        .iter()
        .find(|f| !(f.is_finite() && (0.0..=MAX_MONTHLY_FACTOR).contains(*f)))
    {
        bail!("key `calendar.monthly_factors`: expected factors from 0 to {MAX_MONTHLY_FACTOR}, got {bad}");
    }
    if factors.iter().all(|f| *f == 0.0) {
        bail!("key `calendar.monthly_factors`: every month's factor is 0, a year without traffic: expected at least one factor above 0");
    }
    let calendar = Calendar::new(
        raw.calendar.year,
        &raw.calendar.holidays,
        &raw.calendar.dates,
        factors,
    )?;
    let designs = resolve_designs(&raw.designs, dir)?;
    let vehicles = resolve_vehicles(&raw.vehicles, dir)?;
    let day_types: Vec<String> = calendar.weights().keys().cloned().collect();
    let mut sites = Vec::new();
    for (i, s) in raw.site.iter().enumerate() {
        if let Some(first) = raw.site[..i].iter().position(|o| o.id == s.id) {
            bail!(
                "key `site[{i}].id`: `{}` is already the id of site[{first}]",
                s.id
            );
        }
        sites.push(resolve_site(i, s, &designs, &mut default)?);
    }
    // SUMO's defaults are recorded after the traffic's, where its traffic is attached.
    let mut sumo_defaults: Vec<(String, String)> = Vec::new();
    let sumo = match &raw.sumo {
        Some(sumo) => {
            let cover_lengths_m = sites
                .iter()
                .map(|s| match designs.get(&s.design) {
                    Some(d) => Ok(d.profile.length()),
                    None => Ok(HarvesterDesign::named(&s.design)?.profile.length()),
                })
                .collect::<Result<Vec<f64>>>()?;
            let inputs = SumoInputs {
                raw: sumo,
                sites: &sumo_placements(&raw.site),
                cover_lengths_m: &cover_lengths_m,
                dir,
                vehicles: &vehicles,
                replications,
                seed,
            };
            let mut record = |k: &str, v: String| sumo_defaults.push((k.to_string(), v));
            let setup = check_sumo(&inputs, &mut record, &mut warnings)?;
            for (i, (site, placement)) in sites.iter_mut().zip(&setup.placements).enumerate() {
                if raw.site[i].lanes.is_some() {
                    bail!("key `site[{i}].lanes`: with [sumo] a site's lanes come from the network (site[{i}].sumo)");
                }
                site.lanes = placement
                    .lanes
                    .iter()
                    .map(|l| Lane::new(l.clone(), Direction::Forward))
                    .collect();
                let lanes: Vec<String> = placement.lanes.iter().map(|l| format!("{l:?}")).collect();
                let noun = crate::output::plural(lanes.len() as u64, "SUMO lane");
                let said = format!("{noun} {}, forward (from site[{i}].sumo)", lanes.join(", "));
                default(&format!("site[{i}].lanes"), said);
            }
            Some(setup)
        }
        None => {
            if let Some(i) = raw.site.iter().position(|s| s.sumo.is_some()) {
                bail!("key `site[{i}].sumo`: a place on a SUMO network needs a [sumo] table");
            }
            None
        }
    };
    // A scan's candidates are its sites: `bumpyield scan` needs no [[site]] (the others do).
    if sites.is_empty() && raw.scan.is_none() {
        bail!("key `site`: expected at least one [[site]]");
    }
    let baseline = sumo.as_ref().is_some_and(|s| s.baseline.is_some());
    let economics = raw
        .economics
        .as_ref()
        .map(|e| economics::Economics::checked(e, baseline, &mut default))
        .transpose()?;
    for (i, t) in raw.traffic.iter().enumerate() {
        attach_traffic(
            i,
            t,
            &mut sites,
            &vehicles,
            &calendar,
            &mut default,
            &mut warnings,
        )?;
    }
    for (i, r) in raw.recorded.iter().enumerate() {
        attach_recorded(i, r, dir, &mut sites, &vehicles, &calendar, &mut warnings)?;
    }
    for (k, v) in sumo_defaults {
        default(&k, v);
    }
    if let Some(setup) = &sumo {
        for day_type in setup.day_types() {
            let key = setup.day_type_key(day_type);
            check_day_type(&key, day_type, &calendar, &mut warnings)?;
            for site in &mut sites {
                for lane in &mut site.lanes {
                    let source = format!("SUMO (key `{key}`)");
                    lane.sources.insert(day_type.to_string(), source);
                }
            }
        }
    }
    // The library designs the sites name (checked in resolve_site) join the scenario's own.
    let mut designs = designs;
    for site in &sites {
        if !designs.contains_key(&site.design) {
            designs.insert(site.design.clone(), HarvesterDesign::named(&site.design)?);
        }
        for lane in &site.lanes {
            for day_type in &day_types {
                if !lane.sources.contains_key(day_type) {
                    default(
                        &format!(
                            "traffic of site `{}` lane `{}` on {day_type}",
                            site.id, lane.id
                        ),
                        "0 vehicles".into(),
                    );
                }
            }
        }
    }
    Ok(Scenario {
        name: raw.scenario.name,
        file: file.to_path_buf(),
        hash,
        seed,
        comfort,
        options: CrossingOptions {
            rtol,
            ..CrossingOptions::default()
        },
        crossing_model,
        table_tol,
        calendar,
        replications,
        designs,
        vehicles,
        sites,
        defaults,
        warnings,
        sumo,
        scan,
        economics,
        raw_economics: raw.economics,
        speed_unit,
    })
}

/// `[designs.NAME]`: `file = "x.toml"` or inline keys on a `base`.
fn resolve_designs(
    raw: &BTreeMap<String, toml::Table>,
    dir: &Path,
) -> Result<BTreeMap<String, HarvesterDesign>> {
    raw.iter()
        .map(|(name, table)| {
            let key = format!("designs.{name}");
            if DESIGN_NAMES.contains(&name.as_str()) {
                bail!("{}", library_name(&key, name, "design"));
            }
            let design = match table.get("file") {
                Some(toml::Value::String(f)) if table.len() == 1 => {
                    load_design(&dir.join(f).to_string_lossy())?.design
                }
                Some(_) => {
                    bail!("key `{key}.file`: expected a file name alone, without other keys")
                }
                None => {
                    let d = design_from_table(table, &format!("key `{key}`"))?;
                    d.validate().with_context(|| format!("key `{key}`"))?;
                    d
                }
            };
            Ok((name.clone(), design))
        })
        .collect()
}

/// `[vehicles.NAME]`: `file = "x.toml"` or inline keys on a library `base`.
fn resolve_vehicles(
    raw: &BTreeMap<String, toml::Table>,
    dir: &Path,
) -> Result<BTreeMap<String, Vehicle>> {
    let mut out: BTreeMap<String, Vehicle> = VEHICLE_NAMES
        .iter()
        .map(|n| Vehicle::named(n).map(|v| (n.to_string(), v)))
        .collect::<bumpyield_core::Result<_>>()?;
    for (name, table) in raw {
        let key = format!("vehicles.{name}");
        if name == ALL_VEHICLES {
            bail!("key `{key}`: `{ALL_VEHICLES}` names the row of all vehicles in site_days.csv: choose another name");
        }
        if VEHICLE_NAMES.contains(&name.as_str()) {
            bail!("{}", library_name(&key, name, "vehicle"));
        }
        let mut vehicle = match table.get("file") {
            Some(toml::Value::String(f)) if table.len() == 1 => {
                load_vehicle(&dir.join(f).to_string_lossy())?
            }
            Some(_) => bail!("key `{key}.file`: expected a file name alone, without other keys"),
            None => {
                let v = vehicle_from_table(table, &format!("key `{key}`"))?;
                v.validate().with_context(|| format!("key `{key}`"))?;
                v
            }
        };
        vehicle.name = name.clone();
        out.insert(name.clone(), vehicle);
    }
    Ok(out)
}

/// A scenario's own design or vehicle may not take a library name: the library's would be
/// replaced unseen, for this scenario only.
fn library_name(key: &str, name: &str, what: &str) -> String {
    format!("key `{key}`: `{name}` is the name of a library {what}: give yours a name not in the library (`base = \"{name}\"` starts it from the library's)")
}

fn resolve_site(
    i: usize,
    raw: &RawSite,
    designs: &BTreeMap<String, HarvesterDesign>,
    default: &mut dyn FnMut(&str, String),
) -> Result<Site> {
    let key = format!("site[{i}]");
    if raw.id.is_empty() {
        bail!("key `{key}.id`: expected a name");
    }
    let design = raw.design.clone().unwrap_or_else(|| {
        default(&format!("{key}.design"), "\"thesis\"".into());
        "thesis".into()
    });
    if !designs.contains_key(&design) {
        HarvesterDesign::named(&design).with_context(|| {
            format!("key `{key}.design`: not a [designs] entry nor a library design")
        })?;
    }
    let tyre = raw.tyre.unwrap_or_else(|| {
        default(&format!("{key}.tyre"), "\"disc\"".into());
        Tyre::Disc
    });
    let lanes = match &raw.lanes {
        // A SUMO site's lanes are the network's, said where it is placed.
        None if raw.sumo.is_some() => vec![],
        None => {
            default(&format!("{key}.lanes"), "one lane \"1\", forward".into());
            vec![Lane::new("1".into(), Direction::Forward)]
        }
        Some(lanes) if lanes.is_empty() => bail!("key `{key}.lanes`: expected at least one lane"),
        Some(lanes) => {
            for (j, lane) in lanes.iter().enumerate() {
                if lanes[..j].iter().any(|o| o.id == lane.id) {
                    bail!(
                        "key `{key}.lanes[{j}].id`: lane `{}` is given twice",
                        lane.id
                    );
                }
            }
            lanes
                .iter()
                .map(|l| Lane::new(l.id.clone(), l.direction.unwrap_or(Direction::Forward)))
                .collect()
        }
    };
    Ok(Site {
        id: raw.id.clone(),
        name: raw.name.clone().unwrap_or_else(|| raw.id.clone()),
        design,
        tyre,
        lanes,
    })
}

fn attach_traffic(
    i: usize,
    raw: &RawTraffic,
    sites: &mut [Site],
    vehicles: &BTreeMap<String, Vehicle>,
    calendar: &Calendar,
    default: &mut dyn FnMut(&str, String),
    warnings: &mut Vec<String>,
) -> Result<()> {
    let key = format!("traffic[{i}]");
    let site = sites
        .iter_mut()
        .find(|s| s.id == raw.site)
        .ok_or_else(|| anyhow!("key `{key}.site`: no site `{}`", raw.site))?;
    let lane_count = site.lanes.len();
    let lane =
        match &raw.lane {
            Some(id) => site.lanes.iter_mut().find(|l| &l.id == id).ok_or_else(|| {
                anyhow!("key `{key}.lane`: site `{}` has no lane `{id}`", raw.site)
            })?,
            None if lane_count == 1 => &mut site.lanes[0],
            None => bail!(
                "key `{key}.lane`: site `{}` has {lane_count} lanes, say which",
                raw.site
            ),
        };
    if raw.day_types.is_empty() {
        bail!("key `{key}.day_types`: expected at least one day type, e.g. [\"weekday\"]");
    }
    for day_type in &raw.day_types {
        check_day_type(&format!("{key}.day_types"), day_type, calendar, warnings)?;
    }
    let traffic = LaneTraffic::Synthetic(Box::new(daily_traffic(&key, raw, vehicles, default)?));
    let lane_id = lane.id.clone();
    for day_type in &raw.day_types {
        let source = format!("key `{key}`");
        let key = format!("{key}.day_types");
        add_lane_traffic(
            sites,
            &raw.site,
            &lane_id,
            day_type,
            traffic.clone(),
            &key,
            source,
        )?;
    }
    Ok(())
}

/// Gives lane `lane_id` of site `site_id` its traffic on `day_type`; one source per lane and day
/// type (`key` names the scenario key that brought the second).
fn add_lane_traffic(
    sites: &mut [Site],
    site_id: &str,
    lane_id: &str,
    day_type: &str,
    traffic: LaneTraffic,
    key: &str,
    source: String,
) -> Result<()> {
    let lane = sites
        .iter_mut()
        .filter(|s| s.id == site_id)
        .flat_map(|s| s.lanes.iter_mut())
        .find(|l| l.id == lane_id);
    match lane {
        Some(lane) if lane.traffic.contains_key(day_type) => {
            bail!(
                "key `{key}`: site `{site_id}` lane `{lane_id}` already has traffic on {day_type}"
            )
        }
        Some(lane) => {
            lane.traffic.insert(day_type.to_string(), traffic);
            lane.sources.insert(day_type.to_string(), source);
            Ok(())
        }
        None => Ok(()),
    }
}

/// A day type must be one of the calendar's; a built-in one the calendar has no day of (no
/// holidays listed, say) is accepted with a warning: its traffic is not used.
fn check_day_type(
    key: &str,
    day_type: &str,
    calendar: &Calendar,
    warnings: &mut Vec<String>,
) -> Result<()> {
    let known: Vec<String> = calendar.weights().keys().cloned().collect();
    if known.iter().any(|k| k == day_type) {
        return Ok(());
    }
    if BUILT_IN_DAY_TYPES.contains(&day_type) {
        let warning = format!(
            "key `{key}`: the calendar of {} has no {day_type}: its traffic is not used",
            calendar.year
        );
        if !warnings.contains(&warning) {
            warnings.push(warning);
        }
        return Ok(());
    }
    bail!(
        "key `{key}`: `{day_type}` is not a day type of the calendar: expected one of {}",
        known.join(", ")
    );
}

/// `[[recorded]]`: a file of recorded crossings gives its lanes' traffic on one day type.
fn attach_recorded(
    i: usize,
    raw: &RawRecorded,
    dir: &Path,
    sites: &mut [Site],
    vehicles: &BTreeMap<String, Vehicle>,
    calendar: &Calendar,
    warnings: &mut Vec<String>,
) -> Result<()> {
    let key = format!("recorded[{i}]");
    check_day_type(
        &format!("{key}.day_type"),
        &raw.day_type,
        calendar,
        warnings,
    )?;
    let lanes: Vec<(String, String)> = sites
        .iter()
        .flat_map(|s| s.lanes.iter().map(|l| (s.id.clone(), l.id.clone())))
        .collect();
    let crossings =
        crate::traffic::recorded::read_recorded(&dir.join(&raw.file), &lanes, vehicles)?;
    for ((site_id, lane_id), list) in crossings {
        let traffic = LaneTraffic::Recorded(std::sync::Arc::new(vec![list]));
        let source = format!("key `{key}` ({})", raw.file);
        add_lane_traffic(
            sites,
            &site_id,
            &lane_id,
            &raw.day_type,
            traffic,
            &key,
            source,
        )?;
    }
    Ok(())
}

fn daily_traffic(
    key: &str,
    raw: &RawTraffic,
    vehicles: &BTreeMap<String, Vehicle>,
    default: &mut dyn FnMut(&str, String),
) -> Result<DailyTraffic> {
    let (vehicles_per_day, hourly_shares) = match (&raw.hourly, raw.vehicles_per_day, &raw.profile)
    {
        (Some(_), Some(_), _) | (Some(_), _, Some(_)) => {
            bail!("key `{key}`: give either `hourly` counts or `vehicles_per_day` (with a `profile`), not both")
        }
        (Some(counts), None, None) => {
            let counts: [f64; 24] = counts.clone().try_into().map_err(|c: Vec<f64>| {
                anyhow!(
                    "key `{key}.hourly`: expected 24 counts (0 h first), got {}",
                    c.len()
                )
            })?;
            if counts
                .iter()
                .any(|c| !(c.is_finite() && (0.0..=MAX_VEHICLES_PER_HOUR).contains(c)))
            {
                bail!("key `{key}.hourly`: expected counts from 0 to {MAX_VEHICLES_PER_HOUR} vehicles an hour");
            }
            (counts.iter().sum(), normalised(&counts))
        }
        (None, Some(n), profile) => {
            if !(n.is_finite() && (0.0..=MAX_VEHICLES_PER_DAY).contains(&n)) {
                bail!("key `{key}.vehicles_per_day`: expected 0 to {MAX_VEHICLES_PER_DAY} vehicles a day, got {n}");
            }
            let name = profile.clone().unwrap_or_else(|| {
                default(&format!("{key}.profile"), "\"flat\"".into());
                "flat".into()
            });
            let shares = named_profile(&name).ok_or_else(|| {
                let names: Vec<&str> = PROFILES.iter().map(|(n, _)| *n).collect();
                anyhow!(
                    "key `{key}.profile`: unknown profile `{name}`: expected one of {}",
                    names.join(", ")
                )
            })?;
            (n, shares)
        }
        (None, None, _) => bail!("key `{key}`: missing `vehicles_per_day` (or 24 `hourly` counts)"),
    };
    let min_headway_s = raw.min_headway_s.unwrap_or_else(|| {
        default(&format!("{key}.min_headway_s"), "1.0".into());
        1.0
    });
    if !(min_headway_s.is_finite() && (0.0..=MAX_HEADWAY_S).contains(&min_headway_s)) {
        bail!(
            "key `{key}.min_headway_s`: expected 0 to {MAX_HEADWAY_S} seconds, got {min_headway_s}"
        );
    }
    if let Some((class, share)) = raw.mix.iter().find(|(_, s)| !(s.is_finite() && **s >= 0.0)) {
        bail!("key `{key}.mix.{class}`: expected a share of at least 0, got {share}");
    }
    let total: f64 = raw.mix.values().sum();
    if raw.mix.is_empty() || (total - 1.0).abs() > 1e-6 {
        bail!(
            "key `{key}.mix`: expected shares of at least 0 that sum to 1, got a sum of {total:.6}"
        );
    }
    let mut mix = Vec::new();
    let mut speeds = Vec::new();
    let base_speed = speed_distribution(&format!("{key}.speed"), &raw.speed)?;
    for (class, share) in &raw.mix {
        if !vehicles.contains_key(class) {
            let known: Vec<&str> = vehicles.keys().map(String::as_str).collect();
            bail!(
                "key `{key}.mix.{class}`: unknown vehicle: expected one of {}",
                known.join(", ")
            );
        }
        mix.push((class.clone(), *share));
        speeds.push(match raw.speed_by_class.get(class) {
            Some(s) => speed_distribution(&format!("{key}.speed_by_class.{class}"), s)?,
            None => base_speed,
        });
    }
    if let Some(class) = raw
        .speed_by_class
        .keys()
        .find(|c| !raw.mix.contains_key(*c))
    {
        bail!("key `{key}.speed_by_class.{class}`: `{class}` is not in the mix");
    }
    Ok(DailyTraffic {
        vehicles_per_day,
        hourly_shares,
        min_headway_s,
        mix,
        speeds,
    })
}

fn speed_distribution(key: &str, raw: &RawSpeed) -> Result<SpeedDistribution> {
    let d = SpeedDistribution {
        mean: speed_value(&format!("{key}.mean"), &raw.mean)?,
        sd: speed_value(&format!("{key}.sd"), &raw.sd)?,
        min: speed_value(&format!("{key}.min"), &raw.min)?,
        max: speed_value(&format!("{key}.max"), &raw.max)?,
    };
    d.validate(key)?;
    Ok(d)
}
