//! Traffic from SUMO (the `[sumo]` table of a scenario). At load, [`check_sumo`] places the
//! sites on the network and checks the table (no process started); [`run_sumo`] then writes
//! the bumps in (netconvert), runs SUMO once per day type and replication (seed = scenario seed
//! + replication) and gives each site lane its crossings as recorded traffic.

use crate::cancel::Cancel;
use crate::scenario::Scenario;
use crate::traffic::vehicle_map::{Described, VehicleMap};
use crate::traffic::{LaneTraffic, RecordedCrossing, TrafficPlan};
use crate::units::speed_value;
use anyhow::{anyhow, bail, Context, Result};
use bumpyield_core::Vehicle;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::ffi::OsString;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use sumo_bridge::detectors::{detectors, e1_file, Detector};
use sumo_bridge::net::{read_network, SitePlacement};
use sumo_bridge::prepare::{prepare_network, Bump};
use sumo_bridge::sumo::{InstantOutputSource, LiveOutputSource, SumoJob};
use sumo_bridge::traci::{TraciClient, TraciSource};
use sumo_bridge::vtypes::{read_vtypes, VType};
use sumo_bridge::{Crossing, CrossingSource};

/// A day: SUMO runs until then unless `[sumo] end_s` says otherwise (s).
const DEFAULT_END_S: f64 = 86_400.0;

/// `[sumo]`.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct RawSumo {
    net: String,
    source: Option<Source>,
    routes: BTreeMap<String, String>,
    #[serde(default)]
    vtypes: BTreeMap<String, String>,
    #[serde(default)]
    gui_shapes: BTreeMap<String, String>,
    scale_mass: Option<bool>,
    end_s: Option<f64>,
    bumps: Option<RawBumps>,
    join: Option<RawJoin>,
}

/// `[sumo] join = { address, order, day_type }`: that day type's traffic comes from a SUMO
/// someone else runs (with `--remote-port` and `--num-clients`, and the detectors that
/// `bumpyield sumo prepare` writes), joined over TraCI as client number `order`.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct RawJoin {
    address: String,
    order: i32,
    day_type: String,
}

/// A checked `[sumo] join`.
#[derive(Debug, Clone)]
struct Join {
    addr: SocketAddr,
    order: i32,
    day_type: String,
}

/// `[sumo] bumps = { length_m, speed }`: write a bump edge into the network at every site.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct RawBumps {
    length_m: f64,
    speed: toml::Value,
}

/// A site's place on the network: `edge` (all its lanes) or `lanes`, at `pos` (m).
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct RawPlacement {
    edge: Option<String>,
    #[serde(default)]
    lanes: Vec<String>,
    pos: f64,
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
    raw: RawSumo,
    /// The scenario's folder: SUMO's relative paths are relative to it.
    dir: PathBuf,
    /// The network as given (absolute).
    net_file: PathBuf,
    /// The sites on the given network, in the scenario's order.
    pub placements: Vec<SitePlacement>,
    bump: Option<Bump>,
    vtypes: BTreeMap<String, VType>,
    map: VehicleMap,
    source: Source,
    end_s: f64,
    scale_mass: bool,
    join: Option<Join>,
    replications: u32,
    seed: u64,
}

/// What one SUMO run was, for the record.
#[derive(Debug, Clone, Serialize)]
pub struct SumoRunRecord {
    pub day_type: String,
    pub replication: u32,
    pub source: String,
    pub args: Vec<String>,
}

/// Places each site on the network: `sites` gives each site's id and `site[i].sumo`.
fn place_on_network(
    raw: &RawSumo,
    sites: &[(String, Option<RawPlacement>)],
    dir: &Path,
) -> Result<(PathBuf, Vec<SitePlacement>)> {
    let net = read_network(&dir.join(&raw.net)).context("key `sumo.net`")?;
    let mut placements = Vec::new();
    for (i, (id, placement)) in sites.iter().enumerate() {
        let p = placement
            .as_ref()
            .ok_or_else(|| anyhow!("key `site[{i}].sumo`: a scenario with [sumo] needs each site's place: {{ edge = \"...\", pos = ... }}"))?;
        placements.push(
            net.place(id, p.edge.as_deref(), &p.lanes, p.pos)
                .with_context(|| format!("key `site[{i}].sumo`"))?,
        );
    }
    let net_file = std::fs::canonicalize(dir.join(&raw.net)).context("key `sumo.net`")?;
    Ok((net_file, placements))
}

fn checked_bump(raw: &RawSumo) -> Result<Option<Bump>> {
    let Some(bumps) = &raw.bumps else {
        return Ok(None);
    };
    let bump = Bump {
        length_m: bumps.length_m,
        speed_mps: speed_value("sumo.bumps.speed", &bumps.speed)?,
    };
    if !(bump.length_m > 0.0 && bump.length_m <= 50.0 && bump.speed_mps > 0.0) {
        bail!("key `sumo.bumps`: expected a length from above 0 to 50 m and a speed above 0");
    }
    Ok(Some(bump))
}

