//! The shore's journal: its mission state in a small JSON file, rewritten atomically after
//! every change that matters, so that a restarted shore resumes the mission instead of planning
//! it again (`docs/protocol.md` §13).
//!
//! The core ([`crate::Shore`]) makes the contents ([`crate::Shore::journal`], emitted as
//! [`crate::Action::Journal`]) and resumes from them ([`crate::Shore::resume`]); this module
//! only names, reads, writes and sets aside the file.
//!
//! A journal belongs to one mission: its name and the [`mission_hash`] of the mission file's
//! bytes. [`Journal::check`] refuses any other, naming both files.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use shoal_msgs::{FleetId, MissionId, PathAssignment, VehicleId};

use crate::error::ShoreError;
use crate::mission::Mission;
use crate::shore::{Assign, Summary};

/// The `format` field of every journal.
pub const FORMAT: &str = "shoal-shore-journal";
/// The `version` field this build writes and reads.
pub const VERSION: u32 = 1;

/// One snapshot of the shore's mission state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Journal {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`VERSION`].
    pub version: u32,
    pub mission: MissionId,
    /// The mission file, as the shore was given it (for messages).
    pub mission_file: PathBuf,
    /// [`mission_hash`] of the mission file's bytes.
    pub mission_hash: String,
    pub fleet: FleetId,
    /// Fleet time of this snapshot, s.
    pub written_t_s: f64,
    /// Every MCAP file a session of this mission recorded to, oldest first.
    #[serde(default)]
    pub records: Vec<PathBuf>,
    /// Fleet time at which the mission was planned, s (`null`: still discovering).
    pub planned_t_s: Option<f64>,
    /// The common start epoch, s (`null`: still discovering).
    pub start_epoch_s: Option<f64>,
    /// The vehicles the mission was planned with.
    pub vehicles: Vec<JournalVehicle>,
    /// The summary, once the mission is over (a journal with one is never resumed).
    pub finished: Option<Summary>,
    /// Where it was read from (not written).
    #[serde(skip)]
    pub source: Option<PathBuf>,
}

/// One vehicle's part of the mission.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JournalVehicle {
    pub vehicle: VehicleId,
    /// Deconfliction delay, s.
    pub shift_s: f64,
    pub assign: Assign,
    pub attempts: u32,
    pub nacks: u32,
    /// It reported `done` after its path.
    pub done: bool,
    pub times_lost: u32,
    pub rejoins: u32,
    /// The last assignment sent.
    pub sent: Option<SentAssignment>,
    /// The acknowledged assignment in force.
    pub acked: Option<SentAssignment>,
    /// How much later than planned its path runs after operator pauses, s.
    #[serde(default)]
    pub lag_s: f64,
    /// Paused by the operator at this τ of its path, s.
    #[serde(default)]
    pub paused_tau_s: Option<f64>,
    /// Aborted by the operator.
    #[serde(default)]
    pub aborted: bool,
    /// Lost, its remaining lanes given to this spare.
    #[serde(default)]
    pub taken_over_by: Option<VehicleId>,
    /// A spare's path: the lanes it took over, planned again from these inputs on resume.
    #[serde(default)]
    pub takeover: Option<JournalTakeover>,
}

/// What a takeover was planned from ([`crate::Mission::take_over`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JournalTakeover {
    /// The lost vehicle.
    pub of: VehicleId,
    /// τ of its path when it was lost, s.
    pub tau_s: f64,
    /// Lanes left out at the start of what remained (the lost vehicle was last seen on them).
    #[serde(default)]
    pub skipped_lanes: usize,
    /// Where the spare was (north, east, down), m, and its heading, rad.
    pub from_ned_m: Option<[f64; 3]>,
    pub from_yaw_rad: Option<f64>,
}

