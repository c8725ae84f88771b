//! Traffic from SUMO: with the `[sumo]` table checked at load ([`SumoSetup`]), [`run_sumo`]
//! writes the bumps in (netconvert), runs SUMO once per day type and replication (seed =
//! scenario seed + replication) and gives each site lane its crossings as recorded traffic.

use crate::cancel::Cancel;
use crate::scenario::sumo::{shown_path, Source, SumoSetup};
use crate::scenario::Scenario;
use crate::traffic::spool::SpooledDay;
use crate::traffic::vehicle_map::Described;
use crate::traffic::{LaneTraffic, RecordedCrossing, TrafficPlan};
use anyhow::{bail, Context, Result};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use sumo_bridge::detectors::{detectors, e1_file_writing, Detector};
use sumo_bridge::libsumo::LibsumoSource;
use sumo_bridge::sumo::{output_file, InstantOutputSource, LiveOutputSource, SumoJob, SumoProcess};
use sumo_bridge::traci::{Timeouts, TraciClient, TraciSource};
use sumo_bridge::tripinfo::{read_tripinfo, Trip};
use sumo_bridge::{Crossing, CrossingSource};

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
    /// Per day type, a SUMO configuration with those arguments (`sumo-gui -c FILE`).
    pub configs: BTreeMap<String, PathBuf>,
}

/// A SUMO configuration holding `args` (as SUMO's command line takes them): `-n`, `-r`, `-a`
/// as the input files, `--name=value`, `--name value` and `--flag` as options.
fn config_text(args: &[String]) -> String {
    let mut options: Vec<(String, String)> = Vec::new();
    let mut i = 0;
    while i < args.len() {
        let a = &args[i];
        let short = match a.as_str() {
            "-n" => Some("net-file"),
            "-r" => Some("route-files"),
            "-a" => Some("additional-files"),
            _ => None,
        };
        let next_is_value = args.get(i + 1).is_some_and(|n| !n.starts_with('-'));
        if let (Some(name), true) = (short, next_is_value) {
            options.push((name.into(), args[i + 1].clone()));
            i += 2;
        } else if let Some((name, value)) = a.strip_prefix("--").and_then(|o| o.split_once('=')) {
            options.push((name.into(), value.into()));
            i += 1;
        } else if let (Some(name), true) = (a.strip_prefix("--"), next_is_value) {
            options.push((name.into(), args[i + 1].clone()));
            i += 2;
        } else {
            options.push((a.trim_start_matches('-').into(), "true".into()));
            i += 1;
        }
    }
    let mut xml = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<!-- bumpyield sumo prepare: what `bumpyield run` runs for this day type -->\n<configuration>\n    <options>\n");
    for (name, value) in options {
        xml.push_str(&format!(
            "        <{name} value=\"{}\"/>\n",
            quick_xml::escape::escape(&value)
        ));
    }
    xml.push_str("    </options>\n</configuration>\n");
    xml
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
        None => (setup.demand.net.clone(), setup.placements.clone()),
    };
    let detectors_file = out.join("bumpyield.e1.xml");
    let loops = e1_file_writing(&detectors(&placements), "bumpyield-e1-output.xml")?;
    crate::output::write_file(&detectors_file, loops.as_bytes(), "sumo prepare")?;
    let detectors_file = absolute(&detectors_file)?;
    let out = absolute(out)?;
    let mut sumo_args_of = BTreeMap::new();
    let mut configs = BTreeMap::new();
    for day_type in setup.day_types() {
        // SUMO's outputs (a route file's, the detectors') go into the prepared folder.
        let mut args: Vec<String> = sumo_job(setup, &net, day_type, setup.seed)
            .command_line(&out, &[])
            .with_context(|| format!("key `{}`", setup.day_type_key(day_type)))?
            .iter()
            .map(|a| a.to_string_lossy().into_owned())
            .collect();
        // Run in the prepared folder, SUMO writes its outputs there: the prefix `run` uses
        // would send the loops' own output (named relative to their file) astray.
        if let Some(i) = args.iter().position(|a| a == "--output-prefix") {
            args.drain(i..i + 2);
        }
        // The run's loops after the user's additional files, in the one `-a` SUMO accepts.
        let own = detectors_file.to_string_lossy().into_owned();
        match args.iter().position(|a| a == "-a") {
            Some(i) => args[i + 1] = format!("{},{own}", args[i + 1]),
            None => args.extend(["-a".into(), own]),
        }
        let config = out.join(format!("{day_type}.sumocfg"));
        crate::output::write_file(&config, config_text(&args).as_bytes(), "sumo prepare")?;
        configs.insert(day_type.to_string(), config);
        sumo_args_of.insert(day_type.to_string(), args);
    }
    Ok(PreparedSumo {
        net,
        detectors: detectors_file,
        sumo_args: sumo_args_of,
        configs,
    })
}

