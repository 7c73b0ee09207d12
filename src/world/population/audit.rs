//! The recount of walkers from the loaded patches alone ([`Population::audit`]).

use std::collections::HashMap;

use super::region::Population;

/// The result of [`Population::audit`]: the walkers recounted from the patches alone.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Audit {
    /// Trajectory instances present in a loaded patch that no walker walks.
    pub lost: u64,
    /// Walkers on an instance that is not present, or sharing an instance or an id.
    pub duplicated: u64,
    /// Instances present.
    pub present: u64,
}

impl Population {
    /// Recounts the walkers from the loaded patches alone and compares with the population:
    /// every present instance walked by exactly one walker, every walker on a present
    /// instance, ids unique.
    #[must_use]
    pub fn audit(&self) -> Audit {
        let mut present: HashMap<(u32, u32, i64), u32> = HashMap::new();
        let mut now = Vec::new();
        for &s in self.by_id.values() {
            self.present(s, self.time, &mut now);
            present.extend(now.iter().map(|&(k, lap)| ((s, k, lap), 0)));
        }
        let mut audit = Audit { present: present.len() as u64, ..Audit::default() };
        let mut ids = std::collections::HashSet::with_capacity(self.walkers.len());
        for w in &self.walkers {
            if !ids.insert(w.id) {
                audit.duplicated += 1;
            }
            match present.get_mut(&(w.slot, w.trajectory, w.lap)) {
                Some(n) => {
                    *n += 1;
                    if *n > 1 {
                        audit.duplicated += 1;
                    }
                }
                None => audit.duplicated += 1,
            }
        }
        audit.lost = present.values().filter(|&&n| n == 0).count() as u64;
        audit
    }
}
