//! The scenario a command builds its fleet from: a params file, then `-p` overrides, then
//! shorthand flags (a later one wins), and the map they name.
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use hetpatrol_grid::{LoadedMap, NoiseKind};

use crate::FleetParams;

/// The scenario every command that builds a fleet reads: map, params file, overrides and
/// shorthand flags.
#[derive(Args, Debug, Clone, Default)]
pub struct ScenarioArgs {
    /// Map: a 0/1 text grid or a GeoJSON polygon (default: the params' map_file, else the
    /// embedded Lake Ypacaraí).
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// ROS 2 params file (default: the shipped params/fleet_default.yaml).
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Parameter override `node:name:=value` (or `name:=value` for every node); repeatable.
    #[arg(short = 'p', long = "param", value_name = "NODE:NAME:=VALUE")]
    pub overrides: Vec<String>,
    /// Drone camera noise filter: nonoise, mean or fisheye.
    #[arg(long, value_parser = NoiseKind::parse)]
    pub noise: Option<NoiseKind>,
    /// Drones mark their whole camera square as visited (influence_drone_visited_map).
    #[arg(long)]
    pub drone_visited_square: bool,
    /// An ASV-only fleet: one event per ASV move.
    #[arg(long)]
    pub no_drones: bool,
    /// Peaks of the ground truth drift every event.
    #[arg(long)]
    pub dynamic: bool,
    /// Add or remove a peak every N events.
    #[arg(long, value_name = "N")]
    pub peak_change: Option<u32>,
}

impl ScenarioArgs {
    /// The parameters after the params file, `-p` overrides and then the flags.
    pub fn params(&self) -> Result<FleetParams> {
        let (mut p, _) = FleetParams::load(self.params.as_deref(), &self.overrides).with_context(
            || match &self.params {
                Some(f) => format!("parameters from {}", f.display()),
                None => "default parameters".to_owned(),
            },
        )?;
        if let Some(noise) = self.noise {
            p.drone.noise = noise;
        }
        if self.drone_visited_square {
            p.estimator.influence_drone_visited_map = true;
        }
        if self.dynamic {
            p.world.ground_truth.dynamic = true;
        }
        if let Some(n) = self.peak_change {
            p.world.ground_truth.peak_change = n;
        }
        if let Some(map) = &self.map {
            p.world.map_file = map.display().to_string();
        }
        if self.no_drones {
            p = p.without_drones();
        }
        Ok(p)
    }

    /// The map named by the parameters, or the embedded lake.
    pub fn map(&self, params: &FleetParams) -> Result<LoadedMap> {
        params.world.map_source().load().context("loading the map")
    }
}
