//! Scenario files (`scenario.toml` in a scenario folder): sites and their lanes, designs and
//! vehicles, traffic per site and day type, and the calendar. Every key and default is in
//! `scenarios/README.md`; every default applied is recorded for `summary.json`.

use crate::calendar::{Calendar, BUILT_IN_DAY_TYPES};
use crate::inputs::{design_from_table, load_design, load_vehicle, vehicle_from_table};
use crate::traffic::{
    named_profile, normalised, DailyTraffic, LaneTraffic, SpeedDistribution, PROFILES,
};
use crate::units::speed_unit;
use anyhow::{anyhow, bail, Context, Result};
use bumpyield_core::{CrossingOptions, HarvesterDesign, Tyre, Vehicle, VEHICLE_NAMES};
use serde::Deserialize;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    scenario: RawMeta,
    calendar: RawCalendar,
    #[serde(default)]
    designs: BTreeMap<String, toml::Table>,
    #[serde(default)]
    vehicles: BTreeMap<String, toml::Table>,
    site: Vec<RawSite>,
    #[serde(default)]
    traffic: Vec<RawTraffic>,
    #[serde(default)]
    recorded: Vec<RawRecorded>,
    sumo: Option<crate::sumo_traffic::RawSumo>,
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
    comfort_threshold_g: Option<f64>,
    rtol: Option<f64>,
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
    sumo: Option<crate::sumo_traffic::RawPlacement>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLane {
    id: String,
    direction: Option<Direction>,
}

/// Direction of travel over a lane's harvester: `reverse` sees the profile mirrored (MODEL.md §5).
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
    pub traffic: BTreeMap<String, LaneTraffic>,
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
    pub comfort_threshold_g: f64,
    pub options: CrossingOptions,
    pub calendar: Calendar,
    pub replications: u32,
    pub designs: BTreeMap<String, HarvesterDesign>,
    pub vehicles: BTreeMap<String, Vehicle>,
    pub sites: Vec<Site>,
    /// Every default that was applied, as `key = value`.
    pub defaults: Vec<String>,
    /// Traffic that could not be had (a SUMO run that failed): those days have no vehicles, and
    /// a run reports them as failures.
    pub traffic_failures: Vec<String>,
}

/// Default solver tolerance of a run: energies converged to about 1e-7 (see README).
pub const RUN_RTOL: f64 = 1e-6;

impl Scenario {
    /// Loads `path`: a scenario folder (with `scenario.toml`) or the file itself; `seed`, when
    /// given, replaces the scenario's (it drives synthetic traffic and SUMO's runs alike).
    pub fn load(path: &Path, seed: Option<u64>) -> Result<Self> {
        let (file, bytes, raw) = read_raw(path, seed)?;
        let dir = file.parent().unwrap_or(Path::new(".")).to_path_buf();
        resolve(raw, &file, &dir, hex(&Sha256::digest(&bytes)))
            .with_context(|| file.display().to_string())
    }
}

