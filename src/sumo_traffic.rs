//! Traffic from SUMO (the `[sumo]` table of a scenario): sites placed on the network, one SUMO
//! run per day type and replication (seed = scenario seed + replication), and their crossings
//! as each lane's recorded traffic.

use crate::traffic::{LaneTraffic, RecordedCrossing};
use anyhow::{anyhow, bail, Context, Result};
use bumpyield_core::{vclass_model, VClassModel, Vehicle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::ffi::OsString;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use sumo_bridge::detectors::{detectors, e1_file, Detector};
use sumo_bridge::net::{read_network, SitePlacement};
use sumo_bridge::prepare::{prepare_network, Bump};
use sumo_bridge::sumo::{InstantOutputSource, LiveOutputSource, SumoJob};
use sumo_bridge::traci::{TraciClient, TraciSource};
use sumo_bridge::vtypes::read_vtypes;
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

impl RawSumo {
    /// The day types that have a route file.
    pub fn routes_day_types(&self) -> impl Iterator<Item = &str> {
        self.routes.keys().map(String::as_str)
    }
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

/// The sites placed on the network (on their bump edges when `[sumo] bumps` is given).
pub struct SumoSites {
    pub placements: Vec<SitePlacement>,
    /// The network SUMO runs on (absolute).
    net_file: std::path::PathBuf,
    /// The temporary folder of the network with the bumps written in, if they were.
    bumps_folder: Option<tempfile::TempDir>,
}

pub fn place_sites(
    raw: &RawSumo,
    sites: &[(String, Option<RawPlacement>)],
    dir: &Path,
) -> Result<SumoSites> {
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
    let Some(bumps) = &raw.bumps else {
        return Ok(SumoSites {
            placements,
            net_file,
            bumps_folder: None,
        });
    };
    let bump = Bump {
        length_m: bumps.length_m,
        speed_mps: crate::scenario::speed_value("sumo.bumps.speed", &bumps.speed)?,
    };
    if !(bump.length_m > 0.0 && bump.speed_mps > 0.0) {
        bail!("key `sumo.bumps`: expected a length and a speed above 0");
    }
    let folder = tempfile::tempdir().context("temporary folder for the prepared network")?;
    let prepared = folder.path().join("bumps.net.xml");
    let placements =
        prepare_network(&net_file, &placements, bump, &prepared).context("key `sumo.bumps`")?;
    Ok(SumoSites {
        placements,
        net_file: prepared,
        bumps_folder: Some(folder),
    })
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
pub fn prepare_files(
    raw: &RawSumo,
    sites: &[(String, Option<RawPlacement>)],
    dir: &Path,
    out: &Path,
    seed: u64,
) -> Result<PreparedSumo> {
    let placed = place_sites(raw, sites, dir)?;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let absolute =
        |p: &Path| std::fs::canonicalize(p).with_context(|| format!("cannot find {}", p.display()));
    let net = if placed.bumps_folder.is_some() {
        let copy = out.join("bumps.net.xml");
        let bytes = std::fs::read(&placed.net_file).context("the prepared network")?;
        crate::output::write_atomic(&copy, &bytes)?;
        absolute(&copy)?
    } else {
        placed.net_file.clone()
    };
    let detectors_file = out.join("bumpyield.e1.xml");
    let loops = e1_file(&detectors(&placed.placements));
    crate::output::write_atomic(&detectors_file, loops.as_bytes())?;
    let detectors_file = absolute(&detectors_file)?;
    let end_s = raw.end_s.unwrap_or(DEFAULT_END_S);
    let mut sumo_args_of = BTreeMap::new();
    for (day_type, routes) in &raw.routes {
        let routes =
            absolute(&dir.join(routes)).with_context(|| format!("key `sumo.routes.{day_type}`"))?;
        let mut args: Vec<String> = sumo_args(&net, &routes.to_string_lossy(), seed, end_s)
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

/// Everything a SUMO traffic run needs from the scenario.
pub struct SumoRuns<'a> {
    pub raw: &'a RawSumo,
    pub dir: &'a Path,
    pub sites: &'a SumoSites,
    pub vehicles: &'a BTreeMap<String, Vehicle>,
    pub replications: u32,
    pub seed: u64,
}

/// Runs SUMO for every day type of `[sumo.routes]` and replication; returns each lane's traffic
/// per day type, keyed by (site, lane).
/// What the SUMO runs gave: each lane's traffic per day type, and the runs that failed (their
/// days have no vehicles; the message says why, with SUMO's last words).
pub struct SumoTraffic {
    pub lanes: BTreeMap<(String, String, String), LaneTraffic>,
    pub failures: Vec<String>,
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

pub fn run_sumo(
    runs: &SumoRuns<'_>,
    defaults: &mut dyn FnMut(&str, String),
) -> Result<SumoTraffic> {
    let raw = runs.raw;
    let join = check_join(raw, runs.replications)?;
    let source = raw.source.unwrap_or_else(|| {
        defaults("sumo.source", "\"sumo-output\"".into());
        Source::SumoOutput
    });
    let end_s = raw.end_s.unwrap_or_else(|| {
        defaults("sumo.end_s", format!("{DEFAULT_END_S}"));
        DEFAULT_END_S
    });
    let scale_mass = raw.scale_mass.unwrap_or_else(|| {
        defaults("sumo.scale_mass", "false".into());
        false
    });
    let route_files: Vec<std::path::PathBuf> =
        raw.routes.values().map(|f| runs.dir.join(f)).collect();
    let route_refs: Vec<&Path> = route_files.iter().map(|p| p.as_path()).collect();
    let vtypes = read_vtypes(&route_refs).context("key `sumo.routes`")?;
    for (table, map) in [("vtypes", &raw.vtypes), ("gui_shapes", &raw.gui_shapes)] {
        for (key, vehicle) in map {
            if !runs.vehicles.contains_key(vehicle) {
                bail!("key `sumo.{table}.\"{key}\"`: `{vehicle}` is not a vehicle of the scenario");
            }
        }
    }
    let dets = detectors(&runs.sites.placements);
    let jobs: Vec<(String, u32)> = raw
        .routes
        .keys()
        .flat_map(|d| (0..runs.replications).map(move |r| (d.clone(), r)))
        .collect();
    let results: Vec<Result<Vec<Crossing>>> = jobs
        .par_iter()
        .map(|(day_type, rep)| {
            let work = tempfile::tempdir().context("temporary folder for SUMO")?;
            let job = SumoJob {
                dir: runs.dir.to_path_buf(),
                args: sumo_args(
                    &runs.sites.net_file,
                    &raw.routes[day_type],
                    runs.seed + u64::from(*rep),
                    end_s,
                ),
            };
            let joined = join.as_ref().filter(|j| &j.day_type == day_type);
            let crossings = match (joined, source) {
                (Some(j), _) => TraciClient {
                    addr: j.addr,
                    order: j.order,
                    detectors: dets.clone(),
                    end_s,
                }
                .crossings(),
                (None, Source::SumoOutput) => InstantOutputSource {
                    job,
                    detectors: dets.clone(),
                    vtypes: vtypes.clone(),
                    work: work.path().into(),
                }
                .crossings(),
                (None, Source::SumoOutputSocket) => LiveOutputSource {
                    job,
                    detectors: dets.clone(),
                    vtypes: vtypes.clone(),
                    work: work.path().into(),
                }
                .crossings(),
                (None, Source::Libsumo) => libsumo_source(job, &dets, work.path(), end_s),
                (None, Source::Traci) => TraciSource {
                    job,
                    detectors: dets.clone(),
                    work: work.path().into(),
                    end_s,
                }
                .crossings(),
            };
            crossings.with_context(|| match joined {
                Some(j) => format!(
                    "key `sumo.join`: the SUMO at {} for {day_type} (it must run with --remote-port, --num-clients and the detectors of `bumpyield sumo prepare`)",
                    j.addr
                ),
                None => format!(
                    "SUMO on {day_type} (replication {rep}, routes {})",
                    raw.routes[day_type]
                ),
            })
        })
        .collect();
    let mut out: BTreeMap<(String, String, String), LaneTraffic> = BTreeMap::new();
    let mut days: BTreeMap<(String, String, String), Vec<Vec<RecordedCrossing>>> = BTreeMap::new();
    let mut failures = Vec::new();
    for ((day_type, rep), result) in jobs.iter().zip(results) {
        let crossings = result.unwrap_or_else(|e| {
            failures.push(format!("{e:#}"));
            Vec::new()
        });
        for d in &dets {
            let day = days
                .entry((d.site.clone(), d.lane.clone(), day_type.clone()))
                .or_default();
            day.resize(*rep as usize + 1, Vec::new());
        }
        for c in crossings {
            let shape = vtypes.get(&c.vtype).and_then(|v| v.gui_shape.as_deref());
            let recorded = to_recorded(&c, shape, raw, scale_mass)?;
            if let Some(day) = days.get_mut(&(c.site.clone(), c.lane.clone(), day_type.clone())) {
                day[*rep as usize].push(recorded);
            }
        }
    }
    for (key, per_rep) in days {
        out.insert(key, LaneTraffic::Recorded(per_rep));
    }
    Ok(SumoTraffic {
        lanes: out,
        failures,
    })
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

/// A SUMO crossing as a recorded one: the vehicle by vType id (`[sumo.vtypes]`), else by the
/// vType's guiShape (`[sumo.gui_shapes]`), else by vClass (MODEL.md §3.1).
fn to_recorded(
    c: &Crossing,
    shape: Option<&str>,
    raw: &RawSumo,
    scale_mass: bool,
) -> Result<RecordedCrossing> {
    let chosen = raw
        .vtypes
        .get(&c.vtype)
        .or_else(|| shape.and_then(|s| raw.gui_shapes.get(s)));
    let (vehicle, label) = match chosen {
        Some(v) => (Some(v.clone()), v.clone()),
        None => match vclass_model(&c.vclass) {
            Some(VClassModel::Library(name)) => (Some(name.to_string()), name.to_string()),
            Some(VClassModel::NotSimulated) => (None, c.vclass.clone()),
            None => bail!(
                "SUMO vType `{}` has vClass `{}`, which has no vehicle model: map it in [sumo.vtypes]",
                c.vtype,
                c.vclass
            ),
        },
    };
    Ok(RecordedCrossing {
        time_s: c.time_s,
        vehicle_id: c.vehicle_id.clone(),
        vehicle,
        label,
        speed_mps: c.speed_mps,
        mass_kg: scale_mass.then_some(c.mass_kg),
    })
}