/// What one SUMO run was, for the record: the same for the same scenario and seed (no
/// temporary folder in it).
#[derive(Debug, Clone, Serialize)]
pub struct SumoRunRecord {
    pub day_type: String,
    pub replication: u32,
    pub source: String,
    /// The network, relative to the scenario's folder where it is inside it.
    pub net: String,
    /// Whether the bumps were written into the network first (netconvert).
    pub bumps: bool,
    pub routes: Vec<String>,
    pub additional: Vec<String>,
    /// SUMO's options besides the files: the configuration's and `[sumo] options`, the seed,
    /// begin and end.
    pub options: Vec<String>,
}

/// SUMO's job for one day type: the network it runs, the day type's routes, the additional
/// files, the options with the seed, begin and end.
fn sumo_job(setup: &SumoSetup, net: &Path, day_type: &str, seed: u64) -> SumoJob {
    let demand = &setup.demand;
    let mut options: Vec<OsString> = demand.options.iter().map(OsString::from).collect();
    options.push(format!("--seed={seed}").into());
    // Without a configuration, a day from midnight (as before configurations were read).
    match (demand.begin_s, setup.raw.config.is_none()) {
        (Some(b), _) => options.push(format!("--begin={b}").into()),
        (None, true) => options.push("--begin=0".into()),
        (None, false) => {}
    }
    if let Some(e) = demand.end_s {
        options.push(format!("--end={e}").into());
    }
    SumoJob {
        dir: setup.dir.clone(),
        net: net.to_path_buf(),
        routes: demand.routes[day_type].clone(),
        additional: demand.additional.clone(),
        options,
        hung_after: setup.hung_after,
    }
}

/// TraCI's waits: an answer within `sumo.hung_after_s`.
fn timeouts(setup: &SumoSetup) -> Timeouts {
    Timeouts {
        answer: setup.hung_after,
        ..Timeouts::default()
    }
}

/// A warning when SUMO's version line (`Eclipse SUMO sumo 1.28.0`) is not of the release
/// bumpyield is tested with: its traffic and its output files may differ.
pub fn version_warning(version: Option<&str>) -> Option<String> {
    let tested = sumo_bridge::sumo::TESTED_VERSION;
    let version = version?;
    let found = version.split_whitespace().last().unwrap_or(version);
    (found != tested).then(|| {
        format!("SUMO_HOME's SUMO is {found} (`{version}`); bumpyield is tested with SUMO {tested} (pip install eclipse-sumo=={tested}): its traffic may differ")
    })
}

/// SUMO's version line ("Eclipse SUMO sumo Version 1.28.0"), for the record.
fn sumo_version(sumo: &Path) -> Option<String> {
    let out = std::process::Command::new(sumo)
        .arg("--version")
        .output()
        .ok()?;
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .next()
        .map(|l| l.trim().to_string())
}

/// The trips of a SUMO run with the bumps and of its baseline run, by vehicle id.
type TripPair = (BTreeMap<String, Trip>, BTreeMap<String, Trip>);

/// What one SUMO run gives: its crossings, its record, and its trips against the baseline.
type RunOutcome = (Vec<Crossing>, SumoRunRecord, Option<TripPair>);

/// Makes the job write SUMO's trips with each vehicle's fuel and CO2 (in place of the
/// scenario's own tripinfo output and emissions device, if any), into the run's outputs
/// under a name no output of the user's has; returns that name.
fn write_trips(job: &mut SumoJob) -> Result<String> {
    let name = job.own_output("bumpyield-tripinfo.xml")?;
    let own = [
        ("tripinfo-output", name.as_str()),
        ("device.emissions.probability", "1"),
    ];
    // SUMO refuses an option given twice.
    job.options.retain(|o| {
        let o = o.to_string_lossy();
        !own.iter().any(|(n, _)| {
            o.strip_prefix("--")
                .and_then(|o| o.strip_prefix(n))
                .is_some_and(|v| v.starts_with('='))
        })
    });
    job.options.extend(
        own.iter()
            .map(|(n, v)| OsString::from(format!("--{n}={v}"))),
    );
    Ok(name)
}

