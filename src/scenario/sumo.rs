//! The `[sumo]` table of a scenario, checked at load: the sites placed on the network, the
//! route files' vTypes read, every setting with its default applied. Nothing runs here: SUMO
//! runs in the traffic stage (`traffic::sumo`).

use crate::traffic::vehicle_map::VehicleMap;
use crate::units::speed_value;
use anyhow::{anyhow, bail, Context, Result};
use bumpyield_core::Vehicle;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use sumo_bridge::net::{read_network, SitePlacement};
use sumo_bridge::prepare::{prepare_network, Bump};
use sumo_bridge::vtypes::{read_vtypes, VType};

/// A day: SUMO runs until then unless `[sumo] end_s` says otherwise (s).
const DEFAULT_END_S: f64 = 86_400.0;

/// `[sumo]`.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct RawSumo {
    pub(crate) net: String,
    pub(crate) source: Option<Source>,
    pub(crate) routes: BTreeMap<String, String>,
    #[serde(default)]
    pub(crate) vtypes: BTreeMap<String, String>,
    #[serde(default)]
    pub(crate) gui_shapes: BTreeMap<String, String>,
    pub(crate) scale_mass: Option<bool>,
    pub(crate) end_s: Option<f64>,
    pub(crate) bumps: Option<RawBumps>,
    pub(crate) join: Option<RawJoin>,
}

/// `[sumo] join = { address, order, day_type }`: that day type's traffic comes from a SUMO
/// someone else runs (with `--remote-port` and `--num-clients`, and the detectors that
/// `bumpyield sumo prepare` writes), joined over TraCI as client number `order`.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawJoin {
    address: String,
    order: i32,
    day_type: String,
}

/// A checked `[sumo] join`.
#[derive(Debug, Clone)]
pub(crate) struct Join {
    pub(crate) addr: SocketAddr,
    pub(crate) order: i32,
    pub(crate) day_type: String,
}

/// `[sumo] bumps = { length_m, speed }`: write a bump edge into the network at every site.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawBumps {
    pub(crate) length_m: f64,
    pub(crate) speed: toml::Value,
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
    pub(crate) raw: RawSumo,
    /// The scenario's folder: SUMO's relative paths are relative to it.
    pub(crate) dir: PathBuf,
    /// The network as given (absolute).
    pub(crate) net_file: PathBuf,
    /// The sites on the given network, in the scenario's order.
    pub placements: Vec<SitePlacement>,
    pub(crate) bump: Option<Bump>,
    pub(crate) vtypes: BTreeMap<String, VType>,
    pub(crate) map: VehicleMap,
    pub(crate) source: Source,
    pub(crate) end_s: f64,
    pub(crate) scale_mass: bool,
    pub(crate) join: Option<Join>,
    pub(crate) replications: u32,
    pub(crate) seed: u64,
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
    pub(crate) fn network(&self, folder: &Path) -> Result<(PathBuf, Vec<SitePlacement>)> {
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