/// A path assignment as the shore sent it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SentAssignment {
    /// The envelope's `boot` (the shore session that sent it) and `seq`.
    pub boot: u64,
    pub seq: u64,
    /// Fleet time it was sent, s.
    pub sent_t_s: f64,
    /// Fleet time its acceptance arrived, s.
    pub acked_t_s: Option<f64>,
    /// τ of the mission's path at the assignment's start epoch, s: 0 for the planned path,
    /// more for the rest of it from a later epoch.
    pub tau_offset_s: f64,
    pub assignment: PathAssignment,
}

/// FNV-1a (64 bits) of `bytes`, as `fnv1a64:<16 hex digits>`: tells an edited mission file
/// from the one a journal was written for (not a defence against forgery; the journal is the
/// shore's own file).
pub fn mission_hash(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("fnv1a64:{h:016x}")
}

/// The journal beside a recording: `<dir>/<record stem>.journal.json`.
pub fn default_path(record: &Path) -> PathBuf {
    let stem = record
        .file_stem()
        .map_or_else(|| "shore".into(), |s| s.to_string_lossy().into_owned());
    record.with_file_name(format!("{stem}.journal.json"))
}

/// `path` with `.n` before its extension: `shore-m.mcap` → `shore-m.1.mcap` (no extension:
/// `rec` → `rec.1`).
pub fn numbered(path: &Path, n: u32) -> PathBuf {
    let stem = path
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let name = match path.extension() {
        Some(ext) => format!("{stem}.{n}.{}", ext.to_string_lossy()),
        None => format!("{stem}.{n}"),
    };
    path.with_file_name(name)
}

/// How many numbered names [`numbered`] callers try before giving up.
pub const MAX_NUMBERED: u32 = 9999;

fn journal_err(file: &Path, message: impl Into<String>) -> ShoreError {
    ShoreError::Journal {
        file: file.to_path_buf(),
        message: message.into(),
    }
}

impl Journal {
    /// Reads `path`: `None` if there is no such file; an error naming it if it cannot be read
    /// or is not a journal this build reads.
    pub fn load(path: &Path) -> Result<Option<Self>, ShoreError> {
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(journal_err(path, format!("cannot read: {e}"))),
        };
        let mut j: Journal = serde_json::from_str(&text).map_err(|e| {
            journal_err(
                path,
                format!(
                    "not a shore journal ({e}; line {}, column {})",
                    e.line(),
                    e.column()
                ),
            )
        })?;
        if j.format != FORMAT || j.version != VERSION {
            return Err(journal_err(
                path,
                format!(
                    "format `{}` version {}; this shore reads `{FORMAT}` version {VERSION}",
                    j.format, j.version
                ),
            ));
        }
        j.source = Some(path.to_path_buf());
        Ok(Some(j))
    }

    /// Is this the journal of `mission`? Else an error naming the journal, the mission file it
    /// was written for and `mission`'s.
    pub fn check(&self, mission: &Mission) -> Result<(), ShoreError> {
        if self.mission == mission.id
            && self.mission_hash == mission.source_hash
            && self.fleet == mission.fleet
        {
            return Ok(());
        }
        let file = self.source.clone().unwrap_or_else(|| "journal".into());
        Err(journal_err(
            &file,
            format!(
                "is the journal of mission `{}` (fleet `{}`) from {} ({}), not of mission `{}` \
                 (fleet `{}`) from {} ({})",
                self.mission,
                self.fleet,
                self.mission_file.display(),
                self.mission_hash,
                mission.id,
                mission.fleet,
                mission.file.display(),
                mission.source_hash
            ),
        ))
    }

    /// Writes `path` atomically: a temporary file beside it, synced, then renamed over it (a
    /// reader sees the old journal or the new one, never a part).
    pub fn write(&self, path: &Path) -> Result<(), ShoreError> {
        let text = serde_json::to_vec_pretty(self)
            .map_err(|e| journal_err(path, format!("cannot encode: {e}")))?;
        let mut name = path.file_name().unwrap_or_default().to_os_string();
        name.push(".tmp");
        let tmp = path.with_file_name(name);
        let result = (|| {
            let mut f = std::fs::File::create(&tmp)?;
            f.write_all(&text)?;
            f.write_all(b"\n")?;
            f.sync_data()?;
            std::fs::rename(&tmp, path)
        })();
        result.map_err(|e| {
            journal_err(
                path,
                format!("cannot write (through {}): {e}", tmp.display()),
            )
        })
    }
}

