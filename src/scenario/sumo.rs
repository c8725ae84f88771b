//! The `[sumo]` table of a scenario, checked at load: the sites placed on the network, the
//! route files' vTypes read, every setting with its default applied. Nothing runs here: SUMO
//! runs in the traffic stage (`traffic::sumo`).

use crate::traffic::vehicle_map::VehicleMap;
use crate::units::{check_crossing_speed, speed_value};
use anyhow::{anyhow, bail, Context, Result};
use bumpyield_core::Vehicle;
use serde::Deserialize;
use sha2::Digest;
use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;
use sumo_bridge::config::{read_config, EXIT_OPTIONS};
use sumo_bridge::confine::{additional_outputs, last_component};
use sumo_bridge::detectors::{holds_only_detectors, read_loops, UserLoop};
use sumo_bridge::net::{read_network, Network, SitePlacement};
use sumo_bridge::prepare::{prepare_network, Bump};
use sumo_bridge::sumo::OWN_OUTPUT_OPTIONS;
use sumo_bridge::vtypes::{read_vtypes, VType};
use sumo_bridge::watchdog::HUNG_AFTER;

/// A day: SUMO runs until then unless `[sumo] end_s` says otherwise (s); with a `config`, SUMO's
/// own `end` (or, without one, until the network is empty).
const DEFAULT_END_S: f64 = 86_400.0;

/// Options bumpyield sets itself, left out of a configuration's: the seed (the scenario's),
/// the files (given explicitly), the clients and the logs' verbosity.
const OWN_OPTIONS: &[&str] = &[
    "seed",
    "begin",
    "end",
    "remote-port",
    "num-clients",
    "no-step-log",
    "no-warnings",
    "configuration-file",
    "output-prefix",
];

/// Route files of a day type: one file or a list.
#[derive(Deserialize, Debug, Clone)]
#[serde(untagged)]
pub(crate) enum RouteFiles {
    One(String),
    Many(Vec<String>),
}

impl RouteFiles {
    fn files(&self) -> Vec<&str> {
        match self {
            RouteFiles::One(f) => vec![f.as_str()],
            RouteFiles::Many(list) => list.iter().map(String::as_str).collect(),
        }
    }
}

/// `[sumo]`.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct RawSumo {
    pub(crate) net: Option<String>,
    /// The scenario's SUMO configuration (`.sumocfg`): network, demand, additional files and
    /// every other option, as the user runs SUMO.
    pub(crate) config: Option<String>,
    /// The day types the configuration's own demand stands for.
    pub(crate) day_types: Option<Vec<String>>,
    #[serde(default)]
    pub(crate) routes: BTreeMap<String, RouteFiles>,
    /// Additional files for every day type, after the configuration's.
    #[serde(default)]
    pub(crate) additional: Vec<String>,
    /// SUMO options that override the configuration's, e.g. `{ "step-length" = "0.5" }`.
    #[serde(default)]
    pub(crate) options: BTreeMap<String, toml::Value>,
    /// An additional file whose induction loops each become a site (id = the loop's id).
    pub(crate) sites_from: Option<String>,
    pub(crate) source: Option<Source>,
    #[serde(default)]
    pub(crate) vtypes: BTreeMap<String, String>,
    #[serde(default)]
    pub(crate) gui_shapes: BTreeMap<String, String>,
    pub(crate) scale_mass: Option<bool>,
    pub(crate) end_s: Option<f64>,
    /// How long SUMO may use no CPU time before the run takes it for hung and ends it (s).
    pub(crate) hung_after_s: Option<f64>,
    pub(crate) bumps: Option<RawBumps>,
    pub(crate) join: Option<RawJoin>,
    /// `true`, or `{ speed, fuel_density_kg_per_l, fuel_heating_value_mj_per_kg }`: see
    /// [`Baseline`].
    pub(crate) baseline: Option<toml::Value>,
}

/// What the bumps are compared with (`[sumo] baseline`, `run --with-baseline`): SUMO runs the
/// same demand and seeds again without them, or with the bump edge kept at a speed limit (a
/// gate, a crossing, where vehicles must slow down anyway), both runs with SUMO's tripinfo
/// output and emissions device, and the vehicles' extra time and fuel are the differences.
#[derive(Debug, Clone, PartialEq)]
pub struct Baseline {
    /// The bump edge's speed limit in the baseline (m/s); None: no bump at all.
    pub speed_limit_mps: Option<f64>,
    /// What turns SUMO's fuel (mg) into litres and energy: by default petrol's.
    pub fuel_density_kg_per_l: f64,
    pub fuel_heating_value_mj_per_kg: f64,
}

/// Petrol (EN 228 E5) as the JEC Well-to-Wheels report v5 (2020, Appendix 1, fuel
/// properties) gives it: 745 kg/m³ and a lower heating value of 43.2 MJ/kg. SUMO's default
/// emission class (HBEFA4, PC petrol Euro 4) burns petrol.
pub const PETROL_DENSITY_KG_PER_L: f64 = 0.745;
pub const PETROL_HEATING_VALUE_MJ_PER_KG: f64 = 43.2;

