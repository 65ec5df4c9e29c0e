//! `onboard`: see `onboard --help` and docs/protocol.md.

use std::process::ExitCode;

use clap::Parser;
use onboard::config::{Cli, Settings};
use onboard::runner::Runner;
use planner_core::mission::{LoadError, Mission};

fn main() -> ExitCode {
    if let Err(e) = searchplan_link::signals::install() {
        eprintln!("onboard: {e}");
        return ExitCode::FAILURE;
    }
    let settings = match Settings::try_from(Cli::parse()) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("onboard: {e}");
            return ExitCode::from(2);
        }
    };
    let mission = match &settings.mission {
        Some(path) => match Mission::load(path).and_then(|m| {
            m.one_vehicle().map_err(LoadError::Invalid)?;
            Ok(m)
        }) {
            Ok(m) => Some(m),
            Err(e) => {
                eprintln!("onboard: {}: {e}", path.display());
                return ExitCode::from(2);
            }
        },
        None => None,
    };
    let link = settings.link.clone();
    let mut runner = match Runner::new(settings, mission) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("onboard: cannot start: {e}");
            return ExitCode::FAILURE;
        }
    };
    let code = match runner.run() {
        Ok(stop) => {
            runner.pilot().log_stop(stop.as_str());
            ExitCode::SUCCESS
        }
        Err(e) => {
            runner.pilot().log_stop(&format!("error: {e}"));
            ExitCode::FAILURE
        }
    };
    // The node is gone with the runner; what iceoryx2 keeps after it goes too, unless a peer
    // still runs in the domain (docs/protocol.md, "Clean starts and exits").
    drop(runner);
    if let Err(e) = link.remove_leftovers() {
        eprintln!("onboard: {e}");
    }
    code
}