/// The trips SUMO wrote into `work` under `name`.
fn read_trips(work: &Path, name: &str) -> Result<BTreeMap<String, Trip>> {
    let file = output_file(work, name);
    let reader = std::io::BufReader::new(
        std::fs::File::open(&file).with_context(|| format!("SUMO wrote no {name}"))?,
    );
    Ok(read_tripinfo(reader, &file)?)
}

/// The baseline run of a day type and replication: the same demand and seed on `net` (the
/// network without bumps, or with their edges at the baseline's speed limit); its trips.
fn run_baseline(
    setup: &SumoSetup,
    net: &Path,
    day_type: &str,
    rep: u32,
    cancel: &Cancel,
) -> Result<BTreeMap<String, Trip>> {
    let work = tempfile::tempdir().context("temporary folder for SUMO")?;
    crate::cancel::register_temporary(work.path());
    let mut job = sumo_job(setup, net, day_type, setup.seed + u64::from(rep));
    let trips = write_trips(&mut job).and_then(|name| {
        SumoProcess::start(&job, work.path(), &[], &[], cancel)?.wait()?;
        read_trips(work.path(), &name)
    });
    crate::cancel::unregister_temporary(work.path());
    trips.with_context(|| format!("the baseline SUMO run on {day_type} (replication {rep})"))
}

/// One SUMO run's crossings, from the source the scenario chose (or the joined SUMO); with a
/// baseline, its trips and those of its baseline run on `baseline_net`.
fn run_one(
    setup: &SumoSetup,
    net: &Path,
    baseline_net: Option<&Path>,
    dets: &[Detector],
    day_type: &str,
    rep: u32,
    cancel: &Cancel,
) -> Result<RunOutcome> {
    // SUMO runs in the run's own temporary folder with its outputs in a folder of it, so no
    // output lands beside the scenario (sumo-bridge's `SumoJob::command_line`).
    let mut job = sumo_job(setup, net, day_type, setup.seed + u64::from(rep));
    let trips_file = match baseline_net {
        Some(_) => Some(write_trips(&mut job)?),
        None => None,
    };
    let work = tempfile::tempdir().context("temporary folder for SUMO")?;
    crate::cancel::register_temporary(work.path());
    let record = SumoRunRecord {
        day_type: day_type.to_string(),
        replication: rep,
        source: format!("{:?}", setup.source),
        net: shown_path(&setup.dir, &setup.demand.net),
        bumps: setup.bump.is_some(),
        routes: job
            .routes
            .iter()
            .map(|r| shown_path(&setup.dir, r))
            .collect(),
        additional: job
            .additional
            .iter()
            .map(|a| shown_path(&setup.dir, a))
            .collect(),
        options: job
            .options
            .iter()
            .map(|a| a.to_string_lossy().into_owned())
            .collect(),
    };
    let joined = setup.join.as_ref().filter(|j| j.day_type == day_type);
    // Stepped sources step until the network is empty when SUMO has no end.
    let end_s = setup.demand.end_s.unwrap_or(f64::INFINITY);
    if let Some(j) = joined {
        crate::note!(
            "bumpyield: joining the SUMO at {} for the {day_type} traffic as TraCI client {}: waiting up to {} s for it to accept and answer (key `sumo.join.wait_s`)",
            j.addr,
            j.order,
            j.wait.as_secs_f64()
        );
    }
    let crossings = match (joined, setup.source) {
        (Some(j), _) => TraciClient {
            addr: j.addr,
            order: j.order,
            detectors: dets.to_vec(),
            end_s,
            timeouts: Timeouts {
                startup: j.wait,
                ..timeouts(setup)
            },
            cancel: cancel.clone(),
        }
        .crossings(),
        (None, Source::SumoOutput) => InstantOutputSource {
            job,
            detectors: dets.to_vec(),
            vtypes: setup.vtypes.clone(),
            work: work.path().into(),
            cancel: cancel.clone(),
        }
        .crossings(),
        (None, Source::SumoOutputSocket) => LiveOutputSource {
            job,
            detectors: dets.to_vec(),
            vtypes: setup.vtypes.clone(),
            work: work.path().into(),
            cancel: cancel.clone(),
        }
        .crossings(),
        (None, Source::Libsumo) => LibsumoSource {
            job,
            detectors: dets.to_vec(),
            work: work.path().into(),
            end_s,
            cancel: cancel.clone(),
        }
        .crossings(),
        (None, Source::Traci) => TraciSource {
            job,
            detectors: dets.to_vec(),
            work: work.path().into(),
            end_s,
            timeouts: timeouts(setup),
            cancel: cancel.clone(),
        }
        .crossings(),
    };
    let trips = match &trips_file {
        Some(name) if crossings.is_ok() => Some(read_trips(work.path(), name)),
        _ => None,
    };
    crate::cancel::unregister_temporary(work.path());
    let crossings = crossings.with_context(|| match joined {
        Some(j) => format!(
            "key `sumo.join`: the SUMO at {} for {day_type} (it must run with --remote-port, --num-clients and the detectors of `bumpyield sumo prepare`)",
            j.addr
        ),
        None => format!(
            "SUMO on {day_type} (replication {rep}, routes {})",
            record.routes.join(", ")
        ),
    })?;
    let trips = match (trips, baseline_net) {
        (Some(with), Some(baseline)) => Some((
            with.with_context(|| format!("SUMO on {day_type} (replication {rep})"))?,
            run_baseline(setup, baseline, day_type, rep, cancel)?,
        )),
        _ => None,
    };
    Ok((crossings, record, trips))
}