impl Baseline {
    /// `[sumo] baseline` as written (None: off), checked; defaults go to `defaults`.
    pub(crate) fn checked(
        value: &toml::Value,
        defaults: &mut dyn FnMut(&str, String),
    ) -> Result<Option<Self>> {
        let table = match value {
            toml::Value::Boolean(false) => return Ok(None),
            toml::Value::Boolean(true) => toml::Table::new(),
            toml::Value::Table(t) => t.clone(),
            other => bail!(
                "key `sumo.baseline`: expected true, false or a table {{ speed = \"8mph\" }}, got {other}"
            ),
        };
        let known = [
            "speed",
            "fuel_density_kg_per_l",
            "fuel_heating_value_mj_per_kg",
        ];
        if let Some(k) = table.keys().find(|k| !known.contains(&k.as_str())) {
            bail!(
                "key `sumo.baseline.{k}`: unknown: expected {}",
                known.join(", ")
            );
        }
        let speed_limit_mps = table
            .get("speed")
            .map(|v| speed_limit("sumo.baseline.speed", v))
            .transpose()?;
        let mut number =
            |key: &str, default: f64, range: std::ops::RangeInclusive<f64>| match table.get(key) {
                None => {
                    defaults(&format!("sumo.baseline.{key}"), format!("{default}"));
                    Ok(default)
                }
                Some(v) => match v.as_float().or(v.as_integer().map(|i| i as f64)) {
                    Some(x) if range.contains(&x) => Ok(x),
                    _ => bail!(
                        "key `sumo.baseline.{key}`: expected a number from {} to {}, got {v}",
                        range.start(),
                        range.end()
                    ),
                },
            };
        Ok(Some(Self {
            speed_limit_mps,
            fuel_density_kg_per_l: number(
                "fuel_density_kg_per_l",
                PETROL_DENSITY_KG_PER_L,
                0.1..=2.0,
            )?,
            fuel_heating_value_mj_per_kg: number(
                "fuel_heating_value_mj_per_kg",
                PETROL_HEATING_VALUE_MJ_PER_KG,
                1.0..=150.0,
            )?,
        }))
    }
}

/// `[sumo] join = { address, order, day_type, wait_s }`: that day type's traffic comes from a
/// SUMO someone else runs (with `--remote-port` and `--num-clients`, and the detectors that
/// `bumpyield sumo prepare` writes), joined over TraCI as client number `order`, waiting up to
/// `wait_s` for it to accept and answer.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawJoin {
    address: String,
    order: i32,
    day_type: String,
    wait_s: Option<f64>,
}

/// A checked `[sumo] join`.
#[derive(Debug, Clone)]
pub(crate) struct Join {
    pub(crate) addr: SocketAddr,
    pub(crate) order: i32,
    pub(crate) day_type: String,
    /// How long to wait for that SUMO to accept the connection and answer first.
    pub(crate) wait: Duration,
}

/// `[sumo] bumps = { length_m, speed }`: write a bump edge into the network at every site.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawBumps {
    pub(crate) length_m: f64,
    pub(crate) speed: toml::Value,
}

/// A site's place on the network: `edge` (all its lanes) or `lanes`, at `pos` (m), or at an
/// induction loop of the scenario's additional files (`detector`: its lane and position).
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct RawPlacement {
    edge: Option<String>,
    #[serde(default)]
    lanes: Vec<String>,
    pos: Option<f64>,
    detector: Option<String>,
    /// A point in network coordinates (m): the nearest lane passenger cars may drive.
    x: Option<f64>,
    y: Option<f64>,
    /// A point in WGS84 degrees, through the network's projection.
    lon: Option<f64>,
    lat: Option<f64>,
}

/// `[sumo] sites_from`: a site id and its place for every induction loop of that file.
pub(crate) fn sites_from(raw: &RawSumo, dir: &Path) -> Result<Vec<(String, RawPlacement)>> {
    let Some(file) = &raw.sites_from else {
        return Ok(Vec::new());
    };
    let loops = read_loops(&[dir.join(file)]).context("key `sumo.sites_from`")?;
    if loops.is_empty() {
        bail!("key `sumo.sites_from`: {file} has no induction loop (e1Detector, inductionLoop, instantInductionLoop)");
    }
    Ok(loops
        .into_iter()
        .map(|l| {
            let placement = RawPlacement {
                edge: None,
                lanes: Vec::new(),
                pos: None,
                detector: Some(l.id.clone()),
                x: None,
                y: None,
                lon: None,
                lat: None,
            };
            (l.id, placement)
        })
        .collect())
}

/// SUMO's network and demand, resolved: per day type its route files, the additional files
/// SUMO loads, the user's detectors (read for sites) and the options SUMO runs with.
#[derive(Debug, Clone)]
pub(crate) struct Demand {
    /// The network as given (absolute).
    pub(crate) net: PathBuf,
    pub(crate) routes: BTreeMap<String, Vec<PathBuf>>,
    pub(crate) additional: Vec<PathBuf>,
    /// The induction loops of the configuration's and `[sumo] additional` files.
    pub(crate) loops: Vec<UserLoop>,
    /// SHA-256 of every SUMO input (configuration, network, route and additional files), by
    /// path relative to the scenario's folder: editing one changes the record.
    pub(crate) inputs_sha256: BTreeMap<String, String>,
    /// `--name=value` options (the configuration's, `[sumo] options` over them; the
    /// configuration's outputs renamed into the run's folder).
    pub(crate) options: Vec<String>,
    pub(crate) begin_s: Option<f64>,
    pub(crate) end_s: Option<f64>,
}

#[derive(Deserialize, Debug, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum Source {
    SumoOutput,
    /// SUMO streams the instant-loop output to a socket we listen on.
    SumoOutputSocket,
    Traci,
    /// SUMO in this process (feature `libsumo`); one simulation at a time.
    Libsumo,
}

/// The `[sumo]` table, checked at load: the sites placed on the network, the vTypes of the
/// route files, and every setting with its default applied.
#[derive(Debug, Clone)]
pub struct SumoSetup {
    pub(crate) raw: RawSumo,
    /// The scenario's folder: SUMO's relative paths are relative to it.
    pub(crate) dir: PathBuf,
    pub(crate) demand: Demand,
    /// The sites on the given network, in the scenario's order.
    pub placements: Vec<SitePlacement>,
    pub(crate) bump: Option<Bump>,
    pub(crate) vtypes: BTreeMap<String, VType>,
    pub(crate) map: VehicleMap,
    pub(crate) source: Source,
    pub(crate) scale_mass: bool,
    pub(crate) join: Option<Join>,
    /// `sumo.hung_after_s`: how long SUMO may use no CPU time.
    pub(crate) hung_after: std::time::Duration,
    pub(crate) replications: u32,
    pub(crate) seed: u64,
    /// What the bumps' cost to traffic is measured against, when asked.
    pub baseline: Option<Baseline>,
}

