//! The regression gate: many randomised simulated sorts in parallel, and their statistics.

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use hephaestus_sorter::TimeParts;
use hephaestus_vision::BallColor;
use serde::Serialize;

use hephaestus_sim::{FrameSize, GreenShade, Renderer};

use crate::simulate::{
    Effect, ScenarioError, SimReport, SimSetup, evaluation_effect, evaluation_frame, evaluation_green,
    evaluation_scene, renderer, simulate,
};

/// A ball that did not reach its bin, or a scene that could not be run.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum EvalFailure {
    /// A reachable ball left out of its bin.
    Ball {
        /// The scene's seed (rerun it with `sim_once SEED`).
        seed: u64,
        /// The ball's colour.
        color: BallColor,
        /// Where it started (robot frame, mm).
        start_mm: [f64; 2],
        /// The bin it ended in, if any.
        bin: Option<BallColor>,
        /// Why, as the sort saw it.
        error: Option<String>,
    },
    /// The scene itself failed (its calibration, say).
    Scene {
        /// The scene's seed.
        seed: u64,
        /// Why.
        error: String,
    },
}

/// What `scenes` randomised sorts came to.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalReport {
    /// Scenes run.
    pub scenes: usize,
    /// Scenes whose every reachable ball reached its bin.
    pub scenes_ok: usize,
    /// Balls placed, over all scenes.
    pub balls: usize,
    /// Balls the arm could reach.
    pub reachable: usize,
    /// Reachable balls sorted.
    pub sorted: usize,
    /// `sorted / reachable` (1 when nothing was reachable).
    pub success_rate: f64,
    /// Arm time over all scenes per ball sorted (s).
    pub arm_time_per_ball_s: f64,
    /// The least arm time per ball sorted the same decisions could take under the configured
    /// joint limits (s): each move time-optimal along its path, the gripper's configured time,
    /// the looks taken, no wait. Computed, not measured.
    pub bound_s_per_ball: f64,
    /// The arm time per ball sorted, by part (s): moving, grasping, looking, waiting.
    pub spent_per_ball: TimeParts,
    /// Its bound per ball sorted, by part (s).
    pub bound_per_ball: TimeParts,
    /// The worst distance between the planned and the measured tool over every tick of every
    /// move of every scene (mm).
    pub worst_tracking_mm: f64,
    /// The worst distance between the tool point and the centre of a ball taken, over every
    /// grasp of every scene (mm).
    pub worst_grasp_mm: f64,
    /// The same counts for the scenes of each real-frame effect, in [`Effect::ALL`]'s order.
    pub by_effect: Vec<EffectStats>,
    /// The same counts for the scenes of each green, in [`GreenShade::ALL`]'s order.
    pub by_green: Vec<GreenStats>,
    /// The same counts for the scenes of each frame size, in [`FrameSize::ALL`]'s order.
    pub by_frame: Vec<FrameStats>,
    /// Every failure, by seed.
    pub failures: Vec<EvalFailure>,
}

