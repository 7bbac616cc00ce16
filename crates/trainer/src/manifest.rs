//! The run manifest, `RUN/manifest.json`: what produced a run folder (objnav version and git
//! revision, the resolved configuration, the command line, the seeds, the data, the machine)
//! and one session per `train` or `--resume` invocation with its times and episode range.
//!
//! The manifest is written atomically when a session starts (its end missing) and again when
//! it ends; a killed run therefore leaves a session without `ended`, and the next resume reads
//! the manifest and appends a new session. Every field has a serde default, so manifests of
//! older versions stay readable.

use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Serialize};

use crate::config::RunConfig;
use crate::io::{read_if_exists, write_atomic};
use crate::{Error, Result};

/// The manifest's file name in a run folder.
pub const MANIFEST_FILE: &str = "manifest.json";

/// The value of [`Manifest::format`].
pub const MANIFEST_FORMAT: &str = "objnav-run-manifest";

/// The version of the manifest's layout.
pub const MANIFEST_VERSION: u32 = 1;

/// The objnav version this trainer was built as (the workspace's `CARGO_PKG_VERSION`).
pub const OBJNAV_VERSION: &str = env!("CARGO_PKG_VERSION");

/// The source revision this trainer was built from: `git rev-parse --short HEAD`, with
/// `-dirty` when the working tree had changes at build time, or `unknown` without git.
pub const GIT_REVISION: &str = env!("OBJNAV_GIT_REVISION");

/// Where a run came from, as the caller knows it (the binary knows which data it used).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Provenance {
    /// An identifier of the data folder's content, such as `ithor-data:<archive id>` for the
    /// data shipped with objnav; `None`: a digest of the folder's file list and sizes
    /// ([`data_digest`]).
    pub data_checksum: Option<String>,
    /// The command line; empty: this process's (`std::env::args`).
    pub command_line: Vec<String>,
    /// Where the networks run (`--device`); recorded in the session.
    pub compute: crate::compute::Compute,
}

impl Provenance {
    /// The command line to record: the given one, or this process's when none was given.
    pub fn command_line(&self) -> Vec<String> {
        if self.command_line.is_empty() {
            std::env::args().collect()
        } else {
            self.command_line.clone()
        }
    }
}

/// `RUN/manifest.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Manifest {
    /// Always [`MANIFEST_FORMAT`].
    pub format: String,
    /// [`MANIFEST_VERSION`].
    pub version: u32,
    /// objnav's version of the latest session.
    pub objnav_version: String,
    /// The git revision of the latest session ([`GIT_REVISION`]).
    pub git_revision: String,
    /// The resolved configuration of the latest session, as the TOML text of `config.toml`.
    pub config: String,
    /// The latest session's command line.
    pub command_line: Vec<String>,
    /// The seeds of the latest session.
    pub seeds: Seeds,
    /// The data the latest session read.
    pub data: DataInfo,
    /// The machine of the latest session.
    pub machine: Machine,
    /// When the first session started (UTC, RFC 3339).
    pub started: String,
    /// When the latest session ended (UTC, RFC 3339); absent while it runs or after a kill.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ended: Option<String>,
    /// One entry per invocation, in order.
    pub sessions: Vec<Session>,
}

impl Default for Manifest {
    fn default() -> Self {
        Manifest {
            format: MANIFEST_FORMAT.to_owned(),
            version: MANIFEST_VERSION,
            objnav_version: String::new(),
            git_revision: String::new(),
            config: String::new(),
            command_line: Vec::new(),
            seeds: Seeds::default(),
            data: DataInfo::default(),
            machine: Machine::default(),
            started: String::new(),
            ended: None,
            sessions: Vec::new(),
        }
    }
}

/// The seeds of a session.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct Seeds {
    /// `train.seed`.
    pub train: u64,
    /// The seed of each worker's streams, as the trainer derives it (`seed + rank`, moved by
    /// an offset per resume).
    pub workers: Vec<u64>,
    /// `eval.seed` (action sampling in evaluation).
    pub eval: u64,
    /// `eval.episode_seed` (the generated evaluation set).
    pub eval_episodes: u64,
}