/// Everything a scenario's SUMO runs need, checked, without running anything.
pub struct SumoInputs<'a> {
    pub raw: &'a RawSumo,
    pub sites: &'a [(String, Option<RawPlacement>)],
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
    let (net_file, placements) = place_on_network(raw, inputs.sites, inputs.dir)?;
    let bump = checked_bump(raw)?;
    let join = check_join(raw, inputs.replications)?;
    let source = raw.source.unwrap_or_else(|| {
        defaults("sumo.source", "\"sumo-output\"".into());
        Source::SumoOutput
    });
    let end_s = raw.end_s.unwrap_or_else(|| {
        defaults("sumo.end_s", format!("{DEFAULT_END_S}"));
        DEFAULT_END_S
    });
    if !(end_s > 0.0 && end_s <= crate::units::DAY_S) {
        bail!("key `sumo.end_s`: expected seconds from above 0 to 86400 (a day), got {end_s}");
    }
    let scale_mass = raw.scale_mass.unwrap_or_else(|| {
        defaults("sumo.scale_mass", "false".into());
        false
    });
    for (day_type, file) in &raw.routes {
        check_sumo_path(file, &format!("sumo.routes.{day_type}"))?;
    }
    check_sumo_path(&raw.net, "sumo.net")?;
    let route_files: Vec<PathBuf> = raw.routes.values().map(|f| inputs.dir.join(f)).collect();
    let route_refs: Vec<&Path> = route_files.iter().map(|p| p.as_path()).collect();
    let vtypes = read_vtypes(&route_refs).context("key `sumo.routes`")?;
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
    Ok(SumoSetup {
        raw: raw.clone(),
        dir: std::fs::canonicalize(inputs.dir)
            .with_context(|| format!("cannot find {}", inputs.dir.display()))?,
        net_file,
        placements,
        bump,
        vtypes,
        map: VehicleMap {
            by_vtype: raw.vtypes.clone(),
            by_gui_shape: raw.gui_shapes.clone(),
        },
        source,
        end_s,
        scale_mass,
        join,
        replications: inputs.replications,
        seed: inputs.seed,
    })
}

/// SUMO splits list options at commas: a file name with one would be read as two files.
fn check_sumo_path(file: &str, key: &str) -> Result<()> {
    if file.contains(',') {
        bail!("key `{key}`: `{file}`: SUMO reads a comma as a list separator, so a file name must not contain one");
    }
    Ok(())
}

impl SumoSetup {
    /// The day types that have a route file.
    pub fn day_types(&self) -> impl Iterator<Item = &str> {
        self.raw.routes.keys().map(String::as_str)
    }

    /// Where SUMO runs: the sites on the network SUMO runs (the bumps written in when asked,
    /// in `folder`).
    fn network(&self, folder: &Path) -> Result<(PathBuf, Vec<SitePlacement>)> {
        match self.bump {
            None => Ok((self.net_file.clone(), self.placements.clone())),
            Some(bump) => {
                let prepared = folder.join("bumps.net.xml");
                let placements = prepare_network(&self.net_file, &self.placements, bump, &prepared)
                    .context("key `sumo.bumps`")?;
                Ok((prepared, placements))
            }
        }
    }
}

/// What `bumpyield sumo prepare` wrote, for running a scenario's SUMO outside bumpyield (to
/// look at the bumps in sumo-gui, or to run it with `[sumo] join`).
#[derive(Serialize, Debug)]
pub struct PreparedSumo {
    /// The network SUMO runs: the scenario's, or a copy with the bumps written in.
    pub net: PathBuf,
    /// An E1 induction loop per site lane, as a bumpyield TraCI client expects them.
    pub detectors: PathBuf,
    /// Per day type, SUMO's arguments as a bumpyield run gives them (replication 0).
    pub sumo_args: BTreeMap<String, Vec<String>>,
}