/// Places each site on the network: `sites` gives each site's id and `site[i].sumo`; no two
/// harvesters may overlap ([`check_overlaps`]).
fn place_on_network(
    demand: &Demand,
    inputs: &SumoInputs<'_>,
    bump: Option<Bump>,
    defaults: &mut dyn FnMut(&str, String),
) -> Result<Vec<SitePlacement>> {
    let sites = inputs.sites;
    let net = read_network(&demand.net).context("the network")?;
    let mut placements = Vec::new();
    for (i, (id, placement)) in sites.iter().enumerate() {
        let key = format!("site[{i}].sumo");
        let p = placement
            .as_ref()
            .ok_or_else(|| anyhow!("key `{key}`: a scenario with [sumo] needs each site's place: {{ edge = \"...\", pos = ... }}, {{ detector = \"...\" }}, {{ x = ..., y = ... }} or {{ lon = ..., lat = ... }}"))?;
        let placed = match point_of(&net, p).with_context(|| format!("key `{key}`"))? {
            Some(point) => place_at_point(&net, id, point, &key, defaults),
            None => place(&net, demand, id, p),
        };
        placements.push(placed.with_context(|| format!("key `{key}`"))?);
    }
    check_overlaps(&net, &placements, inputs.cover_lengths_m, bump)?;
    Ok(placements)
}

/// Refuses two harvesters at one place: on a lane, two sites' stretches (each site's bump with
/// `[sumo] bumps`, else its cover, centred on its position) may touch end to end but not
/// overlap, or SUMO's vehicles would be counted at both. With bumps, netconvert splits the
/// whole edge, so bumps on one edge are either the same (sites on its other lanes) or apart.
/// The least road between two bump edges (m): netconvert splits an edge once at a point, and
/// SUMO's shortest edge is its POSITION_EPS, 0.1 m.
const BUMP_GAP_M: f64 = 0.1;

fn check_overlaps(
    net: &Network,
    placements: &[SitePlacement],
    cover_lengths_m: &[f64],
    bump: Option<Bump>,
) -> Result<()> {
    // (the edge with bumps, else the lane; position; lane; site) of every lane of every site,
    // in order along each edge or lane: an overlap anywhere shows between neighbours.
    let mut spots: Vec<(&str, f64, &str, usize)> = Vec::new();
    for (i, p) in placements.iter().enumerate() {
        for lane in &p.lanes {
            let along = match (bump, net.lanes.get(lane)) {
                (Some(_), Some(info)) => info.edge.as_str(),
                _ => lane.as_str(),
            };
            spots.push((along, p.pos_m, lane, i));
        }
    }
    spots.sort_by(|a, b| a.0.cmp(b.0).then(a.1.total_cmp(&b.1)).then(a.2.cmp(b.2)));
    let length = |i: usize| bump.map_or(cover_lengths_m[i], |b| b.length_m);
    let what = if bump.is_some() { "bump" } else { "harvester" };
    for pair in spots.windows(2) {
        let ((along, pa, lane_a, a), (along_b, pb, lane_b, b)) = (pair[0], pair[1]);
        let gap = pb - pa;
        // Harvesters end to end are apart, to a micrometre; bump edges need an edge between
        // them (netconvert cannot split an edge twice at one point). Sites at one position on
        // two lanes of an edge share its bump.
        let apart = match bump {
            Some(_) => (length(a) + length(b)) / 2.0 + BUMP_GAP_M,
            None => (length(a) + length(b)) / 2.0,
        };
        let shared_bump = bump.is_some() && gap == 0.0 && lane_a != lane_b;
        if along != along_b || shared_bump || gap >= apart - 1e-6 {
            continue;
        }
        // Named in the scenario's order.
        let (first, second) = (a.min(b), a.max(b));
        let site = |i: usize| (&placements[i].site, metres(placements[i].pos_m));
        let ((id1, pos1), (id2, pos2)) = (site(first), site(second));
        if lane_a == lane_b && a == b {
            bail!("key `site[{a}].sumo`: site `{id1}` names lane `{lane_a}` twice");
        }
        if lane_a == lane_b {
            bail!(
                "key `site[{second}].sumo`: sites `{id1}` and `{id2}` overlap on lane `{lane_a}`: their {what}s ({} m and {} m long) are centred at {pos1} m and {pos2} m, so a vehicle would be counted at both; put them at least {} m apart{}",
                metres(length(first)),
                metres(length(second)),
                metres(apart),
                if bump.is_some() { " (a bump edge needs a stretch of road before the next)" } else { " (end to end is fine)" }
            );
        }
        if bump.is_some() {
            bail!(
                "key `site[{second}].sumo`: the bumps of sites `{id1}` (at {pos1} m) and `{id2}` (at {pos2} m) overlap on edge `{along}` (lanes `{lane_a}` and `{lane_b}`): a bump is written across the whole edge, so sites on one edge are at the same position or at least {} m apart",
                metres(apart)
            );
        }
    }
    Ok(())
}

