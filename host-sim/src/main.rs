//! `host-sim`: the command line of the simulator.

use std::path::PathBuf;
use std::process::ExitCode;

use std::time::Duration;

use clap::{Parser, Subcommand};
use host_sim::disturbance::Disturbances;
use host_sim::fly::FlyOptions;
use host_sim::nominal::{fly, FlightSettings};
use host_sim::report::Report;
use host_sim::turbulence::{Gust, TurbulenceLevel};
use host_sim::zones_report::ZonesReport;
use indicatif::{ProgressBar, ProgressStyle};
use planner_core::mission::Mission;

/// The exit status of every command, as `--help` and README.md give it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Exit {
    /// Done; a flight (or a plan) was judged and its verdict passed.
    Passed = 0,
    /// A flight (or a plan) was judged and its verdict failed.
    Failed = 1,
    /// The input was refused: the mission at load (the message names the field), or the
    /// command line.
    Refused = 2,
    /// The mission was accepted but not flown to a verdict: no route, no plan, a planner,
    /// link or onboard error, or the outputs could not be written.
    CannotFly = 3,
}

/// The table of [`Exit`], for `--help`.
const EXIT_CODES: &str = "Exit codes, for every command:
  0  passed: a flight or plan was judged and passed (zones: printed)
  1  failed: a flight or plan was judged and failed
  2  refused: the mission at load (the message names the field), or the command line
  3  cannot fly: the mission was accepted but not flown to a verdict (no route, no plan,
     a planner, link or onboard error, outputs not written)";

impl From<Exit> for ExitCode {
    fn from(exit: Exit) -> Self {
        ExitCode::from(exit as u8)
    }
}

impl Exit {
    /// The status of a judged flight.
    fn of_verdict(passed: bool) -> Self {
        if passed {
            Exit::Passed
        } else {
            Exit::Failed
        }
    }
}

#[derive(Parser)]
#[command(
    version,
    about = "searchplan's simulator of the flight controller and vehicle",
    after_help = EXIT_CODES
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print, per object and zone, the distance, depth, cell size, cube count and guaranteed
    /// p_d, and which zones meet the object's Q.
    #[command(after_help = EXIT_CODES)]
    Zones {
        /// The mission file (TOML).
        mission: PathBuf,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Fly a mission on the nominal model (no IPC) with the rolling-horizon planner, judge it
    /// and write report.json, trajectory.csv and plots.
    #[command(after_help = EXIT_CODES)]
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
        /// Targets a window looks ahead to (the rehearsal also tries one more).
        #[arg(long, default_value_t = 2)]
        window_targets: usize,
        /// Steps flown at most (default: twice the mission horizon T).
        #[arg(long)]
        max_steps: Option<usize>,
        /// Fly the sustained visit order with --window-targets, without rehearsing the
        /// candidates first (each window searched to --max-nodes) and keeping the best.
        #[arg(long)]
        no_rehearsal: bool,
        /// Plan with the reference planner instead: the paper's Program P2 over the whole
        /// horizon, at the smallest horizon T' found feasible with the goal reached at its
        /// last step (goal_at(T')); judge and write it the same way. Writes that problem to
        /// p2.lp and the mission's own P2 (horizon T, goal window [tau, T], every zone) to
        /// p2-mission.lp, each with its objective offset in the header.
        #[arg(long)]
        reference: bool,
        /// The solver of --reference: our branch-and-bound, or SCIP (pyscipopt; run
        /// scripts/scip-venv first), handed each horizon's P2 as an LP file.
        #[arg(long, value_enum, default_value_t = host_sim::reference::ReferenceSolver::BranchAndBound, requires = "reference")]
        solver: host_sim::reference::ReferenceSolver,
        /// Also write the planned flight as a QGroundControl plan file: a waypoint per
        /// period, camera triggers at the pictures, the goal last.
        #[arg(long, conflicts_with = "reference")]
        export_qgc: Option<PathBuf>,
        /// Where the world's origin (0, 0, 0) is on the earth for --export-qgc:
        /// LAT,LON,ALT (degrees, degrees, metres above sea level; default PX4 SITL's home,
        /// 47.397742,8.545594,488).
        #[arg(long, requires = "export_qgc", value_parser = parse_origin)]
        origin: Option<host_sim::qgc::Origin>,
    },
    /// Fly a mission as the flight controller and vehicle against the onboard process over
    /// iceoryx2 (lock-step by default), judge it and write report.json (with a "link"
    /// section), trajectory.csv and plots.
    #[command(after_help = EXIT_CODES)]
    Fly(Box<FlyArgs>),
}