/// The evaluation as a person reads it: the totals, each group of scenes, each failure.
impl std::fmt::Display for EvalReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{}/{} scenes fully sorted; {}/{} reachable balls in their bins ({:.1} %); {:.2} s of arm time per ball, {:.2} s its bound ({:.2}×)",
            self.scenes_ok,
            self.scenes,
            self.sorted,
            self.reachable,
            100.0 * self.success_rate,
            self.arm_time_per_ball_s,
            self.bound_s_per_ball,
            self.arm_time_per_ball_s / self.bound_s_per_ball.max(1e-9)
        )?;
        let (s, b) = (&self.spent_per_ball, &self.bound_per_ball);
        writeln!(
            f,
            "  per ball: moving {:.2} s (bound {:.2}), grasping {:.2} ({:.2}), looking {:.2} ({:.2}), waiting {:.2} ({:.2})",
            s.moving_s,
            b.moving_s,
            s.grasping_s,
            b.grasping_s,
            s.looking_s,
            b.looking_s,
            s.waiting_s,
            b.waiting_s
        )?;
        writeln!(
            f,
            "  worst tracking at the tool {:.2} mm; worst grasp {:.2} mm from the ball's centre",
            self.worst_tracking_mm, self.worst_grasp_mm
        )?;
        let groups = self
            .by_effect
            .iter()
            .map(|e| {
                (
                    serde_json::to_value(e.effect)
                        .ok()
                        .and_then(|v| v.as_str().map(str::to_owned))
                        .unwrap_or_default(),
                    &e.counts,
                )
            })
            .chain(
                self.by_green
                    .iter()
                    .map(|g| (format!("{} green", g.green), &g.counts)),
            )
            .chain(
                self.by_frame
                    .iter()
                    .map(|s| (format!("{} frames", s.frame), &s.counts)),
            );
        for (name, c) in groups.filter(|(_, c)| c.scenes > 0) {
            writeln!(
                f,
                "  {name:<20} {}/{} scenes, {}/{} balls",
                c.scenes_ok, c.scenes, c.sorted, c.reachable
            )?;
        }
        for failure in &self.failures {
            let text = serde_json::to_string(failure).map_err(|_| std::fmt::Error)?;
            writeln!(f, "  failure: {text}")?;
        }
        Ok(())
    }
}

/// How a group of scenes went.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Counts {
    /// Scenes in the group.
    pub scenes: usize,
    /// Of those, scenes whose every reachable ball reached its bin.
    pub scenes_ok: usize,
    /// Reachable balls in those scenes.
    pub reachable: usize,
    /// Of those, balls sorted.
    pub sorted: usize,
}

impl Counts {
    fn add(&mut self, ok: bool, reachable: usize, sorted: usize) {
        self.scenes_ok += usize::from(ok);
        self.reachable += reachable;
        self.sorted += sorted;
    }
}

/// How the scenes showing one [`Effect`] went.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EffectStats {
    /// The effect.
    pub effect: Effect,
    /// Its scenes.
    #[serde(flatten)]
    pub counts: Counts,
}

/// How the scenes whose green balls were one [`GreenShade`] went.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GreenStats {
    /// The green (`lime`, `dark`).
    pub green: &'static str,
    /// Its scenes.
    #[serde(flatten)]
    pub counts: Counts,
}

/// How the scenes whose frames were one [`FrameSize`] went.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameStats {
    /// The frame size (`800x600`, `1920x1080`).
    pub frame: &'static str,
    /// Its scenes.
    #[serde(flatten)]
    pub counts: Counts,
}

/// The seed of scene `k` of an evaluation with seed `seed`.
pub fn scene_seed(seed: u64, k: usize) -> u64 {
    seed.wrapping_mul(1_000_003).wrapping_add(k as u64)
}

/// Run `scenes` evaluation scenes on `jobs` threads, calling `progress` after each.
pub fn evaluate(
    setup: &SimSetup,
    scenes: usize,
    seed: u64,
    jobs: usize,
    progress: &(dyn Fn() + Sync),
) -> EvalReport {
    // One renderer per frame size, the 1920×1080 one built when a scene first needs it.
    let renderers: [std::sync::OnceLock<std::sync::Arc<Renderer>>; 2] = Default::default();
    let shared = |size: FrameSize| {
        let k = FrameSize::ALL.iter().position(|&f| f == size).unwrap_or(0);
        renderers[k].get_or_init(|| renderer(size)).clone()
    };
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<(u64, Result<SimReport, ScenarioError>)>> = Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..jobs.max(1) {
            s.spawn(|| {
                loop {
                    let k = next.fetch_add(1, Ordering::SeqCst);
                    let stopped = setup.stop.as_ref().is_some_and(|f| f.load(Ordering::SeqCst));
                    if k >= scenes || stopped {
                        break;
                    }
                    let seed = scene_seed(seed, k);
                    let r = simulate(
                        &evaluation_scene(seed, &setup.sorter),
                        setup,
                        shared(evaluation_frame(seed)),
                        &mut (),
                    );
                    if let Ok(mut v) = results.lock() {
                        v.push((seed, r));
                    }
                    progress();
                }
            });
        }
    });
    // A worker that panics ends the scope with its panic; the lock cannot be poisoned here.
    let mut results = results.into_inner().unwrap_or_else(|e| e.into_inner());
    results.sort_by_key(|(s, _)| *s);
    // Stopped early, the report is of the scenes run.
    summarise(results.len(), &results)
}