/// A length for messages: to the millimetre, without trailing zeros.
fn metres(m: f64) -> String {
    let text = format!("{m:.3}");
    text.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// The point a placement gives (`x`, `y` or `lon`, `lat`), in network coordinates.
fn point_of(net: &Network, p: &RawPlacement) -> Result<Option<(f64, f64)>> {
    let others = p.edge.is_some() || !p.lanes.is_empty() || p.pos.is_some() || p.detector.is_some();
    let point = match (p.x, p.y, p.lon, p.lat) {
        (None, None, None, None) => return Ok(None),
        (Some(x), Some(y), None, None) => (x, y),
        (None, None, Some(lon), Some(lat)) => {
            if !((-180.0..=180.0).contains(&lon) && (-90.0..=90.0).contains(&lat)) {
                bail!("lon = {lon}, lat = {lat}: expected degrees (-180 to 180, -90 to 90)");
            }
            net.lonlat_to_xy(lon, lat)?
        }
        _ => {
            bail!("a point is `x` and `y` (network coordinates) or `lon` and `lat` (degrees), both")
        }
    };
    if others {
        bail!("a point gives the lane and the position: no `edge`, `lanes`, `pos` or `detector` beside it");
    }
    if !(point.0.is_finite() && point.1.is_finite()) {
        bail!("the point is not on the map");
    }
    Ok(Some(point))
}

/// A site at the lane passenger cars may drive nearest to `point`, said in the defaults.
fn place_at_point(
    net: &Network,
    id: &str,
    point: (f64, f64),
    key: &str,
    defaults: &mut dyn FnMut(&str, String),
) -> Result<SitePlacement> {
    let (lane, pos, distance) = net
        .nearest_passenger_lane(point.0, point.1)
        .ok_or_else(|| anyhow!("the network has no lane passenger cars may drive"))?;
    defaults(
        key,
        format!(
            "lane `{lane}` at {pos:.2} m, the nearest lane passenger cars may drive to ({:.2}, {:.2}), {distance:.2} m away",
            point.0, point.1
        ),
    );
    Ok(net.place(id, None, std::slice::from_ref(&lane), pos)?)
}

fn place(net: &Network, demand: &Demand, id: &str, p: &RawPlacement) -> Result<SitePlacement> {
    let Some(detector) = &p.detector else {
        let pos = p
            .pos
            .ok_or_else(|| anyhow!("missing `pos` (m from the lane's start)"))?;
        return Ok(net.place(id, p.edge.as_deref(), &p.lanes, pos)?);
    };
    if p.edge.is_some() || !p.lanes.is_empty() || p.pos.is_some() {
        bail!("`detector` gives the lane and the position: no `edge`, `lanes` or `pos` beside it");
    }
    let found = demand
        .loops
        .iter()
        .find(|l| &l.id == detector)
        .ok_or_else(|| {
            anyhow!(
                "no induction loop `{detector}` in the configuration's or [sumo] additional files"
            )
        })?;
    let length = net.lanes.get(&found.lane).map_or(0.0, |l| l.length_m);
    // SUMO counts a negative position back from the lane's end.
    let pos = if found.pos_m < 0.0 {
        length + found.pos_m
    } else {
        found.pos_m
    };
    Ok(net.place(id, None, std::slice::from_ref(&found.lane), pos)?)
}

/// The network and demand of `[sumo]`: from `config` (with `routes`, `additional` and
/// `options` over it), or from `net` and `routes`.
fn resolve_demand(
    raw: &RawSumo,
    dir: &Path,
    defaults: &mut dyn FnMut(&str, String),
) -> Result<Demand> {
    let exists = |file: PathBuf, key: &str| -> Result<PathBuf> {
        check_sumo_path(&file.to_string_lossy(), key)?;
        std::fs::canonicalize(&file)
            .with_context(|| format!("key `{key}`: cannot find {}", file.display()))
    };
    let config = match &raw.config {
        Some(c) => Some(read_config(&dir.join(c)).context("key `sumo.config`")?),
        None => None,
    };
    let config_file = |what: &str, file: &Path| {
        let cfg = raw.config.as_deref().unwrap_or_default();
        exists(file.to_path_buf(), "sumo.config")
            .with_context(|| format!("{cfg} names the {what} {}", file.display()))
    };
    let net = match (&raw.net, &config) {
        (Some(n), _) => exists(dir.join(n), "sumo.net")?,
        (None, Some(c)) => match c.files("net-file").first() {
            Some(f) => config_file("net-file", f)?,
            None => {
                bail!("key `sumo.config`: the configuration names no net-file: give [sumo] net")
            }
        },
        (None, None) => bail!("key `sumo`: expected `net` (and `routes`) or `config`"),
    };
    let mut routes: BTreeMap<String, Vec<PathBuf>> = BTreeMap::new();
    if let Some(c) = &config {
        let files = c
            .files("route-files")
            .iter()
            .map(|f| config_file("route file", f))
            .collect::<Result<Vec<_>>>()?;
        let day_types = raw.day_types.clone().unwrap_or_default();
        if day_types.is_empty() {
            bail!("key `sumo.day_types`: with a `config`, say which day types its demand stands for, e.g. [\"weekday\"]");
        }
        for d in day_types {
            routes.insert(d, files.clone());
        }
    } else if raw.day_types.is_some() {
        bail!("key `sumo.day_types`: day types of a configuration's demand: give `config` too");
    }
    for (day_type, files) in &raw.routes {
        let key = format!("sumo.routes.{day_type}");
        let files = files
            .files()
            .iter()
            .map(|f| exists(dir.join(f), &key))
            .collect::<Result<Vec<_>>>()?;
        routes.insert(day_type.clone(), files);
    }
    let mut additional = Vec::new();
    if let Some(c) = &config {
        for f in c.files("additional-files") {
            additional.push(config_file("additional file", &f)?);
        }
    }
    for (i, f) in raw.additional.iter().enumerate() {
        additional.push(exists(dir.join(f), &format!("sumo.additional[{i}]"))?);
    }
    let mut loop_files = additional.clone();
    if let Some(f) = &raw.sites_from {
        let f = exists(dir.join(f), "sumo.sites_from")?;
        if !loop_files.contains(&f) {
            loop_files.push(f);
        }
    }
    let loops = read_loops(&loop_files).context("the additional files")?;
    let mut inputs_sha256 = BTreeMap::new();
    let config_path = match &raw.config {
        Some(c) => Some(std::fs::canonicalize(dir.join(c))?),
        None => None,
    };
    for file in config_path
        .iter()
        .chain([&net])
        .chain(routes.values().flatten())
        .chain(&loop_files)
    {
        let bytes =
            std::fs::read(file).with_context(|| format!("cannot read {}", file.display()))?;
        inputs_sha256.insert(
            shown_path(dir, file),
            super::hex(&sha2::Sha256::digest(&bytes)),
        );
    }
    let mut loaded = Vec::new();
    for file in additional {
        if holds_only_detectors(&file)? {
            // Detectors do not change the traffic: SUMO runs faster without them.
            defaults(
                &format!("sumo: additional file {}", shown_path(dir, &file)),
                "detectors only: read for sites, not loaded into SUMO".into(),
            );
        } else {
            // Their outputs go into the run's folder: a folder they name must exist, and none
            // may be a TCP connection.
            additional_outputs(&file, &mut Default::default()).context("the additional files")?;
            loaded.push(file);
        }
    }
    let mut options: Vec<(String, String)> = Vec::new();
    let mut outputs = Vec::new();
    if let Some(c) = &config {
        if let Some(o) = c
            .options
            .iter()
            .find(|o| EXIT_OPTIONS.contains(&o.name.as_str()))
        {
            bail!(
                "key `sumo.config`: {}, line {}: <{}> makes SUMO exit without simulating: remove it",
                c.file.display(),
                o.line,
                o.name
            );
        }
        for o in c.plain_options() {
            options.push((o.name.clone(), o.value.clone()));
        }
        for o in c.output_options() {
            // SUMO takes `host:port` (a colon past the second character) as a TCP connection.
            if let Some(socket) = o
                .value
                .split(',')
                .find(|f| f.find(':').is_some_and(|c| c > 1))
            {
                bail!(
                    "key `sumo.config`: {}, line {}: <{} value=\"{}\"> names a TCP connection (host:port): a scenario's SUMO connects nowhere; name a file",
                    shown_path(dir, &c.file),
                    o.line,
                    o.name,
                    socket.trim()
                );
            }
            // Into the run's outputs, each file under its own name (SUMO's `--output-prefix`
            // would need the folders it names inside the run's folder).
            let names: Vec<&str> = o
                .value
                .split(',')
                .map(|f| last_component(f.trim()))
                .collect();
            let name = names.join(",");
            defaults(
                &format!("sumo: the configuration's {}", o.name),
                format!("\"{name}\" in the run's folder"),
            );
            outputs.push((o.name.clone(), name));
        }
    }
    for (name, value) in &raw.options {
        let value = match value {
            toml::Value::String(v) => v.clone(),
            other => other.to_string(),
        };
        if sumo_bridge::config::is_output_option(name)
            || sumo_bridge::config::INPUT_FILE_OPTIONS.contains(&name.as_str())
        {
            bail!("key `sumo.options.{name}`: files are given by `config`, `net`, `routes` and `additional`; outputs go into the run's folder");
        }
        if EXIT_OPTIONS.contains(&name.as_str()) {
            bail!("key `sumo.options.{name}`: makes SUMO exit without simulating");
        }
        match options.iter_mut().find(|(n, _)| n == name) {
            Some(o) => o.1 = value,
            None => options.push((name.clone(), value)),
        }
    }
    // bumpyield reads its own outputs with its own output settings (SUMO has one for all).
    for (name, value) in &options {
        if let Some((_, own)) = OWN_OUTPUT_OPTIONS.iter().find(|(n, _)| n == name) {
            if value != own {
                defaults(
                    &format!("sumo: SUMO option {name}"),
                    format!("\"{own}\" in place of \"{value}\": bumpyield reads its detectors and trips with it, and SUMO has one setting for all outputs"),
                );
            }
        }
    }
    // Where the option SUMO runs with was written, for messages: `[sumo] options` over the
    // configuration.
    let written = |name: &str| match &config {
        _ if raw.options.contains_key(name) => format!("key `sumo.options.{name}`"),
        Some(c) => match c.options.iter().find(|o| o.name == name) {
            Some(o) => format!(
                "key `sumo.config`: {}, line {}: <{name}>",
                shown_path(dir, &c.file),
                o.line
            ),
            None => format!("SUMO option `{name}`"),
        },
        None => format!("SUMO option `{name}`"),
    };
    let number = |name: &str| -> Result<Option<f64>> {
        options
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| {
                v.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| anyhow!("{}: expected seconds, got \"{v}\"", written(name)))
            })
            .transpose()
    };
    let begin_s = number("begin")?;
    if let Some(step) = number("step-length")? {
        if !(0.001..=10.0).contains(&step) {
            bail!(
                "{}: expected 0.001 to 10 s, got {step}",
                written("step-length")
            );
        }
    }
    let (end_s, end_key) = match (raw.end_s, number("end")?) {
        (Some(e), _) => (Some(e), "key `sumo.end_s`".to_string()),
        (None, Some(e)) => (Some(e), written("end")),
        (None, None) if config.is_none() => {
            defaults("sumo.end_s", format!("{DEFAULT_END_S}"));
            (Some(DEFAULT_END_S), String::new())
        }
        (None, None) => {
            defaults(
                "sumo.end_s",
                "none: SUMO runs until the network is empty".into(),
            );
            (None, String::new())
        }
    };
    if let Some(e) = end_s {
        if !(e > 0.0 && e <= crate::units::DAY_S) {
            bail!("{end_key}: expected an end from above 0 to 86400 s (a day), got {e}");
        }
    }
    let mut args: Vec<String> = options
        .iter()
        .filter(|(n, _)| {
            !OWN_OPTIONS.contains(&n.as_str()) && OWN_OUTPUT_OPTIONS.iter().all(|(o, _)| o != n)
        })
        .map(|(n, v)| format!("--{n}={v}"))
        .collect();
    args.extend(outputs.iter().map(|(n, v)| format!("--{n}={v}")));
    Ok(Demand {
        net,
        routes,
        additional: loaded,
        loops,
        inputs_sha256,
        options: args,
        begin_s,
        end_s,
    })
}