/// The data a session read.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct DataInfo {
    /// The data folder.
    pub root: PathBuf,
    /// The caller's identifier of its content, or a digest of its file list and sizes
    /// (`files:<count>:<16 hex>`).
    pub checksum: String,
}

/// The machine of a session.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct Machine {
    /// Cores available to the process (`std::thread::available_parallelism`).
    pub cores: usize,
    /// The CPU model (`model name` of `/proc/cpuinfo`), where known.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cpu: Option<String>,
    /// The operating system (`std::env::consts::OS`).
    pub os: String,
    /// The architecture (`std::env::consts::ARCH`).
    pub arch: String,
}

impl Machine {
    /// This machine.
    pub fn current() -> Machine {
        let cpu = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|s| cpu_model(&s));
        Machine {
            cores: std::thread::available_parallelism().map_or(1, usize::from),
            cpu,
            os: std::env::consts::OS.to_owned(),
            arch: std::env::consts::ARCH.to_owned(),
        }
    }
}

/// The first `model name` of a `/proc/cpuinfo` text.
fn cpu_model(cpuinfo: &str) -> Option<String> {
    cpuinfo.lines().find_map(|l| {
        let (k, v) = l.split_once(':')?;
        (k.trim() == "model name").then(|| v.trim().to_owned())
    })
}

/// One invocation of `train` or `--resume`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Session {
    /// When it started (UTC, RFC 3339).
    pub started: String,
    /// When it ended; absent while it runs, or when it was killed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ended: Option<String>,
    /// Its wall-clock seconds; absent with `ended`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wall_s: Option<f64>,
    /// Episodes trained when it started (the checkpoint it resumed from).
    pub episodes_from: u64,
    /// Episodes trained when it ended; absent with `ended`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub episodes_to: Option<u64>,
    /// Whether it resumed a checkpoint.
    pub resumed: bool,
    /// The error that stopped it, if one did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Its command line.
    pub command_line: Vec<String>,
    /// Its workers' seeds.
    pub worker_seeds: Vec<u64>,
    /// objnav's version and git revision (`0.1.0 (1a2b3c4)`).
    pub build: String,
    /// The device its networks ran on (`cpu`, `wgpu`, `cuda`; older manifests lack it).
    #[serde(default)]
    pub device: crate::compute::Compute,
}

impl Manifest {
    /// Reads `run/manifest.json`, or `None` when there is none.
    ///
    /// # Errors
    /// [`Error::Io`] when it cannot be read, [`Error::Config`] when it is not a manifest.
    pub fn load(run: &Path) -> Result<Option<Manifest>> {
        let path = run.join(MANIFEST_FILE);
        let Some(text) = read_if_exists(&path)? else {
            return Ok(None);
        };
        serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| Error::Config(format!("{}: {e}", path.display())))
    }

    /// Writes it to `run/manifest.json` atomically.
    ///
    /// # Errors
    /// [`Error::Io`].
    pub fn save(&self, run: &Path) -> Result<()> {
        let json = serde_json::to_string_pretty(self).expect("a manifest serialises");
        Ok(write_atomic(&run.join(MANIFEST_FILE), json.as_bytes())?)
    }

    /// Starts a session: updates the run-wide fields to this invocation's and appends an open
    /// session (no end).
    pub fn begin(&mut self, s: SessionStart<'_>) {
        let command_line = s.provenance.command_line();
        let now = rfc3339(SystemTime::now());
        self.format = MANIFEST_FORMAT.to_owned();
        self.version = MANIFEST_VERSION;
        self.objnav_version = OBJNAV_VERSION.to_owned();
        self.git_revision = GIT_REVISION.to_owned();
        self.config = s.cfg.to_toml();
        self.command_line.clone_from(&command_line);
        self.seeds = Seeds {
            train: s.cfg.train.seed,
            workers: s.worker_seeds.clone(),
            eval: s.cfg.eval.seed,
            eval_episodes: s.cfg.eval.episode_seed,
        };
        self.data = DataInfo {
            root: s.data_root.to_owned(),
            checksum: s
                .provenance
                .data_checksum
                .clone()
                .unwrap_or_else(|| data_digest(s.data_root)),
        };
        self.machine = Machine::current();
        if self.started.is_empty() {
            self.started.clone_from(&now);
        }
        self.ended = None;
        self.sessions.push(Session {
            started: now,
            ended: None,
            wall_s: None,
            episodes_from: s.episodes_from,
            episodes_to: None,
            resumed: s.resumed,
            error: None,
            command_line,
            worker_seeds: s.worker_seeds,
            build: format!("{OBJNAV_VERSION} ({GIT_REVISION})"),
            device: s.provenance.compute,
        });
    }

    /// Closes the latest session: its end, wall time and final episode count, and the error
    /// that stopped it, if any.
    pub fn end(&mut self, wall_s: f64, episodes_to: u64, error: Option<String>) {
        let now = rfc3339(SystemTime::now());
        if let Some(s) = self.sessions.last_mut() {
            s.ended = Some(now.clone());
            s.wall_s = Some(wall_s);
            s.episodes_to = Some(episodes_to);
            s.error = error;
        }
        self.ended = Some(now);
    }
}