#[derive(clap::Args)]
struct FlyArgs {
    /// The mission file (TOML).
    mission: PathBuf,
    /// Output folder (default: out/<mission name>/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Run in real time, X times real time (default: lock-step on a simulated clock).
    #[arg(long)]
    speed: Option<f64>,
    /// The onboard executable (default: `onboard` beside host-sim).
    #[arg(long)]
    onboard: Option<PathBuf>,
    /// iceoryx2 prefix (default: unique per run, from the pid).
    #[arg(long)]
    prefix: Option<String>,
    /// iceoryx2 root folder (default: a fresh temporary folder).
    #[arg(long)]
    root: Option<PathBuf>,
    /// Use an onboard already running under --prefix/--root; the mission is uploaded.
    #[arg(long)]
    connect: bool,
    /// How the flight controller talks to onboard: iceoryx2 (its peer), or mavlink (as an
    /// autopilot over UDP loopback, with searchplan-bridge started between them).
    #[arg(long, value_enum, default_value_t = host_sim::fly::LinkKind::Iceoryx2)]
    link: host_sim::fly::LinkKind,
    /// The bridge executable of --link mavlink (default: `searchplan-bridge` beside
    /// host-sim).
    #[arg(long)]
    bridge: Option<PathBuf>,
    /// Mean wind, the air's velocity, m/s: X,Y,Z.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    wind: Option<[f64; 3]>,
    /// Dryden turbulence on top of the mean wind (MIL-F-8785C low-altitude form, at the
    /// vehicle's altitude, carried at the mean wind's speed): W20 = 15, 30, 45 knots.
    #[arg(long, value_enum)]
    turbulence: Option<TurbulenceLevel>,
    /// A discrete 1-cosine gust on top of the mean wind: its peak velocity, m/s, X,Y,Z.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    gust: Option<[f64; 3]>,
    /// FC time the gust starts, seconds.
    #[arg(long, default_value_t = 5.0, requires = "gust")]
    gust_at: f64,
    /// How long the gust lasts, seconds (rises for half of it, dies away for the other).
    #[arg(long, default_value_t = 2.0, value_parser = parse_positive, requires = "gust")]
    gust_length: f64,
    /// State noise: standard deviation of the published position, metres (velocity S/4 m/s);
    /// onboard is told these deviations and filters the states.
    #[arg(long, default_value_t = 0.0, value_parser = parse_non_negative)]
    noise_m: f64,
    /// A GPS-like position bias drifting over a minute, of this deviation, metres, on top of
    /// the noise; onboard is told it and widens its margins by it.
    #[arg(long, default_value_t = 0.0, value_parser = parse_non_negative)]
    noise_bias_m: f64,
    /// Setpoint latency, milliseconds of FC time.
    #[arg(long, default_value_t = 0.0)]
    latency_ms: f64,
    /// Probability that a state or setpoint is lost.
    #[arg(long, default_value_t = 0.0)]
    drop_rate: f64,
    /// Seed of the disturbances.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Passed to onboard: node limit per window.
    #[arg(long)]
    max_nodes: Option<u64>,
    /// Passed to onboard: share of dT a solve may take.
    #[arg(long)]
    budget_share: Option<f64>,
    /// Upload the mission without a flight plan: onboard flies its defaults. By default the
    /// ground rehearses the candidates on the nominal model first, as `plan` does, and the
    /// mission carries the chosen one ([`planner_core::rehearsal`]).
    #[arg(long)]
    no_rehearsal: bool,
    /// End of the flight, seconds of FC time (default: 4 T dT).
    #[arg(long)]
    time_limit_s: Option<f64>,
    /// Fault injection: SIGKILL the onboard child at this FC time, seconds.
    #[arg(long)]
    kill_onboard_at: Option<f64>,
    /// Fault injection: start a new onboard child this many FC seconds after the kill.
    #[arg(long)]
    restart_onboard_after: Option<f64>,
    /// Fault injection: stop publishing states at this FC time, seconds...
    #[arg(long)]
    pause_at: Option<f64>,
    /// ...for this many seconds.
    #[arg(long, default_value_t = 1.0)]
    pause_for: f64,
}

fn parse_vec3(text: &str) -> Result<[f64; 3], String> {
    let parts: Vec<f64> = text
        .split(',')
        .map(|p| p.trim().parse::<f64>().map_err(|e| format!("{p:?}: {e}")))
        .collect::<Result<_, _>>()?;
    <[f64; 3]>::try_from(parts).map_err(|_| "expected X,Y,Z".to_owned())
}

fn parse_origin(text: &str) -> Result<host_sim::qgc::Origin, String> {
    text.parse().map_err(|e| format!("{e}"))
}