/// Runs SUMO for every day type of `[sumo.routes]` and replication, in parallel, and gives
/// each site lane its crossings per day type in `plan`. A run that fails leaves its days
/// without vehicles and says why in `plan.failed_runs`. Only the runs `wanted` picks run;
/// `progress` hears how many are done as each ends.
pub fn run_sumo(
    scenario: &Scenario,
    setup: &SumoSetup,
    cancel: &Cancel,
    wanted: &(dyn Fn(&str, u32) -> bool + Sync),
    progress: &(dyn Fn(usize) + Sync),
    plan: &mut TrafficPlan,
) -> Result<()> {
    // Without SUMO nothing can run: said once, before any run (exit 2), not once per day.
    let spawns = setup.day_types().any(|d| {
        setup.join.as_ref().is_none_or(|j| j.day_type != d) && setup.source != Source::Libsumo
    });
    if spawns || setup.bump.is_some() {
        let sumo = sumo_bridge::sumo::sumo_binary()?;
        plan.sumo_version = sumo_version(&sumo);
    }
    if setup.source == Source::Libsumo && !sumo_bridge::libsumo::BUILT {
        bail!("key `sumo.source`: \"libsumo\" needs a bumpyield built with it: cargo build --release --features libsumo");
    }
    let folder = tempfile::tempdir().context("temporary folder for the prepared network")?;
    let (net, placements) = setup.network(folder.path())?;
    let baseline_net = setup.baseline_network(folder.path())?;
    let dets = detectors(&placements);
    let jobs: Vec<(String, u32)> = setup
        .day_types()
        .flat_map(|d| (0..setup.replications).map(move |r| (d.to_string(), r)))
        .filter(|(d, r)| wanted(d, *r))
        .collect();
    // SUMO reports the lanes of the network it ran (with bumps: netconvert's bump edges); the
    // scenario's lanes are the network's as placed, in the same order. Indexed once: a scan
    // has a site per lane of the network.
    let mut index = std::collections::HashMap::new();
    let mut lanes: Vec<(usize, usize)> = Vec::new();
    for (s, (site, placed)) in scenario.sites.iter().zip(&placements).enumerate() {
        for (l, lane) in placed.lanes.iter().enumerate() {
            index
                .entry((site.id.as_str(), lane.as_str()))
                .or_insert_with(|| {
                    lanes.push((s, l));
                    lanes.len() - 1
                });
        }
    }
    let spool = super::spool::Spool::new()?;
    let run = RunContext {
        scenario,
        setup,
        net: &net,
        baseline_net: baseline_net.as_deref(),
        dets: &dets,
        index: &index,
        lanes: lanes.len(),
        spool: &spool,
        cancel,
    };
    let done = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<Result<Result<SpooledRun>>> = jobs
        .par_iter()
        .enumerate()
        .map(|(n, (day_type, rep))| {
            let result = run.spooled(n, day_type, *rep);
            progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1);
            result
        })
        .collect();
    let mut days: BTreeMap<(usize, usize, String), Vec<Option<SpooledDay>>> = BTreeMap::new();
    for ((day_type, rep), result) in jobs.iter().zip(results) {
        let lane_days = match result? {
            Ok(run) => {
                plan.sumo_runs.push(run.record);
                plan.baseline_runs.extend(run.baseline);
                run.lane_days.into_iter().map(Some).collect()
            }
            Err(e) => {
                plan.failed_runs.push(super::FailedRun {
                    day_type: day_type.clone(),
                    replication: *rep,
                    error: crate::error_text(&e),
                });
                vec![None; lanes.len()]
            }
        };
        for (&(s, l), day) in lanes.iter().zip(lane_days) {
            let per_rep = days.entry((s, l, day_type.clone())).or_default();
            per_rep.resize(*rep as usize + 1, None);
            per_rep[*rep as usize] = day;
        }
    }
    for (key, per_rep) in days {
        plan.lanes
            .insert(key, LaneTraffic::Spooled(Arc::new(per_rep)));
    }
    Ok(())
}

