//! A SUMO day with the harvester attached against SUMO alone, on the street-grid weekday
//! (3 011 trips, bumps written in at four sites). Pin both to one core, as docs/sumo-notes.md says:
//!
//!     SUMO_HOME=... taskset -c 0 cargo bench --bench sumo_overhead
//!
//! "sumo alone" runs SUMO on the same network and trips with no detector; "traci + harvester"
//! co-simulates over TraCI and simulates every crossing; "sumo-output + harvester" reads SUMO's
//! instant-loop output instead; "libsumo + harvester" (with `--features libsumo`) runs SUMO in
//! process. The ratios to "sumo alone" are the overheads; "harvester alone" is the share of
//! them that simulating the day's crossings takes, and "… stepping only" (no detector, no
//! harvester: the client only steps SUMO to the end of the day) is the floor of each coupling.

use bumpyield_core::{
    vclass_model, CrossingOptions, HarvesterDesign, SiteState, Tyre, VClassModel, Vehicle,
};
use criterion::{criterion_group, criterion_main, Criterion};
use std::collections::BTreeMap;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use sumo_bridge::detectors::{detectors, Detector};
use sumo_bridge::net::read_network;
use sumo_bridge::prepare::{prepare_network, Bump};
use sumo_bridge::sumo::{InstantOutputSource, SumoJob, SumoProcess};
use sumo_bridge::traci::TraciSource;
use sumo_bridge::vtypes::read_vtypes;
use sumo_bridge::{Cancel, Crossing, CrossingSource};

struct Setup {
    _folder: tempfile::TempDir,
    work: PathBuf,
    job: SumoJob,
    detectors: Vec<Detector>,
    routes: PathBuf,
}

fn setup() -> Option<Setup> {
    if sumo_bridge::sumo::sumo_binary().is_err() {
        eprintln!(
            "!!! sumo_overhead needs SUMO: pip install eclipse-sumo==1.28.0 and set SUMO_HOME"
        );
        return None;
    }
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/street-grid");
    let net = read_network(&dir.join("grid.net.xml")).expect("network");
    let sites: Vec<_> = ["B1C1", "C2B2", "A1A2", "B0C0"]
        .iter()
        .map(|e| net.place(e, Some(e), &[], 75.0).expect("site"))
        .collect();
    let folder = tempfile::tempdir().expect("temp dir");
    let prepared = folder.path().join("bumps.net.xml");
    let placed = prepare_network(
        &dir.join("grid.net.xml"),
        &sites,
        Bump {
            length_m: 4.0,
            speed_mps: 3.58,
        },
        &prepared,
    )
    .expect("bumps");
    let routes = dir.join("weekday.rou.xml");
    let options = ["--seed", "1", "--begin", "0", "--end", "86400"]
        .iter()
        .map(OsString::from)
        .collect();
    let work = folder.path().join("work");
    std::fs::create_dir_all(&work).expect("work dir");
    Some(Setup {
        work,
        job: SumoJob {
            dir,
            net: prepared,
            routes: vec![routes.clone()],
            additional: Vec::new(),
            options,
            hung_after: sumo_bridge::watchdog::HUNG_AFTER,
        },
        detectors: detectors(&placed),
        routes,
        _folder: folder,
    })
}

/// Simulates every crossing, lane by lane in time order, with the harvester carried.
fn harvest(crossings: &[Crossing]) -> f64 {
    let design = HarvesterDesign::thesis();
    let options = CrossingOptions {
        rtol: 1e-6,
        ..CrossingOptions::default()
    };
    let mut lanes: BTreeMap<(&str, &str), SiteState> = BTreeMap::new();
    let mut vehicles: BTreeMap<&str, Vehicle> = BTreeMap::new();
    let mut energy = 0.0;
    for c in crossings {
        let Some(VClassModel::Library(name)) = vclass_model(&c.vclass) else {
            continue;
        };
        let vehicle = vehicles
            .entry(name)
            .or_insert_with(|| Vehicle::named(name).expect("library vehicle"));
        let site = lanes
            .entry((c.site.as_str(), c.lane.as_str()))
            .or_insert_with(|| SiteState::new(design.clone()));
        let t = c.time_s.max(site.clear_s());
        energy += site
            .cross(t, vehicle, c.speed_mps, Tyre::Disc, &options)
            .map(|r| r.energy_load_j)
            .unwrap_or(0.0);
    }
    energy
}

fn overhead(c: &mut Criterion) {
    let Some(s) = setup() else { return };
    let vtypes = read_vtypes(&[&s.routes]).expect("vtypes");
    let day = InstantOutputSource {
        job: s.job.clone(),
        detectors: s.detectors.clone(),
        vtypes: vtypes.clone(),
        work: s.work.clone(),
        cancel: Cancel::default(),
    }
    .crossings()
    .expect("the day's crossings");
    let mut group = c.benchmark_group("street-grid weekday");
    group.sample_size(10);
    group.bench_function("sumo alone", |b| {
        b.iter(|| {
            SumoProcess::start(&s.job, &s.work, &[], &[], &Cancel::default())
                .expect("sumo")
                .wait()
                .expect("sumo ran")
        })
    });
    group.bench_function("traci, stepping only", |b| {
        b.iter(|| {
            TraciSource {
                job: s.job.clone(),
                detectors: Vec::new(),
                work: s.work.clone(),
                end_s: 86_400.0,
                timeouts: Default::default(),
                cancel: Cancel::default(),
            }
            .crossings()
            .expect("traci")
        })
    });
    group.bench_function("traci + harvester", |b| {
        b.iter(|| {
            let mut source = TraciSource {
                job: s.job.clone(),
                detectors: s.detectors.clone(),
                work: s.work.clone(),
                end_s: 86_400.0,
                timeouts: Default::default(),
                cancel: Cancel::default(),
            };
            harvest(&source.crossings().expect("traci"))
        })
    });
    group.bench_function("sumo-output + harvester", |b| {
        b.iter(|| {
            let mut source = InstantOutputSource {
                job: s.job.clone(),
                detectors: s.detectors.clone(),
                vtypes: vtypes.clone(),
                work: s.work.clone(),
                cancel: Cancel::default(),
            };
            harvest(&source.crossings().expect("sumo-output"))
        })
    });
    #[cfg(feature = "libsumo")]
    group.bench_function("libsumo, stepping only", |b| {
        b.iter(|| {
            sumo_bridge::libsumo::LibsumoSource {
                job: s.job.clone(),
                detectors: Vec::new(),
                work: s.work.clone(),
                end_s: 86_400.0,
                cancel: Cancel::default(),
            }
            .crossings()
            .expect("libsumo")
        })
    });
    #[cfg(feature = "libsumo")]
    group.bench_function("libsumo + harvester", |b| {
        b.iter(|| {
            let mut source = sumo_bridge::libsumo::LibsumoSource {
                job: s.job.clone(),
                detectors: s.detectors.clone(),
                work: s.work.clone(),
                end_s: 86_400.0,
                cancel: Cancel::default(),
            };
            harvest(&source.crossings().expect("libsumo"))
        })
    });
    group.bench_function("harvester alone (the day's crossings)", |b| {
        b.iter(|| harvest(&day))
    });
    group.finish();
}

criterion_group!(benches, overhead);
criterion_main!(benches);