fn summarise(scenes: usize, results: &[(u64, Result<SimReport, ScenarioError>)]) -> EvalReport {
    let (mut reachable, mut sorted, mut arm_time, mut balls) = (0usize, 0usize, 0.0f64, 0usize);
    let (mut spent, mut bound) = (TimeParts::default(), TimeParts::default());
    let (mut worst_tracking_mm, mut worst_grasp_mm) = (0.0f64, 0.0f64);
    let (mut failures, mut scenes_ok) = (Vec::new(), 0);
    let mut by_effect: Vec<EffectStats> = Effect::ALL
        .iter()
        .map(|&effect| EffectStats {
            effect,
            counts: Counts::default(),
        })
        .collect();
    let mut by_green: Vec<GreenStats> = GreenShade::ALL
        .iter()
        .map(|g| GreenStats {
            green: g.name(),
            counts: Counts::default(),
        })
        .collect();
    let mut by_frame: Vec<FrameStats> = FrameSize::ALL
        .iter()
        .map(|f| FrameStats {
            frame: f.name(),
            counts: Counts::default(),
        })
        .collect();
    for (seed, r) in results {
        // The lists hold every effect, green and size, so the scene's rows are always there.
        let effect = evaluation_effect(*seed);
        let effect_row = by_effect.iter_mut().find(|e| e.effect == effect);
        let green = evaluation_green(*seed).name();
        let green_row = by_green.iter_mut().find(|g| g.green == green);
        let frame = evaluation_frame(*seed).name();
        let frame_row = by_frame.iter_mut().find(|f| f.frame == frame);
        let mut rows = [
            &mut effect_row.expect("every effect has its row").counts,
            &mut green_row.expect("every green has its row").counts,
            &mut frame_row.expect("every frame size has its row").counts,
        ];
        for row in &mut rows {
            row.scenes += 1;
        }
        match r {
            Ok(r) => {
                let here = r.balls.iter().filter(|b| b.reachable).count();
                let here_sorted = r.balls.iter().filter(|b| b.reachable && b.sorted).count();
                let ok = r.success();
                for row in &mut rows {
                    row.add(ok, here, here_sorted);
                }
                (reachable, sorted, scenes_ok) = (
                    reachable + here,
                    sorted + here_sorted,
                    scenes_ok + usize::from(ok),
                );
                balls += r.total;
                arm_time += r.sim_time_s;
                spent = spent.plus(&r.time.spent);
                worst_tracking_mm = worst_tracking_mm.max(r.worst_tracking_mm);
                worst_grasp_mm = worst_grasp_mm.max(r.worst_grasp_mm);
                bound = bound.plus(&r.time.bound);
                for b in r.balls.iter().filter(|b| b.reachable && !b.sorted) {
                    failures.push(EvalFailure::Ball {
                        seed: *seed,
                        color: b.color.clone(),
                        start_mm: b.start_mm,
                        bin: b.bin.clone(),
                        error: b.error.clone(),
                    });
                }
            }
            Err(e) => failures.push(EvalFailure::Scene {
                seed: *seed,
                error: e.to_string(),
            }),
        }
    }
    EvalReport {
        scenes,
        scenes_ok,
        balls,
        reachable,
        sorted,
        success_rate: if reachable > 0 {
            sorted as f64 / reachable as f64
        } else {
            1.0
        },
        arm_time_per_ball_s: if sorted > 0 { arm_time / sorted as f64 } else { 0.0 },
        bound_s_per_ball: bound.per(sorted).total(),
        spent_per_ball: spent.per(sorted),
        bound_per_ball: bound.per(sorted),
        worst_tracking_mm,
        worst_grasp_mm,
        by_effect,
        by_green,
        by_frame,
        failures,
    }
}
