//! The workstation's state as every page sees it (`GET /api/state`, `GET /api/events`): the
//! arm as last read, what it is doing, the sort and its narrative. One writer per part (the
//! arm's thread, the sort's observer), any number of readers, each woken when it changes.

use std::sync::{Condvar, Mutex};
use std::time::{Duration, Instant};

use hephaestus_sorter::{Fate, Observer, SortEvent};
use hephaestus_vision::BallColor;
use serde::Serialize;

/// The last sort's pictures (PNG), by name (`GET /api/plots/NAME`).
pub(crate) type Plots = std::sync::Arc<Mutex<Vec<(String, crate::camera::Encoded)>>>;

/// Narrative lines kept (the page shows the newest).
const NARRATIVE_LINES: usize = 200;

/// How near two sightings of a ball must be to be the same ball (mm).
const SAME_BALL_MM: f64 = 15.0;

/// The arm and the job, as the page shows them.
#[derive(Debug, Clone, Serialize)]
pub struct State {
    /// Changes with every update (a page can tell a new state from an old).
    pub seq: u64,
    /// Seconds since the console started.
    pub t_s: f64,
    /// Measured joint angles (°).
    pub joints_deg: [f64; 3],
    /// The tool's position (robot frame, mm).
    pub tool_mm: [f64; 3],
    /// The chain's points from the base to the tool (robot frame, mm): the stick figure.
    pub chain_mm: Vec<[f64; 3]>,
    /// The setpoint the arm was last commanded (°).
    pub setpoint_deg: [f64; 3],
    /// `open`, `closed`, or none before the first command.
    pub gripper: Option<&'static str>,
    /// A joint moves faster than half a degree a second.
    pub moving: bool,
    /// What the arm is doing for a client (`jog`, `move`, `sort`, …), if anything.
    pub busy: Option<&'static str>,
    /// The last refused or failed command, in words.
    pub last_error: Option<String>,
    /// The sort.
    pub sort: SortView,
    /// The client in control, if any, by its label (never its secret).
    pub control: Option<String>,
    /// The camera is calibrated (intrinsics and extrinsics): a sort can run.
    pub calibrated: bool,
    /// The link, as `--link` names it.
    pub link: String,
}

/// A sort, running or last run.
#[derive(Debug, Clone, Default, Serialize)]
pub struct SortView {
    /// Running now.
    pub running: bool,
    /// Each ball seen, with what became of it.
    pub balls: Vec<BallView>,
    /// Balls in their bins.
    pub sorted: usize,
    /// Balls the sort decided on.
    pub decided: usize,
    /// The narrative, oldest first (the newest lines).
    pub narrative: Vec<String>,
    /// How the last sort ended, in words.
    pub summary: Option<String>,
    /// The pictures of the last sort (`GET /api/plots/NAME`).
    pub plots: Vec<String>,
}

/// One ball of a sort.
#[derive(Debug, Clone, Serialize)]
pub struct BallView {
    /// Its colour.
    pub color: BallColor,
    /// The colour it is shown in (its class's).
    pub rgb: [u8; 3],
    /// Where it was first seen (robot frame, mm).
    pub at_mm: [f64; 2],
    /// `seen`, `picking`, `carrying`, `in bin`, `skipped` or `out of reach`.
    pub state: &'static str,
}

/// The state, and the condition its readers wait on.
pub(crate) struct Published {
    state: Mutex<State>,
    changed: Condvar,
    start: Instant,
}

impl Published {
    pub(crate) fn new(link: String, calibrated: bool) -> Published {
        Published {
            state: Mutex::new(State {
                seq: 0,
                t_s: 0.0,
                joints_deg: [0.0; 3],
                tool_mm: [0.0; 3],
                chain_mm: Vec::new(),
                setpoint_deg: [0.0; 3],
                gripper: None,
                moving: false,
                busy: None,
                last_error: None,
                sort: SortView::default(),
                control: None,
                calibrated,
                link,
            }),
            changed: Condvar::new(),
            start: Instant::now(),
        }
    }

    /// Change the state with `f` and wake its readers.
    pub(crate) fn update(&self, f: impl FnOnce(&mut State)) {
        if let Ok(mut s) = self.state.lock() {
            f(&mut s);
            s.seq += 1;
            s.t_s = self.start.elapsed().as_secs_f64();
        }
        self.changed.notify_all();
    }