fn checked_bump(raw: &RawSumo) -> Result<Option<Bump>> {
    let Some(bumps) = &raw.bumps else {
        return Ok(None);
    };
    if !(bumps.length_m > 0.0 && bumps.length_m <= 50.0) {
        bail!(
            "key `sumo.bumps.length_m`: expected a length from above 0 to 50 m, got {}",
            bumps.length_m
        );
    }
    Ok(Some(Bump {
        length_m: bumps.length_m,
        speed_mps: speed_limit("sumo.bumps.speed", &bumps.speed)?,
    }))
}

/// A bump edge's speed limit (`bumps.speed`, `baseline.speed`): one that vehicles cross the
/// bump at, so within the crossing speeds the model runs for.
fn speed_limit(key: &str, value: &toml::Value) -> Result<f64> {
    let speed_mps = speed_value(key, value)?;
    check_crossing_speed(speed_mps, &format!("key `{key}` = {value}"))?;
    Ok(speed_mps)
}

/// Everything a scenario's SUMO runs need, checked, without running anything.
pub struct SumoInputs<'a> {
    pub raw: &'a RawSumo,
    pub sites: &'a [(String, Option<RawPlacement>)],
    /// Each site's cover length along the lane (its design's), in the order of `sites`.
    pub cover_lengths_m: &'a [f64],
    pub dir: &'a Path,
    pub vehicles: &'a BTreeMap<String, Vehicle>,
    pub replications: u32,
    pub seed: u64,
}

