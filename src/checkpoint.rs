//! Restart checkpoints: everything a run needs to go on exactly as if it had not stopped.
//!
//! # File
//!
//! `<output stem>.ckpt` beside the output file (`out/run.h5` -> `out/run.ckpt`), written
//! atomically: to `<name>.ckpt.tmp` in the same folder, `fsync`ed, renamed over the old
//! checkpoint, and the folder `fsync`ed. A crash at any moment leaves either the old or
//! the new checkpoint.
//!
//! # Format (version 1, little-endian)
//!
//! ```text
//! header (40 bytes)
//!   magic           8 bytes  "FLEMCKPT"
//!   format_version  u32      1
//!   reserved        u32      0
//!   scenario_hash   u64      FNV-1a 64 of the resolved scenario text
//!   body_len        u64      bytes of the body
//!   body_crc32      u32      CRC-32 (IEEE) of the body
//!   reserved        u32      0
//! body: a fixed sequence of scalars (u64, f64 as its bits, u8) and arrays (a u64
//! element count, then the elements), in the order of `Checkpoint::encode`:
//!   run position    step, time, stage index, steps done in the stage, stage start
//!                   time, last unbalanced ratio of the stage, separation events, and
//!                   the report of the last step (`StepInfo`)
//!   model           element-node groups (u32), reference positions (f64 x 2)
//!   state           motion (x, v per group), sub-triangle stresses, point states,
//!                   plastic states, element-node forces, reactions
//!   contact         whether the solver had a contact stage, its history entries
//!   output          frames written, next frame time, step of the last frame, every
//!                   series path with its length
//!   monitors        separations, last sample of each, sample counts
//!   summaries       finished stages (name, steps, ratio, converged, wall s, end time)
//! ```
//!
//! A checkpoint is refused (with the reason) when its magic, version, length or checksum
//! is wrong, or when it was written for another scenario text or mesh.

use std::fs::File;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use flem_contact::HistoryEntry;
use flem_core::mohr_coulomb::PointState;
use flem_core::stage::{StageOutcome, StepInfo};
use flem_core::{Motion, State, StepReport};

use crate::monitor::MonitorsSnapshot;

/// First bytes of a checkpoint file.
pub const MAGIC: &[u8; 8] = b"FLEMCKPT";
/// Format version written and accepted.
pub const FORMAT_VERSION: u32 = 1;
const HEADER_LEN: usize = 40;

/// The checkpoint path of an output file: `<stem>.ckpt` beside it.
pub fn checkpoint_path(output: &Path) -> PathBuf {
    output.with_extension("ckpt")
}

/// FNV-1a, 64 bits (the scenario text's fingerprint).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// A finished stage, as the run summary reports it.
#[derive(Debug, Clone, PartialEq)]
pub struct StageRecord {
    /// Stage name.
    pub name: String,
    /// Its outcome.
    pub outcome: StageOutcome,
    /// Wall time [s].
    pub seconds: f64,
    /// Simulated time at its end [s].
    pub end_time: f64,
    /// Whether it was an equilibrium stage.
    pub equilibrium: bool,
}

/// Everything saved in a checkpoint.
#[derive(Debug, Clone)]
pub struct Checkpoint {
    /// Stage the run is in.
    pub stage: u64,
    /// Steps of that stage taken.
    pub steps_done: u64,
    /// Time at the start of that stage [s].
    pub stage_start_time: f64,
    /// Last unbalanced-force ratio measured in that stage (infinity: none yet).
    pub stage_ratio: f64,
    /// Separation events since the start of the run (length of `/separation/*`).
    pub separation_events: u64,
    /// Report of the last step.
    pub last_info: Option<StepInfo>,
    /// `model.nodes.group`.
    pub group: Vec<u32>,
    /// `model.nodes.reference` (changed by `reset_displacement`).
    pub reference: Vec<[f64; 2]>,
    /// The state.
    pub state: State,
    /// The contact history, when the solver had a contact stage.
    pub contact_history: Option<Vec<HistoryEntry>>,
    /// Frames committed to the output.
    pub frames: u64,
    /// Time of the next regular frame (time intervals).
    pub next_frame_time: f64,
    /// Step of the last frame written.
    pub last_frame_step: Option<u64>,
    /// Every series of the output with its length at the checkpoint.
    pub series: Vec<(String, u64)>,
    /// Monitor sampling state.
    pub monitors: MonitorsSnapshot,
    /// Stages finished before `stage`.
    pub finished: Vec<StageRecord>,
}

