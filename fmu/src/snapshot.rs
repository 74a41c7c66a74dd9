//! The serialized FMU state: a versioned little-endian byte format.
//!
//! ```text
//! magic    8 bytes  "UAMKFMUS"
//! version  u32      FORMAT_VERSION
//! model    u32      1 = plant, 2 = controller, 3 = trivial, 4 = reference
//! table    u64      hash of the model's variable table (= the token's first half)
//! length   u64      number of body bytes
//! body              phase u8, time f64, start f64, stop flag u8, stop f64,
//!                   terminated u8, last_ok f64, last_step u8, n u64, n × value f64,
//!                   run tag u8 (0 none, 1 plant: NX = 19 × f64 (X, V, q, Ω, θ, θ̇), 2 controller: kind u8
//!                   (1 proposed, 2 baseline, 3 se3, 4 pid),
//!                   next_tick u64, CTRL_OUTPUTS = 19 × f64 outputs, m u64, m × f64 state,
//!                   k u64, k × f64 arm-controller state,
//!                   3 trivial: 12 × f64, 4 reference: nothing)
//! checksum u64      FNV-1a of everything before it
//! ```
//! A state is rejected with a clear message when any part does not fit.

use std::ffi::c_void;

use crate::instance::{Instance, Phase, Run, Status, SENSING_STATE};
use crate::model::{CTRL_OUTPUTS, TRIVIAL_OUTPUTS};
use crate::vars::{fnv1a, ModelKind, NX};

/// Magic bytes at the start of every serialized state.
pub const MAGIC: &[u8; 8] = b"UAMKFMUS";
/// Version of the byte format.
pub const FORMAT_VERSION: u32 = 2;
const HEADER: usize = 8 + 4 + 4 + 8 + 8;
const SEED: u64 = 0xcbf2_9ce4_8422_2325;

/// The model part of a decoded state.
#[derive(Debug, Clone, PartialEq)]
pub enum RunState {
    /// Not initialized.
    None,
    /// Plant state vector.
    Plant([f64; NX]),
    /// Controller cursor, outputs and internal state.
    Ctrl(CtrlState),
    /// Trivial-model state (= outputs).
    Trivial([f64; TRIVIAL_OUTPUTS]),
    /// The reference model (stateless: its outputs are a function of time).
    Reference,
}

/// The controller model's part of a state, in the order of the byte format.
#[derive(Debug, Clone, PartialEq)]
pub struct CtrlState {
    /// Controller kind (the `controller` parameter: 1 proposed, 2 baseline, 3 se3,
    /// 4 pid).
    pub kind: u8,
    /// Next inner tick.
    pub next_tick: u64,
    /// Outputs.
    pub out: [f64; CTRL_OUTPUTS],
    /// Internal state.
    pub ctrl: Vec<f64>,
    /// The arm controller's internal state (empty without one).
    pub arm: Vec<f64>,
}

/// A decoded state.
#[derive(Debug, Clone, PartialEq)]
pub struct Decoded {
    /// Life-cycle state.
    pub phase: Phase,
    /// Time, s.
    pub time: f64,
    /// Start time, s.
    pub start_time: f64,
    /// Stop time, s.
    pub stop_time: Option<f64>,
    /// Early-termination flag.
    pub terminated_early: bool,
    /// Last successful time, s.
    pub last_ok: f64,
    /// Last doStep status.
    pub last_step: Status,
    /// Values.
    pub values: Vec<f64>,
    /// Model state.
    pub run: RunState,
}

fn put_f64(out: &mut Vec<u8>, x: f64) {
    out.extend_from_slice(&x.to_le_bytes());
}
fn put_u64(out: &mut Vec<u8>, x: u64) {
    out.extend_from_slice(&x.to_le_bytes());
}
/// Values in order, without their count (read back by [`Reader::f64s`] and
/// [`Reader::f64_array`]).
fn put_f64s(out: &mut Vec<u8>, xs: &[f64]) {
    for x in xs {
        put_f64(out, *x);
    }
}
/// A length-prefixed internal state (read back by [`Reader::state`]).
fn put_state(out: &mut Vec<u8>, s: &[f64]) {
    put_u64(out, s.len() as u64);
    put_f64s(out, s);
}