    /// The state now.
    pub(crate) fn now(&self) -> Option<State> {
        self.state.lock().ok().map(|s| s.clone())
    }

    /// The state once it is newer than `seq`, or as it is after `wait`.
    pub(crate) fn after(&self, seq: u64, wait: Duration) -> Option<State> {
        let s = self.state.lock().ok()?;
        let (s, _) = self.changed.wait_timeout_while(s, wait, |s| s.seq <= seq).ok()?;
        Some(s.clone())
    }

    /// Add a line to the narrative.
    pub(crate) fn say(&self, line: String) {
        tracing::info!("{line}");
        self.update(|s| {
            let n = &mut s.sort.narrative;
            n.push(line);
            if n.len() > NARRATIVE_LINES {
                n.drain(..n.len() - NARRATIVE_LINES);
            }
        });
    }
}

/// The sort's observer: the narrative and each ball's state into the published state.
pub(crate) struct SortWatch<'a> {
    pub(crate) published: &'a Published,
    /// The bins' drop points (robot frame, mm): a ball seen there is one already sorted.
    pub(crate) bins: Vec<[f64; 2]>,
    /// The colour classes, which say the colour each ball is shown in.
    pub(crate) classes: Vec<hephaestus_vision::ColorClass>,
    /// The console's recording: each transition and each look's balls.
    pub(crate) live: hephaestus_ros2::Live,
}

impl SortWatch<'_> {
    fn ball<'s>(
        balls: &'s mut Vec<BallView>,
        classes: &[hephaestus_vision::ColorClass],
        color: &BallColor,
        at: [f64; 2],
    ) -> &'s mut BallView {
        let same =
            |b: &BallView| &b.color == color && (b.at_mm[0] - at[0]).hypot(b.at_mm[1] - at[1]) < SAME_BALL_MM;
        match balls.iter().position(same) {
            Some(i) => &mut balls[i],
            None => {
                let rgb = classes
                    .iter()
                    .find(|c| &c.name == color)
                    .map_or_else(|| color.display_rgb(), |c| c.display_rgb());
                balls.push(BallView {
                    color: color.clone(),
                    rgb,
                    at_mm: at,
                    state: "seen",
                });
                balls.last_mut().expect("just pushed")
            }
        }
    }
}

impl Observer for SortWatch<'_> {
    fn observe(&mut self, event: SortEvent) {
        match event {
            SortEvent::Transition(t) => {
                self.live.state(hephaestus_ros2::recorder::transition(&t));
                if t.decides_a_ball || t.to == "stopped" || t.to == "done" {
                    self.published.say(format!("[{:7.2} s] {}", t.t, t.why));
                }
                let Some(ball) = t.ball else { return };
                let classes = &self.classes;
                self.published.update(|s| {
                    let sort = &mut s.sort;
                    let view = Self::ball(&mut sort.balls, classes, &ball.color, ball.first_seen_mm);
                    view.state = match (ball.fate, t.to) {
                        (Some(Fate::Sorted), _) => "in bin",
                        (Some(Fate::Skipped), _) => "skipped",
                        (Some(Fate::OutOfReach), _) => "out of reach",
                        (None, "approach" | "descend" | "grasp" | "lift") => "picking",
                        (None, "carry-home" | "to-bin" | "release" | "verify") => "carrying",
                        (None, _) => view.state,
                    };
                    if ball.fate.is_some() {
                        sort.decided += 1;
                        sort.sorted += usize::from(ball.fate == Some(Fate::Sorted));
                    }
                });
            }
            SortEvent::Looked { seen, .. } => {
                self.live.balls(&seen);
                let in_a_bin = |x: f64, y: f64| {
                    self.bins
                        .iter()
                        .any(|b| (b[0] - x).hypot(b[1] - y) <= hephaestus_sorter::BIN_KEEP_OUT_MM)
                };
                let classes = &self.classes;
                self.published.update(|s| {
                    for b in seen.iter().filter(|b| !in_a_bin(b.robot.x, b.robot.y)) {
                        // A ball seen again keeps its state; a new one is `seen`.
                        Self::ball(&mut s.sort.balls, classes, &b.color, [b.robot.x, b.robot.y]);
                    }
                });
            }
            SortEvent::Moved { .. } | SortEvent::Gripper { .. } => {}
        }
    }
}