/// Why a checkpoint cannot be read or used.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CheckpointError(pub String);

impl std::fmt::Display for CheckpointError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for CheckpointError {}

#[derive(Default)]
struct Enc(Vec<u8>);

impl Enc {
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    fn len(&mut self, n: usize) {
        self.u64(n as u64);
    }
    fn f64s(&mut self, v: impl ExactSizeIterator<Item = f64>) {
        self.len(v.len());
        for x in v {
            self.f64(x);
        }
    }
    fn u32s(&mut self, v: &[u32]) {
        self.len(v.len());
        for &x in v {
            self.0.extend_from_slice(&x.to_le_bytes());
        }
    }
    fn bytes(&mut self, v: &[u8]) {
        self.len(v.len());
        self.0.extend_from_slice(v);
    }
    fn opt_u64(&mut self, v: Option<u64>) {
        self.u8(u8::from(v.is_some()));
        self.u64(v.unwrap_or(0));
    }
}

struct Dec<'a> {
    b: &'a [u8],
    at: usize,
}

impl Dec<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], CheckpointError> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&e| e <= self.b.len())
            .ok_or_else(|| CheckpointError("the checkpoint body ends early".into()))?;
        let s = &self.b[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u64(&mut self) -> Result<u64, CheckpointError> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().unwrap_or([0; 8]),
        ))
    }
    fn f64(&mut self) -> Result<f64, CheckpointError> {
        Ok(f64::from_bits(self.u64()?))
    }
    fn u8(&mut self) -> Result<u8, CheckpointError> {
        Ok(self.take(1)?[0])
    }
    fn len(&mut self, elem: usize) -> Result<usize, CheckpointError> {
        let n = self.u64()? as usize;
        if n.saturating_mul(elem) > self.b.len() - self.at {
            return Err(CheckpointError(format!(
                "an array of {n} entries does not fit in the checkpoint"
            )));
        }
        Ok(n)
    }
    fn f64s(&mut self) -> Result<Vec<f64>, CheckpointError> {
        let n = self.len(8)?;
        (0..n).map(|_| self.f64()).collect()
    }
    fn u32s(&mut self) -> Result<Vec<u32>, CheckpointError> {
        let n = self.len(4)?;
        let s = self.take(4 * n)?;
        Ok(s.chunks_exact(4)
            .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect())
    }
    fn bytes(&mut self) -> Result<Vec<u8>, CheckpointError> {
        let n = self.len(1)?;
        Ok(self.take(n)?.to_vec())
    }
    fn string(&mut self) -> Result<String, CheckpointError> {
        String::from_utf8(self.bytes()?)
            .map_err(|_| CheckpointError("a name in the checkpoint is not UTF-8".into()))
    }
    fn opt_u64(&mut self) -> Result<Option<u64>, CheckpointError> {
        let some = self.u8()? != 0;
        let v = self.u64()?;
        Ok(some.then_some(v))
    }
}

fn rows<const N: usize>(v: &[f64], what: &str) -> Result<Vec<[f64; N]>, CheckpointError> {
    if !v.len().is_multiple_of(N) {
        return Err(CheckpointError(format!(
            "{what}: {} values, not a multiple of {N}",
            v.len()
        )));
    }
    Ok(v.chunks_exact(N)
        .map(|c| std::array::from_fn(|i| c[i]))
        .collect())
}

fn encode_outcome(e: &mut Enc, o: &StageOutcome) {
    e.u64(o.steps);
    e.f64(o.unbalanced_ratio);
    e.u8(u8::from(o.converged));
    e.u8(u8::from(o.stopped));
}