/// Checks `[sumo]` and places the sites; defaults go to `defaults`, warnings to `warnings`.
pub fn check_sumo(
    inputs: &SumoInputs<'_>,
    defaults: &mut dyn FnMut(&str, String),
    warnings: &mut Vec<String>,
) -> Result<SumoSetup> {
    let raw = inputs.raw;
    // SUMO's seeds are 32-bit: replication r runs with the scenario's seed + r.
    let last_seed = inputs.seed.checked_add(u64::from(inputs.replications) - 1);
    if last_seed.is_none_or(|s| s > i32::MAX as u64) {
        bail!(
            "key `scenario.seed` (or --seed) {}: SUMO takes 32-bit seeds, and replication r runs with seed + r: expected a seed of at most {}",
            inputs.seed,
            i32::MAX as u64 - u64::from(inputs.replications) + 1
        );
    }
    let source = raw.source.unwrap_or_else(|| {
        defaults("sumo.source", "\"sumo-output\"".into());
        Source::SumoOutput
    });
    // Absolute, so that SUMO's paths and the records relative to it are the same from anywhere.
    let dir = std::fs::canonicalize(inputs.dir)
        .with_context(|| format!("cannot find {}", inputs.dir.display()))?;
    let demand = resolve_demand(raw, &dir, defaults)?;
    let bump = checked_bump(raw)?;
    let placements = place_on_network(&demand, inputs, bump, defaults)?;
    let join = check_join(raw, &demand, inputs.replications)?;
    let hung_after = hung_after(raw, defaults)?;
    let scale_mass = raw.scale_mass.unwrap_or_else(|| {
        defaults("sumo.scale_mass", "false".into());
        false
    });
    // SUMO's vTypes wherever it finds them: route files and additional files.
    let mut vtype_files: Vec<&Path> = Vec::new();
    for f in demand.routes.values().flatten().chain(&demand.additional) {
        if !vtype_files.contains(&f.as_path()) {
            vtype_files.push(f);
        }
    }
    let vtypes =
        read_vtypes(&vtype_files).context("the vTypes of the route and additional files")?;
    for (table, map) in [("vtypes", &raw.vtypes), ("gui_shapes", &raw.gui_shapes)] {
        for (key, vehicle) in map {
            if !inputs.vehicles.contains_key(vehicle) {
                bail!("key `sumo.{table}.\"{key}\"`: `{vehicle}` is not a vehicle of the scenario");
            }
        }
    }
    if let Some(key) = raw.vtypes.keys().find(|k| !vtypes.contains_key(*k)) {
        let known: Vec<&str> = vtypes.keys().map(String::as_str).collect();
        bail!(
            "key `sumo.vtypes.\"{key}\"`: no vType `{key}` in the route files: expected one of {}",
            known.join(", ")
        );
    }
    let map = VehicleMap {
        by_vtype: raw.vtypes.clone(),
        by_gui_shape: raw.gui_shapes.clone(),
    };
    // Every vType SUMO may send must resolve, said before SUMO runs.
    for vt in vtypes.values() {
        map.resolve(&crate::traffic::vehicle_map::Described {
            vtype: Some(&vt.id),
            gui_shape: vt.gui_shape.as_deref(),
            vclass: &vt.vclass,
        })?;
    }
    for shape in raw.gui_shapes.keys() {
        if !vtypes
            .values()
            .any(|v| v.gui_shape.as_deref() == Some(shape))
        {
            warnings.push(format!(
                "key `sumo.gui_shapes.\"{shape}\"`: no vType of the route files has guiShape `{shape}`; the mapping is not used"
            ));
        }
    }
    let baseline = match &raw.baseline {
        Some(v) => Baseline::checked(v, defaults)?,
        None => None,
    };
    let setup = SumoSetup {
        raw: raw.clone(),
        dir,
        demand,
        placements,
        bump,
        vtypes,
        map,
        source,
        scale_mass,
        join,
        hung_after,
        replications: inputs.replications,
        seed: inputs.seed,
        baseline,
    };
    setup.check_baseline("key `sumo.baseline`")?;
    Ok(setup)
}