/// What [`Manifest::begin`] records of a starting session.
#[derive(Debug, Clone)]
pub struct SessionStart<'a> {
    /// The resolved configuration.
    pub cfg: &'a RunConfig,
    /// The data folder.
    pub data_root: &'a Path,
    /// The caller's provenance.
    pub provenance: &'a Provenance,
    /// The workers' seeds.
    pub worker_seeds: Vec<u64>,
    /// Episodes trained before it.
    pub episodes_from: u64,
    /// Whether it resumes a checkpoint.
    pub resumed: bool,
}

/// 64-bit FNV-1a of `bytes`: a stable, dependency-free digest for identifiers (not for
/// security).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// A cheap digest of a data folder: FNV-1a over every file's relative path and size, in
/// sorted order, as `files:<count>:<16 hex>` (contents are not read). `files:0:…` when the
/// folder cannot be listed.
pub fn data_digest(root: &Path) -> String {
    let mut files = Vec::new();
    list_files(root, root, &mut files);
    files.sort();
    let mut text = String::new();
    for (path, size) in &files {
        text.push_str(path);
        text.push('\t');
        text.push_str(&size.to_string());
        text.push('\n');
    }
    format!("files:{}:{:016x}", files.len(), fnv1a64(text.as_bytes()))
}

fn list_files(root: &Path, dir: &Path, out: &mut Vec<(String, u64)>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let path = e.path();
        let Ok(meta) = std::fs::metadata(&path) else {
            continue;
        };
        if meta.is_dir() {
            list_files(root, &path, out);
        } else if let Ok(rel) = path.strip_prefix(root) {
            let rel = rel
                .components()
                .map(|c| c.as_os_str().to_string_lossy())
                .collect::<Vec<_>>()
                .join("/");
            out.push((rel, meta.len()));
        }
    }
}