/// Serializes the instance.
pub fn write(inst: &Instance) -> Vec<u8> {
    let mut body = Vec::with_capacity(64 + 8 * inst.values.len());
    body.push(inst.phase.code());
    put_f64(&mut body, inst.time);
    put_f64(&mut body, inst.start_time);
    body.push(u8::from(inst.stop_time.is_some()));
    put_f64(&mut body, inst.stop_time.unwrap_or(0.0));
    body.push(u8::from(inst.terminated_early));
    put_f64(&mut body, inst.last_ok);
    body.push(inst.last_step as u8);
    put_u64(&mut body, inst.values.len() as u64);
    put_f64s(&mut body, &inst.values);
    match &inst.run {
        Run::None => body.push(0),
        Run::Plant(p) => {
            body.push(1);
            put_f64s(&mut body, &p.state_vector());
        }
        Run::Ctrl(c) => {
            body.push(2);
            body.push(c.core.ctrl.code());
            put_u64(&mut body, c.core.next_tick);
            put_f64s(&mut body, &c.core.out);
            put_state(&mut body, &c.core.ctrl.internal_state());
            put_state(&mut body, &c.core.arm_state());
        }
        Run::Trivial(m) => {
            body.push(3);
            put_f64s(&mut body, &m.y);
        }
        Run::Reference(_) => body.push(4),
    }
    let mut out = Vec::with_capacity(HEADER + body.len() + 8);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&inst.kind.code().to_le_bytes());
    put_u64(&mut out, inst.table().hash);
    put_u64(&mut out, body.len() as u64);
    out.extend_from_slice(&body);
    let sum = fnv1a(SEED, &out);
    put_u64(&mut out, sum);
    out
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], String> {
        let end = self.at.checked_add(n).filter(|e| *e <= self.bytes.len());
        let end = end.ok_or_else(|| "the state is truncated".to_string())?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }
    fn u64(&mut self) -> Result<u64, String> {
        let b = self.take(8)?;
        Ok(u64::from_le_bytes(b.try_into().expect("8 bytes")))
    }
    fn f64(&mut self) -> Result<f64, String> {
        Ok(f64::from_bits(self.u64()?))
    }
    fn f64s(&mut self, n: usize) -> Result<Vec<f64>, String> {
        (0..n).map(|_| self.f64()).collect()
    }
    /// `N` values (a fixed-size part of the format).
    fn f64_array<const N: usize>(&mut self) -> Result<[f64; N], String> {
        let mut out = [0.0; N];
        for v in &mut out {
            *v = self.f64()?;
        }
        Ok(out)
    }
    /// A [`put_state`] of at most 64 values; `what` names it in the error.
    fn state(&mut self, what: &str) -> Result<Vec<f64>, String> {
        let n = self.u64()? as usize;
        if n > 64 {
            return Err(format!("implausible {what} state length {n}"));
        }
        self.f64s(n)
    }
}