fn decode_outcome(d: &mut Dec<'_>) -> Result<StageOutcome, CheckpointError> {
    Ok(StageOutcome {
        steps: d.u64()?,
        unbalanced_ratio: d.f64()?,
        converged: d.u8()? != 0,
        stopped: d.u8()? != 0,
    })
}

impl Checkpoint {
    /// The body bytes (see the module docs).
    fn encode(&self) -> Vec<u8> {
        let mut e = Enc::default();
        let s = &self.state;
        e.u64(s.step);
        e.f64(s.time);
        e.u64(self.stage);
        e.u64(self.steps_done);
        e.f64(self.stage_start_time);
        e.f64(self.stage_ratio);
        e.u64(self.separation_events);
        e.u8(u8::from(self.last_info.is_some()));
        let info = self.last_info.unwrap_or(StepInfo {
            stage: 0,
            stage_step: 0,
            report: StepReport::default(),
            ratio_checked: false,
            stage_steps_planned: 0,
            contacts: 0,
        });
        e.u64(info.stage as u64);
        e.u64(info.stage_step);
        e.f64(info.report.max_unbalanced);
        e.f64(info.report.mean_applied);
        e.f64(info.report.unbalanced_ratio);
        e.f64(info.report.kinetic_energy);
        e.u8(u8::from(info.ratio_checked));
        e.u64(info.stage_steps_planned);
        e.u64(info.contacts as u64);

        e.u32s(&self.group);
        e.f64s(
            self.reference
                .iter()
                .flatten()
                .copied()
                .collect::<Vec<_>>()
                .into_iter(),
        );

        e.f64s(
            s.motion
                .iter()
                .flat_map(|m| [m.x[0], m.x[1], m.v[0], m.v[1]])
                .collect::<Vec<_>>()
                .into_iter(),
        );
        e.f64s(
            s.stress
                .iter()
                .flatten()
                .flatten()
                .copied()
                .collect::<Vec<_>>()
                .into_iter(),
        );
        e.f64s(
            s.points
                .iter()
                .flatten()
                .flat_map(|p| [p.plastic_shear_strain, p.plastic_tensile_strain])
                .collect::<Vec<_>>()
                .into_iter(),
        );
        let yielded: Vec<u8> = s
            .points
            .iter()
            .flatten()
            .map(|p| u8::from(p.yielded))
            .collect();
        e.bytes(&yielded);
        e.bytes(s.plastic.as_flattened());
        e.f64s(
            s.force
                .iter()
                .flatten()
                .copied()
                .collect::<Vec<_>>()
                .into_iter(),
        );
        e.f64s(
            s.reaction
                .iter()
                .flatten()
                .copied()
                .collect::<Vec<_>>()
                .into_iter(),
        );

        e.u8(u8::from(self.contact_history.is_some()));
        let history = self.contact_history.as_deref().unwrap_or(&[]);
        e.len(history.len());
        for h in history {
            e.u64(u64::from(h.node));
            e.u64(u64::from(h.element));
            e.u8(h.local);
            e.f64(h.normal_force);
            e.f64(h.shear_force);
        }

        e.u64(self.frames);
        e.f64(self.next_frame_time);
        e.opt_u64(self.last_frame_step);
        e.len(self.series.len());
        for (p, n) in &self.series {
            e.bytes(p.as_bytes());
            e.u64(*n);
        }

        let m = &self.monitors;
        e.u64(m.separations);
        e.len(m.last.len());
        for l in &m.last {
            e.opt_u64(l.map(|(s, _)| s));
            e.u8(u8::from(l.is_some_and(|(_, after)| after)));
        }
        e.len(m.samples.len());
        for &n in &m.samples {
            e.u64(n);
        }

        e.len(self.finished.len());
        for r in &self.finished {
            e.bytes(r.name.as_bytes());
            encode_outcome(&mut e, &r.outcome);
            e.f64(r.seconds);
            e.f64(r.end_time);
            e.u8(u8::from(r.equilibrium));
        }
        e.0
    }