/// `t` in UTC as RFC 3339 with whole seconds, `2024-05-01T12:34:56Z` (times before 1970 are
/// written as 1970-01-01T00:00:00Z).
pub fn rfc3339(t: SystemTime) -> String {
    let secs = t.duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let days = i64::try_from(secs / 86_400).expect("fits");
    let rem = secs % 86_400;
    let (y, m, d) = civil_from_days(days);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// The proleptic Gregorian date of `days` since 1970-01-01 (H. Hinnant's `civil_from_days`).
fn civil_from_days(days: i64) -> (i64, u32, u32) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = u32::try_from(doy - (153 * mp + 2) / 5 + 1).expect("1..=31");
    let m = u32::try_from(if mp < 10 { mp + 3 } else { mp - 9 }).expect("1..=12");
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use super::*;

    #[test]
    fn rfc3339_formats_known_instants() {
        let at = |s| rfc3339(UNIX_EPOCH + Duration::from_secs(s));
        assert_eq!(at(0), "1970-01-01T00:00:00Z");
        assert_eq!(at(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(at(1_709_210_096), "2024-02-29T12:34:56Z");
        assert_eq!(at(4_102_444_799), "2099-12-31T23:59:59Z");
        assert_eq!(
            rfc3339(UNIX_EPOCH - Duration::from_secs(5)),
            "1970-01-01T00:00:00Z"
        );
    }

    #[test]
    fn fnv1a_matches_the_reference_vectors() {
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn cpu_model_reads_the_first_model_name() {
        let info = "processor\t: 0\nmodel name\t: AMD EPYC 9654 96-Core Processor\nflags\t: x\n\
                    processor\t: 1\nmodel name\t: other\n";
        assert_eq!(
            cpu_model(info).as_deref(),
            Some("AMD EPYC 9654 96-Core Processor")
        );
        assert_eq!(cpu_model("processor : 0\n"), None);
        let m = Machine::current();
        assert!(m.cores >= 1 && !m.os.is_empty());
    }

    #[test]
    fn the_data_digest_follows_names_and_sizes() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(dir.path().join("a/b")).unwrap();
        std::fs::write(dir.path().join("a/b/x.json"), b"12345").unwrap();
        std::fs::write(dir.path().join("y.npy"), b"1").unwrap();
        let d = data_digest(dir.path());
        assert!(d.starts_with("files:2:"), "{d}");
        assert_eq!(d, data_digest(dir.path()));
        std::fs::write(dir.path().join("y.npy"), b"12").unwrap();
        assert_ne!(d, data_digest(dir.path()));
    }

    #[test]
    fn sessions_append_and_a_killed_one_stays_open() {
        let dir = tempfile::tempdir().unwrap();
        let cfg = RunConfig::default();
        let prov = Provenance {
            data_checksum: Some("ithor-data:0123".into()),
            command_line: vec!["objnav".into(), "train".into()],
            compute: crate::compute::Compute::Cpu,
        };
        let start = |from, resumed| SessionStart {
            cfg: &cfg,
            data_root: dir.path(),
            provenance: &prov,
            worker_seeds: vec![1, 2],
            episodes_from: from,
            resumed,
        };
        assert_eq!(Manifest::load(dir.path()).unwrap(), None);
        let mut m = Manifest::default();
        m.begin(start(0, false));
        m.save(dir.path()).unwrap();
        // Killed here: the session has no end.
        let mut m = Manifest::load(dir.path()).unwrap().unwrap();
        assert_eq!(m.sessions.len(), 1);
        assert_eq!(m.sessions[0].ended, None);
        assert_eq!(m.ended, None);
        m.begin(start(2000, true));
        m.end(1.5, 3000, None);
        m.save(dir.path()).unwrap();
        let m = Manifest::load(dir.path()).unwrap().unwrap();
        assert_eq!(m.sessions.len(), 2);
        assert_eq!(m.sessions[0].ended, None);
        let s = &m.sessions[1];
        assert!(s.resumed && s.ended.is_some());
        assert_eq!((s.episodes_from, s.episodes_to), (2000, Some(3000)));
        assert_eq!(m.started, m.sessions[0].started);
        assert_eq!(m.data.checksum, "ithor-data:0123");
        assert_eq!(m.command_line, ["objnav", "train"]);
        assert_eq!(m.seeds.workers, [1, 2]);
        assert_eq!(s.device, crate::compute::Compute::Cpu);
        assert_eq!(
            toml::from_str::<RunConfig>(&m.config).unwrap(),
            RunConfig::default()
        );
        assert_eq!(m.objnav_version, OBJNAV_VERSION);
        assert!(!m.git_revision.is_empty());
        // Older or partial manifests read with defaults.
        let old: Manifest = serde_json::from_str(r#"{"sessions": [{"started": "x"}]}"#).unwrap();
        assert_eq!(old.sessions[0].episodes_to, None);
        assert_eq!(old.sessions[0].device, crate::compute::Compute::Cpu);
    }
}