impl SumoSetup {
    /// The network of the baseline runs, None without a baseline: the scenario's (no bumps),
    /// or with the bump edges at the baseline's speed limit, written into `folder`.
    pub(crate) fn baseline_network(&self, folder: &Path) -> Result<Option<PathBuf>> {
        let (Some(baseline), Some(bump)) = (&self.baseline, self.bump) else {
            return Ok(None);
        };
        let Some(speed_mps) = baseline.speed_limit_mps else {
            return Ok(Some(self.demand.net.clone()));
        };
        let prepared = folder.join("baseline.net.xml");
        let limited = Bump { speed_mps, ..bump };
        prepare_network(&self.demand.net, &self.placements, limited, &prepared)
            .context("key `sumo.baseline.speed`")?;
        Ok(Some(prepared))
    }

    /// `run --with-baseline`: the baseline without bumps unless the scenario says otherwise.
    pub fn enable_baseline(&mut self, defaults: &mut Vec<String>) -> Result<()> {
        if self.baseline.is_none() {
            let mut note = |key: &str, value: String| defaults.push(format!("{key} = {value}"));
            self.baseline = Baseline::checked(&toml::Value::Boolean(true), &mut note)?;
        }
        self.check_baseline("--with-baseline")
    }

    /// A baseline needs bumps to leave out, and SUMO run by bumpyield from its output files
    /// (its tripinfo output is read once SUMO has ended).
    fn check_baseline(&self, what: &str) -> Result<()> {
        if self.baseline.is_none() {
            return Ok(());
        }
        if self.bump.is_none() {
            bail!("{what}: needs `sumo.bumps` (without bumps SUMO's traffic is the baseline)");
        }
        if self.source != Source::SumoOutput || self.join.is_some() {
            bail!("{what}: needs `sumo.source = \"sumo-output\"` and no `sumo.join` (the trips are read from SUMO's tripinfo output once it has ended)");
        }
        Ok(())
    }
}

/// A path for the records, so that they are the same wherever the scenario's folder `dir`
/// (absolute) lies: relative to it, with `..` for a file beside it (`../shared/city.net.xml`);
/// absolute only for a file that shares no folder with it but the root (`/data/city.net.xml`).
pub(crate) fn shown_path(dir: &Path, path: &Path) -> String {
    let shared = dir
        .components()
        .zip(path.components())
        .take_while(|(a, b)| a == b)
        .count();
    let below_root = usize::from(dir.has_root());
    if path.is_relative() || shared <= below_root {
        return path.to_string_lossy().into_owned();
    }
    let up = dir.components().count() - shared;
    let relative: PathBuf = std::iter::repeat_n(Path::new(".."), up)
        .chain(
            path.components()
                .skip(shared)
                .map(|c| Path::new(c.as_os_str())),
        )
        .collect();
    relative.to_string_lossy().into_owned()
}

/// SUMO splits list options at commas: a file name with one would be read as two files.
fn check_sumo_path(file: &str, key: &str) -> Result<()> {
    if file.contains(',') {
        bail!("key `{key}`: `{file}`: SUMO reads a comma as a list separator, so a file name must not contain one");
    }
    Ok(())
}

impl SumoSetup {
    /// The day types that have a demand (route files).
    pub fn day_types(&self) -> impl Iterator<Item = &str> {
        self.demand.routes.keys().map(String::as_str)
    }

    /// The key that gives a day type its demand, as the scenario writes it: `sumo.routes.NAME`,
    /// else `sumo.day_types` (the configuration's demand).
    pub fn day_type_key(&self, day_type: &str) -> String {
        if self.raw.routes.contains_key(day_type) {
            format!("sumo.routes.{day_type}")
        } else {
            "sumo.day_types".into()
        }
    }

    /// Where SUMO runs: the sites on the network SUMO runs (the bumps written in when asked,
    /// in `folder`).
    pub(crate) fn network(&self, folder: &Path) -> Result<(PathBuf, Vec<SitePlacement>)> {
        match self.bump {
            None => Ok((self.demand.net.clone(), self.placements.clone())),
            Some(bump) => {
                let prepared = folder.join("bumps.net.xml");
                let placements =
                    prepare_network(&self.demand.net, &self.placements, bump, &prepared)
                        .context("key `sumo.bumps`")?;
                Ok((prepared, placements))
            }
        }
    }
}

/// `sumo.hung_after_s`: from 1 s to a day; by default [`HUNG_AFTER`].
fn hung_after(raw: &RawSumo, defaults: &mut dyn FnMut(&str, String)) -> Result<Duration> {
    let Some(s) = raw.hung_after_s else {
        defaults("sumo.hung_after_s", format!("{}", HUNG_AFTER.as_secs()));
        return Ok(HUNG_AFTER);
    };
    wait_s(
        "sumo.hung_after_s",
        s,
        "that SUMO may use no CPU time before it is taken for hung",
    )
}

/// A wait of 1 s to a day, given in seconds under `key`: how long `what`.
fn wait_s(key: &str, s: f64, what: &str) -> Result<Duration> {
    if !(1.0..=crate::units::DAY_S).contains(&s) {
        bail!("key `{key}`: expected seconds from 1 to 86400 {what}, got {s}");
    }
    Ok(Duration::from_secs_f64(s))
}

/// How long a join waits for its SUMO by default: SUMO answers once every client is there
/// and it has loaded the network.
const JOIN_WAIT: Duration = Duration::from_secs(300);