    fn decode(body: &[u8]) -> Result<Checkpoint, CheckpointError> {
        let mut d = Dec { b: body, at: 0 };
        let step = d.u64()?;
        let time = d.f64()?;
        let stage = d.u64()?;
        let steps_done = d.u64()?;
        let stage_start_time = d.f64()?;
        let stage_ratio = d.f64()?;
        let separation_events = d.u64()?;
        let has_info = d.u8()? != 0;
        let info = StepInfo {
            stage: d.u64()? as usize,
            stage_step: d.u64()?,
            report: StepReport {
                max_unbalanced: d.f64()?,
                mean_applied: d.f64()?,
                unbalanced_ratio: d.f64()?,
                kinetic_energy: d.f64()?,
            },
            ratio_checked: d.u8()? != 0,
            stage_steps_planned: d.u64()?,
            contacts: d.u64()? as usize,
        };

        let group = d.u32s()?;
        let reference = rows::<2>(&d.f64s()?, "reference positions")?;
        let motion = rows::<4>(&d.f64s()?, "motion")?
            .into_iter()
            .map(|r| Motion {
                x: [r[0], r[1]],
                v: [r[2], r[3]],
            })
            .collect();
        let stress = rows::<16>(&d.f64s()?, "stress")?
            .into_iter()
            .map(|r| std::array::from_fn(|t| std::array::from_fn(|c| r[4 * t + c])))
            .collect();
        let strains = rows::<8>(&d.f64s()?, "point states")?;
        let yielded = d.bytes()?;
        if yielded.len() != 4 * strains.len() {
            return Err(CheckpointError("point states of different lengths".into()));
        }
        let points = strains
            .iter()
            .enumerate()
            .map(|(e, r)| {
                std::array::from_fn(|t| PointState {
                    plastic_shear_strain: r[2 * t],
                    plastic_tensile_strain: r[2 * t + 1],
                    yielded: yielded[4 * e + t] != 0,
                })
            })
            .collect();
        let plastic_flat = d.bytes()?;
        if !plastic_flat.len().is_multiple_of(4) {
            return Err(CheckpointError("plastic states of odd length".into()));
        }
        let plastic = plastic_flat
            .chunks_exact(4)
            .map(|c| [c[0], c[1], c[2], c[3]])
            .collect();
        let force = rows::<2>(&d.f64s()?, "forces")?;
        let reaction = rows::<2>(&d.f64s()?, "reactions")?;
        let state = State {
            motion,
            stress,
            points,
            plastic,
            force,
            reaction,
            time,
            step,
        };

        let has_contact = d.u8()? != 0;
        let n = d.len(33)?;
        let mut history = Vec::with_capacity(n);
        for _ in 0..n {
            history.push(HistoryEntry {
                node: d.u64()? as u32,
                element: d.u64()? as u32,
                local: d.u8()?,
                normal_force: d.f64()?,
                shear_force: d.f64()?,
            });
        }

        let frames = d.u64()?;
        let next_frame_time = d.f64()?;
        let last_frame_step = d.opt_u64()?;
        let n = d.len(16)?;
        let mut series = Vec::with_capacity(n);
        for _ in 0..n {
            let p = d.string()?;
            series.push((p, d.u64()?));
        }

        let separations = d.u64()?;
        let n = d.len(10)?;
        let mut last = Vec::with_capacity(n);
        for _ in 0..n {
            let s = d.opt_u64()?;
            let after = d.u8()? != 0;
            last.push(s.map(|s| (s, after)));
        }
        let n = d.len(8)?;
        let samples = (0..n).map(|_| d.u64()).collect::<Result<Vec<_>, _>>()?;

        let n = d.len(8)?;
        let mut finished = Vec::with_capacity(n);
        for _ in 0..n {
            finished.push(StageRecord {
                name: d.string()?,
                outcome: decode_outcome(&mut d)?,
                seconds: d.f64()?,
                end_time: d.f64()?,
                equilibrium: d.u8()? != 0,
            });
        }
        if d.at != body.len() {
            return Err(CheckpointError(format!(
                "{} bytes left over at the end of the checkpoint body",
                body.len() - d.at
            )));
        }
        Ok(Checkpoint {
            stage,
            steps_done,
            stage_start_time,
            stage_ratio,
            separation_events,
            last_info: has_info.then_some(info),
            group,
            reference,
            state,
            contact_history: has_contact.then_some(history),
            frames,
            next_frame_time,
            last_frame_step,
            series,
            monitors: MonitorsSnapshot {
                separations,
                last,
                samples,
            },
            finished,
        })
    }

