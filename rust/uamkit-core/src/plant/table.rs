//! A read-only table of the arm's time-only sums ([`ArmSums`]) at the time points of one
//! run, shared (`Arc`) by the plants of runs with the same arm and time grid, so that
//! each of them skips the arm's kinematics and sums (`sim::batch`).
//!
//! The table is recorded by one run (an [`ArmRecorder`] attached to its plant keeps the
//! sums of every time point the plant evaluates) and looked up by exact time: a run that
//! asks for a time the table does not hold (another event, a longer run) computes the
//! sums itself, so a table can change the speed of a run but never its numbers.

use std::sync::{Arc, Mutex, PoisonError};

use super::mass::ArmSums;
use crate::arm::ArmConfig;

/// The arm's sums at increasing time points (s), looked up by exact time.
#[derive(Debug, Clone)]
pub struct ArmTable {
    arm: ArmConfig,
    times: Vec<f64>,
    sums: Vec<ArmSums>,
}

impl ArmTable {
    /// A table of the arm `arm` from `(time, sums)` pairs in any order; pairs at the same
    /// time (bit for bit) are kept once.
    fn new(arm: ArmConfig, mut entries: Vec<(f64, ArmSums)>) -> Self {
        entries.sort_by(|a, b| a.0.total_cmp(&b.0));
        entries.dedup_by(|a, b| a.0.to_bits() == b.0.to_bits());
        let (times, sums) = entries.into_iter().unzip();
        ArmTable { arm, times, sums }
    }

    /// The arm the table was recorded with.
    pub fn arm(&self) -> &ArmConfig {
        &self.arm
    }

    /// Number of time points.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// Whether the table holds no time point.
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// Memory held by the entries, bytes.
    pub fn bytes(&self) -> usize {
        self.times.capacity() * std::mem::size_of::<f64>()
            + self.sums.capacity() * std::mem::size_of::<ArmSums>()
    }

    /// The sums at time `t` (s, exact match), if held. `hint` is the index to try first
    /// (and is moved past the match): a run asks for increasing times, so the next time
    /// is almost always at or just after the last one found.
    #[inline]
    pub fn get(&self, t: f64, hint: &mut usize) -> Option<&ArmSums> {
        let bits = t.to_bits();
        for i in [*hint, hint.wrapping_add(1)] {
            if self.times.get(i).is_some_and(|x| x.to_bits() == bits) {
                *hint = i + 1;
                return Some(&self.sums[i]);
            }
        }
        let i = self.times.partition_point(|x| *x < t);
        if self.times.get(i).is_some_and(|x| x.to_bits() == bits) {
            *hint = i + 1;
            Some(&self.sums[i])
        } else {
            None
        }
    }
}

/// Collects the sums a plant computes (time, sums), to make an [`ArmTable`] of; made by
/// `Plant::record_arm_sums`. Clones share the same entries.
#[derive(Debug, Clone)]
pub struct ArmRecorder {
    arm: Arc<ArmConfig>,
    entries: Arc<Mutex<Vec<(f64, ArmSums)>>>,
}

impl ArmRecorder {
    /// An empty recorder for the arm `arm`.
    pub(crate) fn new(arm: ArmConfig) -> Self {
        ArmRecorder {
            arm: Arc::new(arm),
            entries: Arc::default(),
        }
    }

    /// Records the sums at time `t` (s).
    pub(crate) fn push(&self, t: f64, sums: &ArmSums) {
        self.entries
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .push((t, *sums));
    }

    /// The table of everything recorded so far (the recorder starts empty again).
    pub fn table(&self) -> ArmTable {
        let entries =
            std::mem::take(&mut *self.entries.lock().unwrap_or_else(PoisonError::into_inner));
        ArmTable::new((*self.arm).clone(), entries)
    }
}
