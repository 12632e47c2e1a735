//! The `[sorter]` section: where home and the bins are, and how patient the state machine is.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BinConfig {
    pub color: String,
    /// Where the tool lets go over the bin (robot frame, mm).
    pub drop_mm: [f64; 3],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SorterConfig {
    /// The paper's home position (robot frame, mm).
    pub home_mm: [f64; 3],
    /// Joint angles the arm takes to look: folded aside, out of the camera's view.
    pub look_deg: [f64; 3],
    /// Approach and lift this far above a ball's centre (mm).
    pub approach_mm: f64,
    /// Wait this long before confirming a sighting (s).
    pub confirm_s: f64,
    /// The same ball on a second look is within this (mm).
    pub match_mm: f64,
    /// Grasp attempts per ball before it is skipped.
    pub max_attempts: u32,
    /// Consecutive empty looks before the sort is declared done.
    pub empty_looks: u32,
    /// Longest the whole sort may take, in arm time (s).
    pub timeout_s: f64,
    pub bins: Vec<BinConfig>,
}

impl Default for SorterConfig {
    /// The bins of one team's layout (`shared/HARDWARE.md`), 70 mm above the table.
    fn default() -> Self {
        let bin = |c: &str, x, y| BinConfig {
            color: c.to_owned(),
            drop_mm: [x, y, 70.0],
        };
        SorterConfig {
            home_mm: [100.0, 0.0, 140.0],
            look_deg: [-90.0, 86.14, 33.71],
            approach_mm: 45.0,
            confirm_s: 1.0,
            match_mm: 10.0,
            max_attempts: 3,
            empty_looks: 2,
            timeout_s: 600.0,
            bins: vec![
                bin("yellow", 25.0, -140.0),
                bin("orange", 75.0, 140.0),
                bin("red", 75.0, -140.0),
                bin("green", 25.0, 140.0),
            ],
        }
    }
}

impl SorterConfig {
    pub fn validate(&self) -> Result<(), String> {
        if self.bins.is_empty() {
            return Err("sorter.bins: list at least one bin".into());
        }
        for (k, v) in [
            ("approach_mm", self.approach_mm),
            ("confirm_s", self.confirm_s),
            ("match_mm", self.match_mm),
            ("timeout_s", self.timeout_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("sorter.{k}: must be a non-negative number, got {v}"));
            }
        }
        if self.max_attempts == 0 {
            return Err("sorter.max_attempts: at least 1".into());
        }
        Ok(())
    }

    pub fn bin(&self, color: &str) -> Option<&BinConfig> {
        self.bins.iter().find(|b| b.color == color)
    }
}
