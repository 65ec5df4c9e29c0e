//! `host-sim`: the command line of the simulator.

use std::path::PathBuf;
use std::process::ExitCode;

use std::time::Duration;

use clap::{Parser, Subcommand};
use host_sim::nominal::{fly, FlightSettings, Report};
use host_sim::zones_report::ZonesReport;
use indicatif::{ProgressBar, ProgressStyle};
use planner_core::mission::Mission;

#[derive(Parser)]
#[command(
    version,
    about = "searchplan's simulator of the flight controller and vehicle"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print, per object and zone, the distance, depth, cell size, cube count and guaranteed
    /// p_d, and which zones meet the object's Q.
    Zones {
        /// The mission file (TOML).
        mission: PathBuf,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Fly a mission on the nominal model (no IPC) with the rolling-horizon planner, judge it
    /// and write report.json, trajectory.csv and plots.
    Plan {
        /// The mission file (TOML).
        mission: PathBuf,
        /// Output folder (default: out/<mission name>/).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Solve budget per window, milliseconds (default: one period dT).
        #[arg(long)]
        budget_ms: Option<u64>,
        /// Window length N, steps.
        #[arg(long, default_value_t = 10)]
        window_steps: usize,
        /// Node limit per window (with a generous --budget-ms this makes a flight the same on
        /// any machine).
        #[arg(long)]
        max_nodes: Option<u64>,
        /// Targets a window looks ahead to.
        #[arg(long, default_value_t = 2)]
        window_targets: usize,
        /// Steps flown at most (default: twice the mission horizon T).
        #[arg(long)]
        max_steps: Option<usize>,
    },
}

fn load(path: &PathBuf) -> Result<Mission, ExitCode> {
    Mission::load(path).map_err(|e| {
        eprintln!("host-sim: {}: {e}", path.display());
        ExitCode::from(2)
    })
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Plan {
            mission,
            out,
            budget_ms,
            window_steps,
            window_targets,
            max_nodes,
            max_steps,
        } => {
            let mission = match load(&mission) {
                Ok(m) => m,
                Err(code) => return code,
            };
            let mut settings = FlightSettings::for_mission(&mission);
            settings.horizon.window.steps = window_steps;
            settings.horizon.window.targets = window_targets;
            if let Some(nodes) = max_nodes {
                settings.horizon.max_nodes = nodes;
            }
            if let Some(ms) = budget_ms {
                settings.budget = Duration::from_millis(ms);
            }
            if let Some(steps) = max_steps {
                settings.max_steps = steps;
            }
            let out = out.unwrap_or_else(|| PathBuf::from("out").join(mission.name()));
            match plan(&mission, &settings, &out) {
                Ok(report) => {
                    print!("{}", report.summary());
                    println!("  written to {}", out.display());
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("host-sim: {e}");
                    ExitCode::FAILURE
                }
            }
        }
        Command::Zones { mission, json } => {
            let mission = match load(&mission) {
                Ok(m) => m,
                Err(code) => return code,
            };
            let report = ZonesReport::new(&mission);
            if json {
                match serde_json::to_string_pretty(&report) {
                    Ok(text) => println!("{text}"),
                    Err(e) => {
                        eprintln!("host-sim: cannot write JSON: {e}");
                        return ExitCode::FAILURE;
                    }
                }
            } else {
                print!("{}", report.to_text());
            }
            ExitCode::SUCCESS
        }
    }
}

/// Flies, judges and writes the outputs of `host-sim plan`.
fn plan(
    mission: &Mission,
    settings: &FlightSettings,
    out: &std::path::Path,
) -> Result<Report, Box<dyn std::error::Error>> {
    std::fs::create_dir_all(out)?;
    let bar = ProgressBar::new(settings.max_steps as u64);
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:40}] step {pos}/{len} {msg}")?
            .progress_chars("=> "),
    );
    let flight = fly(mission, settings, |k, visited, total| {
        bar.set_position(k as u64);
        bar.set_message(format!("cubes {visited}/{total}"));
    })?;
    bar.finish_and_clear();
    let report = Report::new(mission, &flight);
    std::fs::write(
        out.join("report.json"),
        serde_json::to_string_pretty(&report)?,
    )?;
    flight
        .trajectory
        .write_csv(std::io::BufWriter::new(std::fs::File::create(
            out.join("trajectory.csv"),
        )?))?;
    host_sim::plots::write_plots(out, mission, &flight.route.zones, &flight.trajectory)?;
    Ok(report)
}