    /// Writes the checkpoint to `path` atomically (temporary file in the same folder,
    /// `fsync`, rename, `fsync` of the folder).
    ///
    /// # Errors
    /// Any I/O error, with the path it concerns.
    pub fn write(&self, path: &Path, scenario_hash: u64) -> Result<(), String> {
        let body = self.encode();
        let mut header = Vec::with_capacity(HEADER_LEN);
        header.extend_from_slice(MAGIC);
        header.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        header.extend_from_slice(&0u32.to_le_bytes());
        header.extend_from_slice(&scenario_hash.to_le_bytes());
        header.extend_from_slice(&(body.len() as u64).to_le_bytes());
        header.extend_from_slice(&crc32fast::hash(&body).to_le_bytes());
        header.extend_from_slice(&0u32.to_le_bytes());
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(".tmp");
        let tmp = PathBuf::from(tmp);
        let write = || -> std::io::Result<()> {
            let mut f = File::create(&tmp)?;
            f.write_all(&header)?;
            f.write_all(&body)?;
            f.sync_all()
        };
        if let Err(e) = write() {
            let _ = std::fs::remove_file(&tmp);
            return Err(format!("cannot write {}: {e}", tmp.display()));
        }
        if let Err(e) = std::fs::rename(&tmp, path) {
            let _ = std::fs::remove_file(&tmp);
            return Err(format!(
                "cannot rename {} to {}: {e}",
                tmp.display(),
                path.display()
            ));
        }
        // The rename is durable once the folder is on disk (best effort: not every
        // platform can open a folder).
        let folder = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        if let Ok(dir) = File::open(folder) {
            let _ = dir.sync_all();
        }
        Ok(())
    }

    /// Reads a checkpoint and checks that it belongs to the scenario text whose hash
    /// is `scenario_hash`.
    ///
    /// # Errors
    /// Unreadable file, wrong magic, version, length or checksum, another scenario.
    pub fn read(path: &Path, scenario_hash: u64) -> Result<Checkpoint, CheckpointError> {
        let bytes = std::fs::read(path)
            .map_err(|e| CheckpointError(format!("cannot read {}: {e}", path.display())))?;
        let fail = |m: String| CheckpointError(format!("{}: {m}", path.display()));
        if bytes.len() < HEADER_LEN || &bytes[..8] != MAGIC {
            return Err(fail("not a flem checkpoint (no FLEMCKPT header)".into()));
        }
        let u32_at = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().unwrap_or([0; 4]));
        let u64_at = |i: usize| u64::from_le_bytes(bytes[i..i + 8].try_into().unwrap_or([0; 8]));
        let version = u32_at(8);
        if version != FORMAT_VERSION {
            return Err(fail(format!(
                "checkpoint format version {version}; this flem reads version {FORMAT_VERSION}"
            )));
        }
        let hash = u64_at(16);
        let body_len = u64_at(24) as usize;
        let crc = u32_at(32);
        if bytes.len() - HEADER_LEN != body_len {
            return Err(fail(format!(
                "the file is {} bytes, the header says {} (truncated?)",
                bytes.len(),
                body_len + HEADER_LEN
            )));
        }
        let body = &bytes[HEADER_LEN..];
        if crc32fast::hash(body) != crc {
            return Err(fail("checksum mismatch: the checkpoint is damaged".into()));
        }
        if hash != scenario_hash {
            return Err(fail(
                "it was written for a different scenario text; restart with the very \
                 scenario file the run was started with (unchanged)"
                    .into(),
            ));
        }
        Checkpoint::decode(body).map_err(|e| fail(e.0))
    }
}
