//! The onboard child (and the bridge's, with `--link mavlink`): started with the mission file, the link's prefix and root and the
//! passthrough arguments; killed, restarted and stopped for the fault injections and at the
//! end of the flight.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use planner_core::mission::Mission;

use super::error::FlyError;
use super::options::FlyOptions;

/// The file in the root that a child onboard reads its mission from.
pub(super) const MISSION_FILE: &str = "mission.toml";

/// The onboard child and how to start it again; with `--connect`, neither.
pub(super) struct Onboard {
    command: Option<(PathBuf, Vec<String>)>,
    child: Option<Child>,
}

impl Onboard {
    /// No child: an onboard already running under the prefix is used.
    pub(super) fn connected() -> Self {
        Self {
            command: None,
            child: None,
        }
    }

    /// Starts a child that reads `mission`, flight plan included, from `mission.toml` in
    /// `root`.
    pub(super) fn spawn(
        mission: &Mission,
        opts: &FlyOptions,
        prefix: &str,
        root: &Path,
    ) -> Result<Self, FlyError> {
        let mission_file = root.join(MISSION_FILE);
        let text = mission.to_toml_string().map_err(FlyError::MissionText)?;
        std::fs::write(&mission_file, text).map_err(|source| FlyError::MissionFile {
            path: mission_file.clone(),
            source,
        })?;
        let mut args: Vec<String> = vec![
            "--mission".into(),
            mission_file.to_string_lossy().into_owned(),
            "--prefix".into(),
            prefix.to_owned(),
            "--root".into(),
            root.to_string_lossy().into_owned(),
        ];
        args.extend(opts.onboard_args.iter().cloned());
        let mut onboard = Self {
            command: Some((onboard_path(opts)?, args)),
            child: None,
        };
        onboard.start()?;
        Ok(onboard)
    }

    /// Starts the bridge (`--bridge`, or `searchplan-bridge` beside this executable) with
    /// `args`.
    pub(super) fn bridge(opts: &FlyOptions, args: Vec<String>) -> Result<Self, FlyError> {
        let path = match &opts.bridge {
            Some(p) => p.clone(),
            None => std::env::current_exe()
                .map(|p| p.with_file_name("searchplan-bridge"))
                .map_err(FlyError::BridgePath)?,
        };
        let mut bridge = Self {
            command: Some((path, args)),
            child: None,
        };
        bridge.start()?;
        Ok(bridge)
    }

    /// Starts the child (again); nothing when connected.
    pub(super) fn start(&mut self) -> Result<(), FlyError> {
        if let Some((path, args)) = &self.command {
            let child = Command::new(path)
                .args(args)
                .stdin(Stdio::null())
                .stdout(std::io::stderr())
                .spawn()
                .map_err(|source| FlyError::Start {
                    path: path.clone(),
                    source,
                })?;
            self.child = Some(child);
        }
        Ok(())
    }

    fn signal(&mut self, signal: i32) {
        if let Some(child) = &self.child {
            // SAFETY: kill(2) on the pid of our own child, which we have not reaped yet.
            unsafe {
                libc::kill(child.id() as libc::pid_t, signal);
            }
        }
    }

    /// True when a child was started and has exited.
    pub(super) fn died(&mut self) -> bool {
        self.child
            .as_mut()
            .is_some_and(|c| matches!(c.try_wait(), Ok(Some(_))))
    }

    /// True when a child was started and is gone: killed, or exited.
    pub(super) fn dead(&mut self) -> bool {
        self.command.is_some() && (self.child.is_none() || self.died())
    }

    /// SIGTERM, then up to 5 s for it to exit, then SIGKILL; reaps it.
    pub(super) fn stop(&mut self) {
        if self.child.is_none() {
            return;
        }
        self.signal(libc::SIGTERM);
        let deadline = Instant::now() + Duration::from_secs(5);
        while Instant::now() < deadline && !self.died() {
            std::thread::sleep(Duration::from_millis(10));
        }
        if let Some(mut child) = self.child.take() {
            if !matches!(child.try_wait(), Ok(Some(_))) {
                let _ = child.kill();
            }
            let _ = child.wait();
        }
    }

    /// SIGKILL; reaps it.
    pub(super) fn kill(&mut self) {
        self.signal(libc::SIGKILL);
        if let Some(mut child) = self.child.take() {
            let _ = child.wait();
        }
    }
}

impl Drop for Onboard {
    fn drop(&mut self) {
        self.stop();
    }
}

/// `--onboard`, or `onboard` beside this executable.
fn onboard_path(opts: &FlyOptions) -> Result<PathBuf, FlyError> {
    match &opts.onboard {
        Some(p) => Ok(p.clone()),
        None => std::env::current_exe()
            .map(|p| p.with_file_name("onboard"))
            .map_err(FlyError::OnboardPath),
    }
}
