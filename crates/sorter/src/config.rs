//! The `[sorter]` section: where home and the bins are, and how patient the state machine is.

use hephaestus_vision::BallColor;
use hephaestus_workspace::{Bin, COURSE_DROPS};
use serde::{Deserialize, Serialize};

/// A `[sorter]` value out of its range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SorterError {
    /// `key` (as the file spells it) has a value it cannot take.
    #[error("{key}: {reason}")]
    Invalid {
        /// The key, e.g. `sorter.timeout_s`.
        key: String,
        /// What is wrong with its value.
        reason: String,
    },
}

/// A bin: the colour it takes and where the tool lets go over it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BinConfig {
    /// The colour of the balls it takes.
    pub color: BallColor,
    /// Where the tool lets go over the bin (robot frame, mm).
    pub drop_mm: [f64; 3],
}

/// How a ball is carried.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Sequence {
    /// The paper's: home between the pick and the drop and after it, a fixed confirmation wait.
    Paper,
    /// Home only where the direct joint path would pass below the safe height over the table;
    /// the confirmation two looks in a row that agree, 0.2 s apart, for at most `confirm_s`.
    #[default]
    Direct,
}

/// The `[sorter]` section.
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
    /// The bins, one per colour.
    pub bins: Vec<BinConfig>,
    /// The paper's sequence of stops, or the direct one.
    #[serde(default)]
    pub sequence: Sequence,
    /// How long the gripper takes to close on a ball or open over a bin (s): waited after each
    /// grasp and drop, and what the time bound counts for them.
    #[serde(default = "default_gripper_s")]
    pub gripper_s: f64,
}

/// The hobby servo's time to close or open the gripper (s).
fn default_gripper_s() -> f64 {
    0.3
}

/// Longest the gripper may be given to close or open (s).
pub const MAX_GRIPPER_S: f64 = 5.0;

impl Default for SorterConfig {
    /// The bins of one team's layout on the real workstation ([`COURSE_DROPS`]).
    fn default() -> Self {
        SorterConfig {
            home_mm: [100.0, 0.0, 140.0],
            look_deg: [-90.0, 86.14, 33.71],
            approach_mm: 45.0,
            confirm_s: 1.0,
            match_mm: 10.0,
            max_attempts: 3,
            empty_looks: 2,
            timeout_s: 600.0,
            bins: COURSE_DROPS
                .iter()
                .map(|&(color, drop_mm)| BinConfig {
                    color: BallColor::from(color),
                    drop_mm,
                })
                .collect(),
            sequence: Sequence::Direct,
            gripper_s: default_gripper_s(),
        }
    }
}

/// Longest a confirmation wait may be (s): a sighting older than this is stale anyway.
pub const MAX_CONFIRM_S: f64 = 60.0;
/// Longest a whole sort may be given (s): an hour, some hundred balls.
pub const MAX_TIMEOUT_S: f64 = 3_600.0;
/// The least `match_mm` (mm): the locations of one ball on two looks differ by a millimetre.
pub const MIN_MATCH_MM: f64 = 2.0;
/// The most `match_mm` (mm): balls lying side by side are 24 mm apart.
pub const MAX_MATCH_MM: f64 = 20.0;

impl SorterConfig {
    /// Check the section: finite numbers in their ranges, unique named bins. The message
    /// starts with the key.
    pub fn validate(&self) -> Result<(), SorterError> {
        let invalid = |key: String, reason: String| SorterError::Invalid { key, reason };
        if self.bins.is_empty() {
            return Err(invalid("sorter.bins".into(), "list at least one bin".into()));
        }
        let ranges = [
            ("approach_mm", self.approach_mm, 0.0, 1000.0),
            ("confirm_s", self.confirm_s, 0.0, MAX_CONFIRM_S),
            ("gripper_s", self.gripper_s, 0.0, MAX_GRIPPER_S),
            // Below the noise of two looks no ball is ever the same twice; above a ball's
            // spacing two balls are one.
            ("match_mm", self.match_mm, MIN_MATCH_MM, MAX_MATCH_MM),
        ];
        for (k, v, min, max) in ranges {
            if !(v >= min && v <= max) {
                return Err(invalid(
                    format!("sorter.{k}"),
                    format!("must be in [{min}, {max}], got {v}"),
                ));
            }
        }
        if !(self.timeout_s > 0.0 && self.timeout_s <= MAX_TIMEOUT_S) {
            return Err(invalid(
                "sorter.timeout_s".into(),
                format!("must be in (0, {MAX_TIMEOUT_S}] s, got {}", self.timeout_s),
            ));
        }
        for (k, v) in [
            ("max_attempts", self.max_attempts),
            ("empty_looks", self.empty_looks),
        ] {
            if !(1..=100).contains(&v) {
                return Err(invalid(format!("sorter.{k}"), format!("must be 1–100, got {v}")));
            }
        }
        let finite = |key: String, v: &[f64; 3]| {
            if v.iter().all(|x| x.is_finite()) {
                Ok(())
            } else {
                Err(invalid(
                    key,
                    format!("every value must be a finite number, got {v:?}"),
                ))
            }
        };
        finite("sorter.home_mm".into(), &self.home_mm)?;
        finite("sorter.look_deg".into(), &self.look_deg)?;
        for (i, b) in self.bins.iter().enumerate() {
            if b.color.trim().is_empty() {
                return Err(invalid(
                    format!("sorter.bins[{i}].color"),
                    "must name a colour".into(),
                ));
            }
            if self.bins[..i].iter().any(|o| o.color == b.color) {
                return Err(invalid(
                    format!("sorter.bins[{i}].color"),
                    format!("`{}` has a bin already", b.color),
                ));
            }
            finite(format!("sorter.bins[{i}].drop_mm"), &b.drop_mm)?;
        }
        Ok(())
    }

    /// The boxes on the table, one under each drop point: the one table the simulated world,
    /// the plots and the recording all stand their bins by.
    pub fn bins_on_table(&self) -> Vec<Bin> {
        self.bins
            .iter()
            .map(|b| Bin::at_drop(b.color.clone(), b.drop_mm))
            .collect()
    }

    /// The bin of `color`.
    pub fn bin(&self, color: &str) -> Option<&BinConfig> {
        self.bins.iter().find(|b| b.color == color)
    }
}