/// Places the sites (and writes the bumps in) as a run would, and writes the network and the
/// detectors into `out`.
pub fn prepare_files(setup: &SumoSetup, out: &Path) -> Result<PreparedSumo> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let absolute =
        |p: &Path| std::fs::canonicalize(p).with_context(|| format!("cannot find {}", p.display()));
    let net_out = out.join("bumps.net.xml");
    let (net, placements) = match setup.bump {
        Some(_) => {
            let folder =
                tempfile::tempdir().context("temporary folder for the prepared network")?;
            let (prepared, placements) = setup.network(folder.path())?;
            let bytes = std::fs::read(&prepared).context("the prepared network")?;
            crate::output::write_file(&net_out, &bytes, "sumo prepare")?;
            (absolute(&net_out)?, placements)
        }
        None => (setup.net_file.clone(), setup.placements.clone()),
    };
    let detectors_file = out.join("bumpyield.e1.xml");
    let loops = e1_file(&detectors(&placements));
    crate::output::write_file(&detectors_file, loops.as_bytes(), "sumo prepare")?;
    let detectors_file = absolute(&detectors_file)?;
    let mut sumo_args_of = BTreeMap::new();
    for (day_type, routes) in &setup.raw.routes {
        let routes = absolute(&setup.dir.join(routes))
            .with_context(|| format!("key `sumo.routes.{day_type}`"))?;
        let mut args: Vec<String> =
            sumo_args(&net, &routes.to_string_lossy(), setup.seed, setup.end_s)
                .iter()
                .map(|a| a.to_string_lossy().into_owned())
                .collect();
        args.extend(["-a".into(), detectors_file.to_string_lossy().into_owned()]);
        sumo_args_of.insert(day_type.clone(), args);
    }
    Ok(PreparedSumo {
        net,
        detectors: detectors_file,
        sumo_args: sumo_args_of,
    })
}

fn check_join(raw: &RawSumo, replications: u32) -> Result<Option<Join>> {
    let Some(join) = &raw.join else {
        return Ok(None);
    };
    let addr = join.address.parse().map_err(|_| {
        anyhow!(
            "key `sumo.join.address`: expected host:port such as \"127.0.0.1:8813\", got `{}`",
            join.address
        )
    })?;
    if !raw.routes.contains_key(&join.day_type) {
        bail!(
            "key `sumo.join.day_type`: `{}` has no route file in [sumo.routes] (its vTypes come from there)",
            join.day_type
        );
    }
    if replications != 1 {
        bail!("key `sumo.join`: a joined SUMO is one run of its day type: set calendar.replications = 1 (it is {replications})");
    }
    Ok(Some(Join {
        addr,
        order: join.order,
        day_type: join.day_type.clone(),
    }))
}

/// One SUMO run's crossings, from the source the scenario chose (or the joined SUMO).
fn run_one(
    setup: &SumoSetup,
    net: &Path,
    dets: &[Detector],
    day_type: &str,
    rep: u32,
) -> Result<(Vec<Crossing>, SumoRunRecord)> {
    let work = tempfile::tempdir().context("temporary folder for SUMO")?;
    crate::cancel::register_temporary(work.path());
    let routes = setup.dir.join(&setup.raw.routes[day_type]);
    let args = sumo_args(
        net,
        &routes.to_string_lossy(),
        setup.seed + u64::from(rep),
        setup.end_s,
    );
    let record = SumoRunRecord {
        day_type: day_type.to_string(),
        replication: rep,
        source: format!("{:?}", setup.source),
        args: args
            .iter()
            .map(|a| a.to_string_lossy().into_owned())
            .collect(),
    };
    // SUMO runs in the run's own temporary folder (every path it is given is absolute), so
    // an output a route file asks for with a relative path lands there, not beside the
    // scenario.
    let job = SumoJob {
        dir: work.path().to_path_buf(),
        args,
    };
    let joined = setup.join.as_ref().filter(|j| j.day_type == day_type);
    let end_s = setup.end_s;
    let crossings = match (joined, setup.source) {
        (Some(j), _) => TraciClient {
            addr: j.addr,
            order: j.order,
            detectors: dets.to_vec(),
            end_s,
        }
        .crossings(),
        (None, Source::SumoOutput) => InstantOutputSource {
            job,
            detectors: dets.to_vec(),
            vtypes: setup.vtypes.clone(),
            work: work.path().into(),
        }
        .crossings(),
        (None, Source::SumoOutputSocket) => LiveOutputSource {
            job,
            detectors: dets.to_vec(),
            vtypes: setup.vtypes.clone(),
            work: work.path().into(),
        }
        .crossings(),
        (None, Source::Libsumo) => libsumo_source(job, dets, work.path(), end_s),
        (None, Source::Traci) => TraciSource {
            job,
            detectors: dets.to_vec(),
            work: work.path().into(),
            end_s,
        }
        .crossings(),
    };
    crate::cancel::unregister_temporary(work.path());
    let crossings = crossings.with_context(|| match joined {
        Some(j) => format!(
            "key `sumo.join`: the SUMO at {} for {day_type} (it must run with --remote-port, --num-clients and the detectors of `bumpyield sumo prepare`)",
            j.addr
        ),
        None => format!(
            "SUMO on {day_type} (replication {rep}, routes {})",
            setup.raw.routes[day_type]
        ),
    })?;
    Ok((crossings, record))
}