/// Reads a scenario file (or a folder's scenario.toml) as written; `seed` replaces its seed.
fn read_raw(path: &Path, seed: Option<u64>) -> Result<(PathBuf, Vec<u8>, RawScenario)> {
    let file = if path.is_dir() {
        path.join("scenario.toml")
    } else {
        path.to_path_buf()
    };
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
fn sumo_placements(sites: &[RawSite]) -> Vec<(String, Option<crate::sumo_traffic::RawPlacement>)> {
    sites
        .iter()
        .map(|s| (s.id.clone(), s.sumo.clone()))
        .collect()
}

/// `bumpyield sumo prepare`: the scenario's SUMO network (with its bumps) and detectors in
/// `out`, and SUMO's arguments per day type, without running SUMO.
pub fn prepare_sumo(
    path: &Path,
    seed: Option<u64>,
    out: &Path,
) -> Result<crate::sumo_traffic::PreparedSumo> {
    let (file, _, raw) = read_raw(path, seed)?;
    let dir = file.parent().unwrap_or(Path::new("."));
    let sumo = raw
        .sumo
        .as_ref()
        .ok_or_else(|| anyhow!("{}: no [sumo] table to prepare", file.display()))?;
    let seed = raw.scenario.seed.unwrap_or(DEFAULT_SEED);
    crate::sumo_traffic::prepare_files(sumo, &sumo_placements(&raw.site), dir, out, seed)
        .with_context(|| file.display().to_string())
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn resolve(raw: RawScenario, file: &Path, dir: &Path, hash: String) -> Result<Scenario> {
    let mut defaults = Vec::new();
    let mut default = |key: &str, value: String| defaults.push(format!("{key} = {value}"));
    let seed = raw.scenario.seed.unwrap_or_else(|| {
        default("scenario.seed", DEFAULT_SEED.to_string());
        DEFAULT_SEED
    });
    let comfort_threshold_g = raw.scenario.comfort_threshold_g.unwrap_or_else(|| {
        default("scenario.comfort_threshold_g", "0.5".into());
        0.5
    });
    if !(comfort_threshold_g > 0.0 && comfort_threshold_g.is_finite()) {
        bail!("key `scenario.comfort_threshold_g`: expected an acceleration above 0 g");
    }
    let rtol = raw.scenario.rtol.unwrap_or_else(|| {
        default("scenario.rtol", format!("{RUN_RTOL:e}"));
        RUN_RTOL
    });
    if !(rtol > 0.0 && rtol < 1.0) {
        bail!("key `scenario.rtol`: expected a tolerance between 0 and 1, got {rtol}");
    }
    let replications = raw.calendar.replications.unwrap_or_else(|| {
        default("calendar.replications", "1".into());
        1
    });
    if replications == 0 {
        bail!("key `calendar.replications`: expected at least 1");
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
        sites.push(resolve_site(i, s, &designs, &mut default)?);
    }
    let sumo_sites = match &raw.sumo {
        Some(sumo) => {
            let placed = crate::sumo_traffic::place_sites(sumo, &sumo_placements(&raw.site), dir)?;
            for (i, (site, placement)) in sites.iter_mut().zip(&placed.placements).enumerate() {
                if raw.site[i].lanes.is_some() {
                    bail!("key `site[{i}].lanes`: with [sumo] a site's lanes come from the network (site[{i}].sumo)");
                }
                site.lanes = placement
                    .lanes
                    .iter()
                    .map(|l| Lane {
                        id: l.clone(),
                        direction: Direction::Forward,
                        traffic: BTreeMap::new(),
                    })
                    .collect();
            }
            Some(placed)
        }
        None => {
            if let Some(i) = raw.site.iter().position(|s| s.sumo.is_some()) {
                bail!("key `site[{i}].sumo`: a place on a SUMO network needs a [sumo] table");
            }
            None
        }
    };
    if sites.is_empty() {
        bail!("key `site`: expected at least one [[site]]");
    }
    for (i, t) in raw.traffic.iter().enumerate() {
        attach_traffic(i, t, &mut sites, &vehicles, &calendar, &mut default)?;
    }
    for (i, r) in raw.recorded.iter().enumerate() {
        attach_recorded(i, r, dir, &mut sites, &vehicles, &calendar)?;
    }
    let mut traffic_failures = Vec::new();
    if let (Some(sumo), Some(placed)) = (&raw.sumo, &sumo_sites) {
        for day_type in sumo.routes_day_types() {
            check_day_type(&format!("sumo.routes.{day_type}"), day_type, &calendar)?;
        }
        let runs = crate::sumo_traffic::SumoRuns {
            raw: sumo,
            dir,
            sites: placed,
            vehicles: &vehicles,
            replications,
            seed,
        };
        let traffic = crate::sumo_traffic::run_sumo(&runs, &mut default)?;
        traffic_failures = traffic.failures;
        for ((site_id, lane_id, day_type), traffic) in traffic.lanes {
            let key = format!("sumo.routes.{day_type}");
            add_lane_traffic(&mut sites, &site_id, &lane_id, &day_type, traffic, &key)?;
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
                if !lane.traffic.contains_key(day_type) {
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
        comfort_threshold_g,
        options: CrossingOptions {
            rtol,
            ..CrossingOptions::default()
        },
        calendar,
        replications,
        designs,
        vehicles,
        sites,
        defaults,
        traffic_failures,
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
        None => {
            default(&format!("{key}.lanes"), "one lane \"1\", forward".into());
            vec![Lane {
                id: "1".into(),
                direction: Direction::Forward,
                traffic: BTreeMap::new(),
            }]
        }
        Some(lanes) if lanes.is_empty() => bail!("key `{key}.lanes`: expected at least one lane"),
        Some(lanes) => lanes
            .iter()
            .map(|l| Lane {
                id: l.id.clone(),
                direction: l.direction.unwrap_or(Direction::Forward),
                traffic: BTreeMap::new(),
            })
            .collect(),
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
    for day_type in &raw.day_types {
        check_day_type(&format!("{key}.day_types"), day_type, calendar)?;
    }
    let traffic = LaneTraffic::Synthetic(Box::new(daily_traffic(&key, raw, vehicles, default)?));
    let lane_id = lane.id.clone();
    for day_type in &raw.day_types {
        let key = format!("{key}.day_types");
        add_lane_traffic(sites, &raw.site, &lane_id, day_type, traffic.clone(), &key)?;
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
            Ok(())
        }
        None => Ok(()),
    }
}

fn check_day_type(key: &str, day_type: &str, calendar: &Calendar) -> Result<()> {
    let known: Vec<String> = calendar.weights().keys().cloned().collect();
    if !known.iter().any(|k| k == day_type) && !BUILT_IN_DAY_TYPES.contains(&day_type) {
        bail!(
            "key `{key}`: `{day_type}` is not a day type of the calendar: expected one of {}",
            known.join(", ")
        );
    }
    Ok(())
}

/// `[[recorded]]`: a file of recorded crossings gives its lanes' traffic on one day type.
fn attach_recorded(
    i: usize,
    raw: &RawRecorded,
    dir: &Path,
    sites: &mut [Site],
    vehicles: &BTreeMap<String, Vehicle>,
    calendar: &Calendar,
) -> Result<()> {
    let key = format!("recorded[{i}]");
    check_day_type(&format!("{key}.day_type"), &raw.day_type, calendar)?;
    let lanes: Vec<(String, String)> = sites
        .iter()
        .flat_map(|s| s.lanes.iter().map(|l| (s.id.clone(), l.id.clone())))
        .collect();
    let crossings = crate::recorded::read_recorded(&dir.join(&raw.file), &lanes, vehicles)?;
    for ((site_id, lane_id), list) in crossings {
        let traffic = LaneTraffic::Recorded(vec![list]);
        add_lane_traffic(sites, &site_id, &lane_id, &raw.day_type, traffic, &key)?;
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
            if counts.iter().any(|c| !(c.is_finite() && *c >= 0.0)) {
                bail!("key `{key}.hourly`: expected counts of at least 0");
            }
            (counts.iter().sum(), normalised(&counts))
        }
        (None, Some(n), profile) => {
            if !(n.is_finite() && n >= 0.0) {
                bail!("key `{key}.vehicles_per_day`: expected a number of at least 0, got {n}");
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
    if !(min_headway_s.is_finite() && min_headway_s >= 0.0) {
        bail!("key `{key}.min_headway_s`: expected seconds of at least 0");
    }
    let total: f64 = raw.mix.values().sum();
    if raw.mix.is_empty() || (total - 1.0).abs() > 1e-6 || raw.mix.values().any(|s| *s < 0.0) {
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

/// A speed: a string with its unit ("7mph", "12kmh", "3 m/s") or a bare number in m/s.
pub fn speed_value(key: &str, value: &toml::Value) -> Result<f64> {
    let (number, factor) = match value {
        toml::Value::Float(f) => (*f, 1.0),
        toml::Value::Integer(i) => (*i as f64, 1.0),
        toml::Value::String(s) => {
            let text = s.trim();
            let split = text
                .find(|c: char| c.is_ascii_alphabetic() || c == '/')
                .unwrap_or(text.len());
            let (num, unit) = text.split_at(split);
            let factor = speed_unit(unit.trim()).ok_or_else(|| {
                anyhow!("key `{key}`: `{s}`: unknown unit, expected mph, kmh (km/h) or m/s")
            })?;
            let n: f64 = num
                .trim()
                .parse()
                .map_err(|_| anyhow!("key `{key}`: `{s}` is not a speed such as \"7mph\""))?;
            (n, factor)
        }
        other => bail!(
            "key `{key}`: expected a speed such as \"7mph\" or a number in m/s, got {}",
            other.type_str()
        ),
    };
    if !(number.is_finite() && number >= 0.0) {
        bail!("key `{key}`: expected a speed of at least 0");
    }
    Ok(number * factor)
}