/// One SUMO run as the plan keeps it: its lane-days on disk, its record and its pairing
/// with its baseline run.
struct SpooledRun {
    /// Per lane of the run ([`RunContext::lanes`]'s order).
    lane_days: Vec<SpooledDay>,
    record: SumoRunRecord,
    baseline: Option<super::baseline::BaselineRun>,
}

/// What every SUMO run of a plan shares.
struct RunContext<'a> {
    scenario: &'a Scenario,
    setup: &'a SumoSetup,
    net: &'a Path,
    baseline_net: Option<&'a Path>,
    dets: &'a [Detector],
    /// Each (site, lane) SUMO reports, to its place among the run's lanes, of which there are
    /// `lanes`.
    index: &'a std::collections::HashMap<(&'a str, &'a str), usize>,
    lanes: usize,
    spool: &'a Arc<super::spool::Spool>,
    cancel: &'a Cancel,
}

impl RunContext<'_> {
    /// SUMO run `n` (on `day_type`, replication `rep`) with its crossings spooled as soon as
    /// it ends. The inner error is the run's own (its days stay empty, the others go on); the
    /// outer one stops the run (a crossing no lane or vehicle of the scenario can take).
    fn spooled(&self, n: usize, day_type: &str, rep: u32) -> Result<Result<SpooledRun>> {
        if self.cancel.is_cancelled() {
            return Ok(Err(anyhow::anyhow!(
                "interrupted before SUMO on {day_type} (replication {rep})"
            )));
        }
        let (crossings, record, trips) = match run_one(
            self.setup,
            self.net,
            self.baseline_net,
            self.dets,
            day_type,
            rep,
            self.cancel,
        ) {
            Ok(outcome) => outcome,
            Err(e) => return Ok(Err(e)),
        };
        let baseline =
            trips.map(|(with, without)| self.paired(day_type, rep, &crossings, &with, &without));
        let mut lanes: Vec<Vec<RecordedCrossing>> = vec![Vec::new(); self.lanes];
        for c in crossings {
            // Every crossing comes from a detector of this run: none is dropped unsaid.
            let lane = self
                .index
                .get(&(c.site.as_str(), c.lane.as_str()))
                .ok_or_else(|| {
                    anyhow::anyhow!(
                        "SUMO reported vehicle {} at site `{}` lane `{}`, where this run has no detector",
                        c.vehicle_id, c.site, c.lane
                    )
                })?;
            lanes[*lane].push(to_recorded(&c, self.setup)?);
        }
        let refs: Vec<&[RecordedCrossing]> = lanes.iter().map(Vec::as_slice).collect();
        let lane_days = super::spool::write_run(self.spool, &format!("run-{n}.csv"), &refs)?;
        Ok(Ok(SpooledRun {
            lane_days,
            record,
            baseline,
        }))
    }

    /// The run's trips against its baseline run's, each vehicle's difference shared among the
    /// sites it crossed.
    fn paired(
        &self,
        day_type: &str,
        rep: u32,
        crossings: &[Crossing],
        with: &BTreeMap<String, Trip>,
        without: &BTreeMap<String, Trip>,
    ) -> super::baseline::BaselineRun {
        let sites = &self.scenario.sites;
        let site_of: BTreeMap<&str, usize> = sites
            .iter()
            .enumerate()
            .map(|(i, s)| (s.id.as_str(), i))
            .collect();
        let crossed: Vec<(usize, &str)> = crossings
            .iter()
            .filter_map(|c| Some((*site_of.get(c.site.as_str())?, c.vehicle_id.as_str())))
            .collect();
        super::baseline::compare(day_type, rep, with, without, &crossed, sites.len())
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sumo_other_than_the_tested_one_is_a_warning_naming_both() {
        assert_eq!(version_warning(Some("Eclipse SUMO sumo 1.28.0")), None);
        assert_eq!(version_warning(None), None);
        assert_eq!(
            version_warning(Some("Eclipse SUMO sumo 1.27.1")).as_deref(),
            Some("SUMO_HOME's SUMO is 1.27.1 (`Eclipse SUMO sumo 1.27.1`); bumpyield is tested with SUMO 1.28.0 (pip install eclipse-sumo==1.28.0): its traffic may differ")
        );
    }
}