fn parse_non_negative(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(x) if x >= 0.0 && x.is_finite() => Ok(x),
        Ok(_) => Err("expected a number, not negative".to_owned()),
        Err(e) => Err(format!("{text:?}: {e}")),
    }
}

fn parse_positive(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(x) if x > 0.0 && x.is_finite() => Ok(x),
        Ok(_) => Err("expected a positive number".to_owned()),
        Err(e) => Err(format!("{text:?}: {e}")),
    }
}

fn load(path: &PathBuf) -> Result<Mission, Exit> {
    Mission::load(path).map_err(|e| {
        eprintln!("host-sim: {}: {e}", path.display());
        Exit::Refused
    })
}

fn main() -> ExitCode {
    // clap exits 2 on a refused command line itself.
    let cli = Cli::parse();
    // Only a flight keeps SIGINT and SIGTERM, to end cleanly (its iceoryx2 ports, its
    // onboard children): `fly::fly` installs the handlers before it opens its ports
    // (link/src/signals.rs). Until then, and in every other command, nothing is shared and
    // the signals keep their default, so that a long `plan` or rehearsal stops at once.
    run(cli).into()
}

fn run(cli: Cli) -> Exit {
    match cli.command {
        Command::Plan {
            mission,
            out,
            budget_ms,
            window_steps,
            window_targets,
            max_nodes,
            max_steps,
            no_rehearsal,
            reference,
            solver,
            export_qgc,
            origin,
        } => {
            let mission = match load(&mission) {
                Ok(m) => m,
                Err(code) => return code,
            };
            let out = out.unwrap_or_else(|| PathBuf::from("out").join(mission.name()));
            if reference && mission.fleet.len() > 1 {
                eprintln!("host-sim: --reference plans one vehicle, not a fleet");
                return Exit::Refused;
            }
            if reference {
                let settings = planner_core::reference::MinTimeSettings::for_mission(&mission);
                let summary = host_sim::reference::run(&mission, &settings, solver, &out);
                // No feasible horizon: no plan, so nothing was flown to a verdict.
                return printed(
                    summary.map(|r| {
                        let exit = r
                            .verdict
                            .as_ref()
                            .map_or(Exit::CannotFly, |v| Exit::of_verdict(v.passed));
                        (r.summary(), exit)
                    }),
                    &out,
                );
            }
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
            settings.rehearse = !no_rehearsal;
            if mission.fleet.len() > 1 {
                if export_qgc.is_some() {
                    eprintln!("host-sim: --export-qgc writes one vehicle's plan, not a fleet's");
                    return Exit::Refused;
                }
                return fleet_done(host_sim::fleet::plan(&mission, &settings), &mission, &out);
            }
            printed(
                plan(
                    &mission,
                    &settings,
                    &out,
                    export_qgc.map(|file| (file, origin.unwrap_or_default())),
                )
                .map(|r| (r.summary(), Exit::of_verdict(r.verdict.passed))),
                &out,
            )
        }
        Command::Fly(args) => fly_command(*args),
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
                        return Exit::CannotFly;
                    }
                }
            } else {
                print!("{}", report.to_text());
            }
            Exit::Passed
        }
    }
}

/// Flies, judges and writes the outputs of `host-sim plan`.
fn plan(
    mission: &Mission,
    settings: &FlightSettings,
    out: &std::path::Path,
    export_qgc: Option<(PathBuf, host_sim::qgc::Origin)>,
) -> Result<Report, Box<dyn std::error::Error>> {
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
    let report = flight.report(mission);
    report.write(out, mission, &flight.route, &flight.trajectory)?;
    if let Some((file, origin)) = export_qgc {
        let plan = host_sim::qgc::plan_file(&flight.trajectory, &origin);
        let text = serde_json::to_string_pretty(&plan)?;
        std::fs::write(&file, text + "\n")
            .map_err(|e| format!("cannot write {}: {e}", file.display()))?;
        println!("  QGroundControl plan written to {}", file.display());
    }
    Ok(report)
}

/// Writes a fleet's flights and prints them as [`printed`] does.
fn fleet_done(
    result: Result<
        (host_sim::fleet::FleetReport, Vec<host_sim::fleet::Flown>),
        host_sim::fleet::FleetError,
    >,
    mission: &Mission,
    out: &std::path::Path,
) -> Exit {
    printed(
        result.map_err(Into::into).and_then(|(report, flown)| {
            report.write(out, mission, &flown)?;
            Ok((report.summary(), Exit::of_verdict(report.passed)))
        }),
        out,
    )
}