/// Runs SUMO for every day type of `[sumo.routes]` and replication, in parallel, and gives
/// each site lane its crossings per day type in `plan`. A run that fails leaves its days
/// without vehicles and says why in `plan.failures`.
pub fn run_sumo(
    scenario: &Scenario,
    setup: &SumoSetup,
    cancel: &Cancel,
    plan: &mut TrafficPlan,
) -> Result<()> {
    // Without SUMO nothing can run: said once, before any run (exit 2), not once per day.
    let spawns = setup.raw.routes.keys().any(|d| {
        setup.join.as_ref().is_none_or(|j| &j.day_type != d) && setup.source != Source::Libsumo
    });
    if spawns || setup.bump.is_some() {
        sumo_bridge::sumo::sumo_binary()?;
    }
    let folder = tempfile::tempdir().context("temporary folder for the prepared network")?;
    let (net, placements) = setup.network(folder.path())?;
    let dets = detectors(&placements);
    let jobs: Vec<(String, u32)> = setup
        .raw
        .routes
        .keys()
        .flat_map(|d| (0..setup.replications).map(move |r| (d.clone(), r)))
        .collect();
    let results: Vec<Result<(Vec<Crossing>, SumoRunRecord)>> = jobs
        .par_iter()
        .map(|(day_type, rep)| {
            if cancel.is_cancelled() {
                bail!("interrupted before SUMO on {day_type} (replication {rep})");
            }
            run_one(setup, &net, &dets, day_type, *rep)
        })
        .collect();
    let lane_index = |site: &str, lane: &str| {
        let s = scenario.sites.iter().position(|x| x.id == site)?;
        let l = scenario.sites[s].lanes.iter().position(|x| x.id == lane)?;
        Some((s, l))
    };
    let mut days: BTreeMap<(usize, usize, String), Vec<Vec<RecordedCrossing>>> = BTreeMap::new();
    for ((day_type, rep), result) in jobs.iter().zip(results) {
        let crossings = match result {
            Ok((crossings, record)) => {
                plan.sumo_runs.push(record);
                crossings
            }
            Err(e) => {
                plan.failures.push(format!("{e:#}"));
                Vec::new()
            }
        };
        for d in &dets {
            if let Some((s, l)) = lane_index(&d.site, &d.lane) {
                let day = days.entry((s, l, day_type.clone())).or_default();
                day.resize(*rep as usize + 1, Vec::new());
            }
        }
        for c in crossings {
            let recorded = to_recorded(&c, setup)?;
            if let Some((s, l)) = lane_index(&c.site, &c.lane) {
                if let Some(day) = days.get_mut(&(s, l, day_type.clone())) {
                    day[*rep as usize].push(recorded);
                }
            }
        }
    }
    for (key, per_rep) in days {
        plan.lanes
            .insert(key, LaneTraffic::Recorded(Arc::new(per_rep)));
    }
    Ok(())
}

#[cfg(feature = "libsumo")]
fn libsumo_source(
    job: SumoJob,
    dets: &[Detector],
    work: &Path,
    end_s: f64,
) -> sumo_bridge::Result<Vec<Crossing>> {
    sumo_bridge::libsumo::LibsumoSource {
        job,
        detectors: dets.to_vec(),
        work: work.into(),
        end_s,
    }
    .crossings()
}

#[cfg(not(feature = "libsumo"))]
fn libsumo_source(
    _: SumoJob,
    _: &[Detector],
    _: &Path,
    _: f64,
) -> sumo_bridge::Result<Vec<Crossing>> {
    Err(sumo_bridge::BridgeError::SumoMissing {
        looked:
            "this bumpyield was built without libsumo: cargo build --release --features libsumo"
                .into(),
    })
}

fn sumo_args(net: &Path, routes: &str, seed: u64, end_s: f64) -> Vec<OsString> {
    let mut args = vec![OsString::from("-n"), net.as_os_str().to_owned()];
    args.extend(
        [
            "-r",
            routes,
            "--seed",
            &seed.to_string(),
            "--begin",
            "0",
            "--end",
            &end_s.to_string(),
        ]
        .map(OsString::from),
    );
    args
}

/// A SUMO crossing as a recorded one, its vehicle resolved by the scenario's one rule
/// ([`VehicleMap`]).
fn to_recorded(c: &Crossing, setup: &SumoSetup) -> Result<RecordedCrossing> {
    let shape = setup
        .vtypes
        .get(&c.vtype)
        .and_then(|v| v.gui_shape.as_deref());
    let resolved = setup.map.resolve(&Described {
        vtype: Some(&c.vtype),
        gui_shape: shape,
        vclass: &c.vclass,
    })?;
    Ok(RecordedCrossing {
        time_s: c.time_s,
        vehicle_id: c.vehicle_id.clone(),
        vehicle: resolved.vehicle,
        label: resolved.label,
        speed_mps: c.speed_mps,
        mass_kg: setup.scale_mass.then_some(c.mass_kg),
    })
}
