//! `searchplan-bridge`: onboard's iceoryx2 services <-> a MAVLink v2 autopilot over UDP
//! (docs/protocol.md, "MAVLink"). Exit codes: 0 stopped by SIGINT/SIGTERM, 1 could not start
//! or failed, 2 a refused command line (clap).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use searchplan_bridge::bridge::{Bridge, Options};
use searchplan_bridge::mapping::Airframe;
use searchplan_bridge::mode::Autopilot;
use searchplan_bridge::udp::Address;
use searchplan_link::services::LinkConfig;

/// Bridges onboard (iceoryx2) and a MAVLink v2 autopilot (UDP).
#[derive(Parser)]
#[command(version)]
struct Cli {
    /// The autopilot: udpin:HOST:PORT (listen there, answer the sender; PX4 SITL's offboard
    /// port: udpin:0.0.0.0:14540) or udpout:HOST:PORT (send there).
    #[arg(long, value_parser = parse_address)]
    mavlink: Address,
    /// The vehicle's mass, kilograms (the mission's `dynamics.mass_kg`): turns the planned
    /// force into an acceleration and the autopilot's thrust into a force.
    #[arg(long, value_parser = parse_positive)]
    mass_kg: f64,
    /// The normalised thrust that hovers (PX4: MPC_THR_HOVER).
    #[arg(long, default_value_t = 0.5, value_parser = parse_unit)]
    hover_thrust: f64,
    /// Whose mode to enter: px4 (offboard), ardupilot (GUIDED), none.
    #[arg(long, value_enum, default_value_t = Autopilot::Px4)]
    autopilot: Autopilot,
    /// Flag the states lock-step (only for host-sim's simulated autopilot).
    #[arg(long)]
    lock_step: bool,
    /// iceoryx2 prefix (onboard's).
    #[arg(long, default_value = "searchplan_")]
    prefix: String,
    /// iceoryx2 root folder (onboard's; default: iceoryx2's).
    #[arg(long)]
    root: Option<PathBuf>,
    /// This bridge's MAVLink system id (the autopilot's, as companions use).
    #[arg(long, default_value_t = 1)]
    system_id: u8,
    /// This bridge's MAVLink component id (MAV_COMP_ID_ONBOARD_COMPUTER).
    #[arg(long, default_value_t = 191)]
    component_id: u8,
}

fn parse_address(text: &str) -> Result<Address, String> {
    text.parse().map_err(|e| format!("{e}"))
}

fn parse_positive(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(x) if x > 0.0 && x.is_finite() => Ok(x),
        Ok(_) => Err("expected a positive number".to_owned()),
        Err(e) => Err(format!("{text:?}: {e}")),
    }
}

fn parse_unit(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(x) if x > 0.0 && x <= 1.0 => Ok(x),
        Ok(_) => Err("expected a number in (0, 1]".to_owned()),
        Err(e) => Err(format!("{text:?}: {e}")),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Err(e) = searchplan_link::signals::install() {
        eprintln!("searchplan-bridge: {e}");
        return ExitCode::from(1);
    }
    let link = LinkConfig {
        prefix: cli.prefix,
        root: cli.root,
    };
    let options = Options {
        link: link.clone(),
        mavlink: cli.mavlink,
        airframe: Airframe {
            mass_kg: cli.mass_kg,
            hover_thrust: cli.hover_thrust,
        },
        autopilot: cli.autopilot,
        lock_step: cli.lock_step,
        system_id: cli.system_id,
        component_id: cli.component_id,
    };
    let code = match run(options) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("searchplan-bridge: {e}");
            let mut source = std::error::Error::source(&e);
            while let Some(s) = source {
                eprintln!("  caused by: {s}");
                source = s.source();
            }
            ExitCode::from(1)
        }
    };
    if let Err(e) = link.remove_leftovers() {
        eprintln!("searchplan-bridge: {e}");
    }
    code
}

fn run(options: Options) -> Result<(), searchplan_bridge::error::BridgeError> {
    let mut bridge = Bridge::open(options)?;
    if let Ok(addr) = bridge.local_addr() {
        eprintln!("searchplan-bridge: MAVLink on {addr}");
    }
    let result = bridge.run();
    let f = bridge.figures;
    let r = bridge.refusals;
    let c = bridge.counts();
    eprintln!(
        "searchplan-bridge: {} datagrams ({} of garbage), {} messages in, {} out; {} states \
         published, {} setpoints sent and {} re-sent, {} of another run, {} capture \
         commands, {} mode requests; dropped {} messages, {} setpoints, {} of another version",
        c.datagrams,
        c.garbage,
        c.messages,
        c.sent,
        f.states,
        f.setpoints,
        f.resent,
        f.other_run,
        f.captures,
        f.mode_requests,
        r.input,
        r.output,
        r.version
    );
    result
}