fn check_join(raw: &RawSumo, demand: &Demand, replications: u32) -> Result<Option<Join>> {
    let Some(join) = &raw.join else {
        return Ok(None);
    };
    let addr = join.address.parse().map_err(|_| {
        anyhow!(
            "key `sumo.join.address`: expected host:port such as \"127.0.0.1:8813\", got `{}`",
            join.address
        )
    })?;
    if !demand.routes.contains_key(&join.day_type) {
        bail!(
            "key `sumo.join.day_type`: `{}` has no route file: expected a day type of `sumo.routes` or `sumo.day_types` (its vTypes come from the route files)",
            join.day_type
        );
    }
    if replications != 1 {
        bail!("key `sumo.join`: a joined SUMO is one run of its day type: set calendar.replications = 1 (it is {replications})");
    }
    let wait = match join.wait_s {
        None => JOIN_WAIT,
        Some(s) => wait_s(
            "sumo.join.wait_s",
            s,
            "to wait for that SUMO to accept the connection and answer",
        )?,
    };
    Ok(Some(Join {
        addr,
        order: join.order,
        day_type: join.day_type.clone(),
        wait,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sites on a two-lane edge `e` (100 m): (site, lanes, position).
    fn overlaps(sites: &[(&str, &[&str], f64)], bump: Option<Bump>) -> Result<()> {
        let dir = tempfile::tempdir().expect("dir");
        let file = dir.path().join("two.net.xml");
        std::fs::write(
            &file,
            r#"<net><edge id="e" from="a" to="b"><lane id="e_0" index="0" speed="13.9" length="100"/><lane id="e_1" index="1" speed="13.9" length="100"/></edge></net>"#,
        )
        .expect("write");
        let net = read_network(&file).expect("network");
        let placements: Vec<SitePlacement> = sites
            .iter()
            .map(|(site, lanes, pos_m)| SitePlacement {
                site: site.to_string(),
                lanes: lanes.iter().map(|l| l.to_string()).collect(),
                pos_m: *pos_m,
            })
            .collect();
        check_overlaps(&net, &placements, &vec![0.5; sites.len()], bump)
    }

    #[test]
    fn recorded_paths_do_not_depend_on_where_the_scenario_lies() {
        let dir = Path::new("/home/u/checkout/scenarios/city");
        let shown = |p: &str| shown_path(dir, Path::new(p));
        assert_eq!(
            shown("/home/u/checkout/scenarios/city/sumo/run.sumocfg"),
            "sumo/run.sumocfg"
        );
        assert_eq!(
            shown("/home/u/checkout/shared/city.net.xml"),
            "../../shared/city.net.xml"
        );
        assert_eq!(shown("/data/city.net.xml"), "/data/city.net.xml");
    }

    /// `[sumo] options` set SUMO's `end` without a configuration too (it was replaced by the
    /// default day unseen); one past the day is refused naming the key it was written under.
    #[test]
    fn an_end_in_the_options_is_the_runs_end() {
        let dir = tempfile::tempdir().expect("dir");
        let dir = dir.path().canonicalize().expect("dir");
        for file in ["n.net.xml", "r.rou.xml"] {
            std::fs::write(dir.join(file), "<x/>").expect("write");
        }
        let demand = |end: &str| {
            let raw: RawSumo = toml::from_str(&format!(
                "net = \"n.net.xml\"\nroutes = {{ weekday = \"r.rou.xml\" }}\noptions = {{ end = \"{end}\" }}"
            ))
            .expect("toml");
            resolve_demand(&raw, &dir, &mut |_, _| {})
        };
        assert_eq!(demand("3600").expect("loads").end_s, Some(3600.0));
        let err = demand("90000").expect_err("past the day").to_string();
        assert_eq!(
            err,
            "key `sumo.options.end`: expected an end from above 0 to 86400 s (a day), got 90000"
        );
    }

    #[test]
    fn bumps_on_one_edge_are_the_same_or_apart_and_covers_on_one_lane_apart() {
        let bump = Some(Bump {
            length_m: 4.0,
            speed_mps: 3.0,
        });
        // One bump edge for sites on both lanes; covers end to end, bumps with road between
        // (netconvert cannot split an edge twice at one point).
        overlaps(&[("a", &["e_0"], 50.0), ("b", &["e_1"], 50.0)], bump).expect("one bump");
        overlaps(&[("a", &["e_0"], 50.0), ("b", &["e_1"], 54.1)], bump).expect("a gap");
        let err = overlaps(&[("a", &["e_0"], 50.0), ("b", &["e_0"], 54.0)], bump)
            .expect_err("bumps end to end")
            .to_string();
        assert!(
            err.contains("put them at least 4.1 m apart (a bump edge needs a stretch of road before the next)"),
            "{err}"
        );
        overlaps(&[("a", &["e_0"], 50.0), ("b", &["e_0"], 50.5)], None).expect("covers");
        overlaps(&[("a", &["e_0"], 50.0), ("b", &["e_1"], 50.2)], None).expect("two lanes");
        let err = overlaps(&[("a", &["e_0"], 50.0), ("b", &["e_1"], 52.0)], bump)
            .expect_err("bumps overlap across lanes")
            .to_string();
        assert!(
            err.contains("key `site[1].sumo`: the bumps of sites `a` (at 50 m) and `b` (at 52 m) overlap on edge `e`"),
            "{err}"
        );
        let err = overlaps(&[("a", &["e_0"], 50.0), ("b", &["e_0"], 50.25)], None)
            .expect_err("covers overlap")
            .to_string();
        assert!(
            err.contains("sites `a` and `b` overlap on lane `e_0`: their harvesters (0.5 m and 0.5 m long) are centred at 50 m and 50.25 m"),
            "{err}"
        );
        let err = overlaps(&[("a", &["e_0", "e_1", "e_0"], 50.0)], bump)
            .expect_err("a lane twice")
            .to_string();
        assert!(err.contains("site `a` names lane `e_0` twice"), "{err}");
    }
}