/// Renames the journal `path` to the first free [`numbered`] name beside it (`m.journal.json`
/// → `m.journal.1.json`) and returns that name. Never replaces a file: the new name is made
/// with a hard link, then the old one removed.
pub fn set_aside(path: &Path) -> Result<PathBuf, ShoreError> {
    for n in 1..=MAX_NUMBERED {
        let aside = numbered(path, n);
        match std::fs::hard_link(path, &aside) {
            Ok(()) => {
                std::fs::remove_file(path).map_err(|e| {
                    journal_err(
                        path,
                        format!("linked to {} but cannot remove: {e}", aside.display()),
                    )
                })?;
                return Ok(aside);
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => {
                return Err(journal_err(
                    path,
                    format!("cannot set aside as {}: {e}", aside.display()),
                ));
            }
        }
    }
    Err(journal_err(
        path,
        format!(
            "no free name to set it aside ({} taken)",
            numbered(path, MAX_NUMBERED).display()
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_beside_the_recording() {
        assert_eq!(
            default_path(Path::new("out/shore-m.mcap")),
            Path::new("out/shore-m.journal.json")
        );
        assert_eq!(
            numbered(Path::new("out/shore-m.mcap"), 1),
            Path::new("out/shore-m.1.mcap")
        );
        assert_eq!(
            numbered(Path::new("a.b.mcap"), 12),
            Path::new("a.b.12.mcap")
        );
        assert_eq!(numbered(Path::new("rec"), 2), Path::new("rec.2"));
        assert_eq!(
            numbered(Path::new("d/m.journal.json"), 1),
            Path::new("d/m.journal.1.json")
        );
    }

    #[test]
    fn the_hash_is_fnv1a() {
        // The FNV-1a test vectors.
        assert_eq!(mission_hash(b""), "fnv1a64:cbf29ce484222325");
        assert_eq!(mission_hash(b"a"), "fnv1a64:af63dc4c8601ec8c");
        assert_ne!(mission_hash(b"x = 1\n"), mission_hash(b"x = 2\n"));
    }

    #[test]
    fn write_load_and_set_aside() {
        let dir = std::env::temp_dir().join(format!("shoal-journal-test-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("m.journal.json");
        assert_eq!(Journal::load(&path).unwrap(), None);
        let j = Journal {
            format: FORMAT.into(),
            version: VERSION,
            mission: MissionId::new("m").unwrap(),
            mission_file: "m.toml".into(),
            mission_hash: mission_hash(b"m"),
            fleet: FleetId::new("lab").unwrap(),
            written_t_s: 1.5,
            records: vec!["m.mcap".into()],
            planned_t_s: None,
            start_epoch_s: None,
            vehicles: Vec::new(),
            finished: None,
            source: None,
        };
        j.write(&path).unwrap();
        j.write(&path).unwrap();
        let back = Journal::load(&path).unwrap().unwrap();
        assert_eq!(back.source.as_deref(), Some(path.as_path()));
        assert_eq!(
            Journal {
                source: None,
                ..back
            },
            j
        );
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["m.journal.json"], "no temporary file left");

        std::fs::write(dir.join("m.journal.1.json"), "taken").unwrap();
        let aside = set_aside(&path).unwrap();
        assert_eq!(aside, dir.join("m.journal.2.json"));
        assert!(!path.exists());
        assert_eq!(
            std::fs::read_to_string(dir.join("m.journal.1.json")).unwrap(),
            "taken"
        );
        assert!(Journal::load(&aside).unwrap().is_some());

        std::fs::write(&path, "{\"format\": 3}").unwrap();
        let err = Journal::load(&path).unwrap_err().to_string();
        assert!(
            err.contains("m.journal.json") && err.contains("not a shore journal"),
            "{err}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