/// Prints a planned flight's summary and where its files are, or the error.
fn printed(
    summary: Result<(String, Exit), Box<dyn std::error::Error>>,
    out: &std::path::Path,
) -> Exit {
    match summary {
        Ok((text, exit)) => {
            print!("{text}");
            println!("  written to {}", out.display());
            exit
        }
        Err(e) => {
            eprintln!("host-sim: {e}");
            Exit::CannotFly
        }
    }
}

/// `host-sim fly`: rehearses, flies, judges, writes and prints.
fn fly_command(args: FlyArgs) -> Exit {
    let mission = match load(&args.mission) {
        Ok(m) => m,
        Err(code) => return code,
    };
    let mut onboard_args = Vec::new();
    if let Some(n) = args.max_nodes {
        onboard_args.extend(["--max-nodes".to_owned(), n.to_string()]);
    }
    if let Some(s) = args.budget_share {
        onboard_args.extend(["--budget-share".to_owned(), s.to_string()]);
    }
    // The state noise is the vehicle's sensor: onboard is told its deviations, as an
    // autopilot's estimator is configured with its GPS's (PX4: EKF2_GPS_P_NOISE).
    if args.noise_m > 0.0 {
        onboard_args.extend([
            "--position-sd-m".to_owned(),
            args.noise_m.to_string(),
            "--velocity-sd-mps".to_owned(),
            (args.noise_m / 4.0).to_string(),
        ]);
    }
    if args.noise_bias_m > 0.0 {
        onboard_args.extend([
            "--position-bias-m".to_owned(),
            args.noise_bias_m.to_string(),
        ]);
    }
    let options = FlyOptions {
        speed: args.speed,
        onboard: args.onboard,
        prefix: args.prefix,
        root: args.root,
        connect: args.connect,
        link_kind: args.link,
        bridge: args.bridge,
        disturbances: Disturbances {
            wind_mps: args.wind.unwrap_or([0.0; 3]).into(),
            turbulence: args.turbulence,
            gust: args.gust.map(|peak_mps| Gust {
                peak_mps,
                start_s: args.gust_at,
                length_s: args.gust_length,
            }),
            noise_m: args.noise_m,
            noise_bias_m: args.noise_bias_m,
            latency_s: args.latency_ms / 1e3,
            drop_rate: args.drop_rate,
            seed: args.seed,
        },
        onboard_args,
        time_limit_s: args.time_limit_s,
        kill_onboard_at_s: args.kill_onboard_at,
        restart_onboard_after_s: args.restart_onboard_after,
        pause_at_s: args.pause_at,
        pause_for_s: args.pause_for,
    };
    // The link's paths before the rehearsal's minutes: a root and prefix iceoryx2 cannot
    // use are the command line's fault.
    if let Err(e) = options.link().0.iceoryx_config() {
        eprintln!("host-sim: {e}");
        return Exit::Refused;
    }
    let out = args
        .out
        .unwrap_or_else(|| PathBuf::from("out").join(mission.name()));
    if mission.fleet.len() > 1 {
        if args.connect || args.link != host_sim::fly::LinkKind::Iceoryx2 {
            eprintln!(
                "host-sim: a fleet flies child onboards over iceoryx2, one per vehicle: \
                 --connect and --link mavlink fly one vehicle"
            );
            return Exit::Refused;
        }
        for own in host_sim::fleet::vehicle_options(&mission, &options) {
            if let Err(e) = own.link().0.iceoryx_config() {
                eprintln!("host-sim: {e}");
                return Exit::Refused;
            }
        }
        let rehearse = (!args.no_rehearsal).then_some(args.max_nodes);
        return fleet_done(
            host_sim::fleet::fly(&mission, &options, rehearse),
            &mission,
            &out,
        );
    }
    let rehearsal = if args.no_rehearsal {
        None
    } else {
        match host_sim::fly::rehearse_for_onboard(&mission, args.max_nodes) {
            Ok(r) => Some(r),
            Err(e) => {
                eprintln!("host-sim: {e}");
                return Exit::CannotFly;
            }
        }
    };
    let mission = match &rehearsal {
        Some(r) => r.mission.clone(),
        None => mission,
    };
    let result = host_sim::fly::fly(&mission, &options).and_then(|flight| {
        let mut report = flight.report(&mission);
        if let Some(r) = &rehearsal {
            report.rehearsal = Some(r.figures.clone());
        }
        report.write(&out, &mission, &flight.route, &flight.trajectory)?;
        Ok(report)
    });
    printed(
        result
            .map(|r| (r.summary(), Exit::of_verdict(r.verdict.passed)))
            .map_err(Into::into),
        &out,
    )
}