/// Decodes and checks a state for a `kind` instance.
pub fn read(kind: ModelKind, bytes: &[u8]) -> Result<Decoded, String> {
    if bytes.len() < HEADER + 8 {
        return Err(format!(
            "{} bytes is too short for a uamkit FMU state (at least {})",
            bytes.len(),
            HEADER + 8
        ));
    }
    if &bytes[..8] != MAGIC {
        return Err("not a uamkit FMU state (wrong magic bytes)".into());
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if version != FORMAT_VERSION {
        return Err(format!(
            "unsupported state format version {version} (this FMU reads version {FORMAT_VERSION})"
        ));
    }
    let model = u32::from_le_bytes(bytes[12..16].try_into().expect("4 bytes"));
    if model != kind.code() {
        return Err(format!(
            "the state belongs to model code {model}, this instance runs the {} model (code {})",
            kind.name(),
            kind.code()
        ));
    }
    let hash = u64::from_le_bytes(bytes[16..24].try_into().expect("8 bytes"));
    if hash != kind.table().hash {
        return Err("the state was written by an FMU with a different variable table".into());
    }
    let len = u64::from_le_bytes(bytes[24..32].try_into().expect("8 bytes"));
    if len != (bytes.len() - HEADER - 8) as u64 {
        return Err(format!(
            "the state's length field ({len}) does not match its size ({} body bytes)",
            bytes.len() - HEADER - 8
        ));
    }
    let (data, sum) = bytes.split_at(bytes.len() - 8);
    if fnv1a(SEED, data) != u64::from_le_bytes(sum.try_into().expect("8 bytes")) {
        return Err("the state's checksum does not match (corrupted bytes)".into());
    }
    let mut r = Reader {
        bytes: &data[HEADER..],
        at: 0,
    };
    let phase = Phase::from_code(r.u8()?).ok_or("unknown life-cycle state code")?;
    let time = r.f64()?;
    let start_time = r.f64()?;
    let has_stop = r.u8()? != 0;
    let stop = r.f64()?;
    let terminated_early = r.u8()? != 0;
    let last_ok = r.f64()?;
    let last_step = match r.u8()? {
        0 => Status::Ok,
        1 => Status::Warning,
        2 => Status::Discard,
        3 => Status::Error,
        _ => return Err("unknown status code".into()),
    };
    let n = r.u64()? as usize;
    if n != kind.table().vars.len() {
        return Err(format!(
            "the state holds {n} values, the model has {}",
            kind.table().vars.len()
        ));
    }
    let values = r.f64s(n)?;
    let run = match r.u8()? {
        0 => RunState::None,
        1 if kind == ModelKind::Plant => RunState::Plant(r.f64_array()?),
        // The fields are read in the order written.
        2 if kind == ModelKind::Controller => RunState::Ctrl(CtrlState {
            kind: r.u8()?,
            next_tick: r.u64()?,
            out: r.f64_array()?,
            ctrl: r.state("controller")?,
            arm: r.state("arm-controller")?,
        }),
        3 if kind == ModelKind::Trivial => RunState::Trivial(r.f64_array()?),
        4 if kind == ModelKind::Reference => RunState::Reference,
        t => return Err(format!("unknown model-state tag {t}")),
    };
    if r.at != r.bytes.len() {
        return Err("trailing bytes after the state".into());
    }
    let fits = match phase {
        Phase::Instantiated | Phase::Initialization => run == RunState::None,
        Phase::Step | Phase::StepFailed | Phase::Terminated => run != RunState::None,
        // Model Exchange: only the plant.
        Phase::Event | Phase::Continuous => matches!(run, RunState::Plant(_)),
        Phase::Error => true,
    };
    if !fits {
        return Err("the model state does not fit the life-cycle state".into());
    }
    Ok(Decoded {
        phase,
        time,
        start_time,
        stop_time: has_stop.then_some(stop),
        terminated_early,
        last_ok,
        last_step,
        values,
        run,
    })
}

/// Saving and restoring an instance's state (the FMI `Get/SetFMUstate` and serialization
/// calls): the instance knows nothing of the byte format.
impl Instance {
    /// Serializes the whole instance state.
    pub fn serialize(&self) -> Vec<u8> {
        write(self)
    }

    /// Restores a serialized state (checked completely before anything changes).
    pub fn restore(&mut self, bytes: &[u8]) -> Result<(), String> {
        let s = read(self.kind, bytes)?;
        let mut run = match s.run {
            RunState::None => Run::None,
            _ => {
                let saved = std::mem::replace(&mut self.values, s.values.clone());
                let start = std::mem::replace(&mut self.start_time, s.start_time);
                let stop = std::mem::replace(&mut self.stop_time, s.stop_time);
                let built = self.build_run();
                self.values = saved;
                self.start_time = start;
                self.stop_time = stop;
                built.map_err(|e| format!("the state's parameters are invalid: {e}"))?
            }
        };
        if let Run::Plant(p) = &run {
            if p.sensing() {
                return Err(format!(
                    "the state's parameters have sensing on: {SENSING_STATE}"
                ));
            }
        }
        match (&mut run, &s.run) {
            (Run::None, RunState::None) => {}
            (Run::Plant(p), RunState::Plant(y)) => {
                p.set_state_vector(y, s.time)
                    .map_err(|e| format!("the saved state does not fit: {e}"))?;
                p.set_reading(s.time, &s.values);
            }
            (Run::Trivial(m), RunState::Trivial(y)) => m.y = *y,
            // Stateless: the saved outputs are those at the saved time.
            (Run::Reference(_), RunState::Reference) => {}
            (Run::Ctrl(c), RunState::Ctrl(saved)) => {
                if saved.kind != c.core.ctrl.code() {
                    return Err("the controller state does not fit the controller type".into());
                }
                c.core
                    .ctrl
                    .set_internal_state(&saved.ctrl)
                    .map_err(|e| format!("the controller state does not fit: {e}"))?;
                c.core
                    .set_arm_state(&saved.arm)
                    .map_err(|e| format!("the arm-controller state does not fit: {e}"))?;
                c.core.next_tick = saved.next_tick;
                c.core.out = saved.out;
            }
            _ => return Err("the model state does not fit the model".into()),
        }
        let me_phase = matches!(s.phase, Phase::Event | Phase::Continuous);
        let cs_phase = matches!(s.phase, Phase::Step | Phase::StepFailed);
        if (self.me && cs_phase) || (!self.me && me_phase) {
            return Err(format!(
                "the state was saved by an instance of the other interface (it is in state {}; \
                 this instance is {})",
                s.phase.name(self.fmi3),
                if self.me {
                    "Model Exchange"
                } else {
                    "Co-Simulation"
                }
            ));
        }
        if let Run::Plant(p) = &mut run {
            p.me_sync(s.time);
            if self.me {
                p.me_choose_saturation(&s.values);
            }
        }
        self.phase = s.phase;
        self.time = s.time;
        self.start_time = s.start_time;
        self.stop_time = s.stop_time;
        self.terminated_early = s.terminated_early;
        self.last_ok = s.last_ok;
        self.last_step = s.last_step;
        self.values = s.values;
        self.run = run;
        self.fresh = crate::instance::Fresh::All;
        Ok(())
    }

    /// A new FMU state from serialized bytes (validated first).
    pub fn import_state(&mut self, fname: &str, bytes: &[u8]) -> Result<*mut c_void, Status> {
        if let Err(e) = read(self.kind, bytes) {
            return Err(self.error(&format!("{fname}: rejected: {e}")));
        }
        Ok(self.store_state(bytes))
    }
}
