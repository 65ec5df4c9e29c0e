//! `host-sim`: the command line of the simulator.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use host_sim::zones_report::ZonesReport;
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
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Zones { mission, json } => {
            let mission = match Mission::load(&mission) {
                Ok(m) => m,
                Err(e) => {
                    eprintln!("host-sim: {}: {e}", mission.display());
                    return ExitCode::from(2);
                }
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
