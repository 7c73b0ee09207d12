use serde::{Deserialize, Serialize};

use crate::limits::WalkerLimits;

/// Most solver passes an attempt may take ([`GenerationConfig::passes`]); the avoidance has
/// one setting for each.
pub const MAX_PASSES: u32 = 5;

/// What a configuration stored without `passes` was made with.
fn one_pass() -> u32 {
    1
}

/// Settings of patch generation. `Default` is what libraries are baked with.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GenerationConfig {
    /// Walker radius, speed and acceleration limits the trajectories are made and verified
    /// with; stored in the patch.
    pub limits: WalkerLimits,
    /// Phase-grid step h, seconds (rounded so that it divides the period). Default 0.1 s.
    pub step: f64,
    /// Cap on collision-avoidance iterations per solver pass. Default 60.
    pub max_iterations: u32,
    /// Solver passes an attempt may take, 1..=[`MAX_PASSES`] (default all): each from the
    /// same initial chains, the first with the settings above, the later ones with others
    /// (no margin, wider pushes) for what the first stalled on. Libraries written before
    /// this setting existed read as 1, which is how they were baked.
    #[serde(default = "one_pass")]
    pub passes: u32,
    /// Extra distance the solver keeps beyond contact, metres. Default 0.03 (measured: 0.05
    /// rejected about twice as many draws, 0.02 no fewer).
    pub clearance_margin: f32,
    /// Shortest time a crossing is held on the edge normal inside the patch, s. Default 0.2.
    pub crossing_hold: f64,
    /// Attempts (new pairings) before giving up with a typed error. Default 8 (measured on
    /// 200 inputs per template: with 4, 1.5 % of street, 2.5 % of street_dense and 4.5 % of
    /// building draws failed every pairing; with 8, at most 1 % of any template, medians
    /// unchanged, p99 up by about a third).
    pub attempts: u32,
    /// Stiffness of springs that pull each chain back toward its initial layout (0..1).
    /// Default 0: measured, they fight the (already smooth) pushes and slow convergence.
    pub smoothing: f32,
}

impl Default for GenerationConfig {
    fn default() -> Self {
        Self {
            limits: WalkerLimits::default(),
            step: 0.1,
            max_iterations: 60,
            passes: MAX_PASSES,
            clearance_margin: 0.03,
            crossing_hold: 0.2,
            attempts: 8,
            smoothing: 0.0,
        }
    }
}

impl GenerationConfig {
    /// Checks the settings against a period: the phase grid must have at most
    /// `MAX_STEPS` steps, and the held crossing plus the *rounded* grid step must stay
    /// within the patterns' horizon.
    pub fn validate_for(&self, period: f64) -> Result<crate::time::PhaseGrid, String> {
        self.validate()?;
        if !(period.is_finite() && period > 0.0 && period / self.step <= f64::from(super::verify::MAX_STEPS)) {
            return Err(format!(
                "period {period} s with step {} s: the phase grid needs a positive period and at most {} steps",
                self.step,
                super::verify::MAX_STEPS
            ));
        }
        let grid = crate::time::PhaseGrid::with_step(period, self.step);
        if self.crossing_hold + grid.step() > crate::limits::CROSSING_HORIZON {
            return Err(format!(
                "crossing hold {} s plus the grid step {} s exceed the patterns' horizon {} s",
                self.crossing_hold,
                grid.step(),
                crate::limits::CROSSING_HORIZON
            ));
        }
        Ok(grid)
    }

    /// Checks that every number is usable; returns what is wrong.
    pub fn validate(&self) -> Result<(), String> {
        let l = &self.limits;
        let pos = |x: f64| x.is_finite() && x > 0.0;
        if !(pos(f64::from(l.radius))
            && pos(f64::from(l.v_min))
            && l.v_min < l.v_max
            && l.v_max.is_finite()
            && pos(f64::from(l.a_max)))
        {
            return Err(format!("walker limits {l:?} need radius > 0 and 0 < v_min < v_max"));
        }
        if !(pos(self.step) && self.step <= 1.0) {
            return Err(format!("phase step {} s must be in (0, 1]", self.step));
        }
        if !(pos(self.crossing_hold) && self.crossing_hold + self.step <= crate::limits::CROSSING_HORIZON) {
            return Err(format!(
                "crossing hold {} s plus step {} s must stay within the patterns' horizon {} s",
                self.crossing_hold,
                self.step,
                crate::limits::CROSSING_HORIZON
            ));
        }
        if !(1..=MAX_PASSES).contains(&self.passes) {
            return Err(format!("solver passes {} must be in 1..={MAX_PASSES}", self.passes));
        }
        if !(0.0..=1.0).contains(&self.smoothing) || !self.clearance_margin.is_finite() || self.clearance_margin < 0.0 {
            return Err("smoothing must be in 0..1 and the clearance margin ≥ 0".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solver_passes_are_bounded() {
        let ok = GenerationConfig::default();
        assert_eq!(ok.passes, MAX_PASSES);
        assert!(ok.validate().is_ok());
        for passes in [0, MAX_PASSES + 1] {
            let err = GenerationConfig { passes, ..ok.clone() }.validate().unwrap_err();
            assert!(err.contains("solver passes") && err.contains(&format!("1..={MAX_PASSES}")), "{err}");
        }
    }

    #[test]
    fn a_stored_configuration_without_passes_reads_as_one_pass() {
        // Libraries baked before the later passes existed store no `passes`: they were made
        // with the first pass alone, and a resumed bake must not mix them with more.
        let mut json = serde_json::to_value(GenerationConfig::default()).unwrap();
        json.as_object_mut().unwrap().remove("passes");
        let old: GenerationConfig = serde_json::from_value(json).unwrap();
        assert_eq!(old.passes, 1);
    }
}
