//! A region's colour, decided from all its pixels after white balance: each saturated pixel votes
//! for the class band its hue falls in, with the weight of its chroma (a dim, noisy limb pixel's
//! hue says less than a well-lit one's), and the region takes the class with most votes when it
//! leads the next by a margin. Shading, a highlight's rim or a clipped channel move a share of a
//! ball's pixels into the next band; they cannot split the ball or change its colour.

use serde::Serialize;

use crate::ball_color::BallColor;
use crate::color::ClassTable;
use crate::detect::Detector;
use crate::detections::{Ball, RejectReason, Rejected};
use crate::findings::Findings;
use crate::order::Undecided;
use crate::regions::{Component, Moments, Run};
use crate::white_balance::{CLIPPED, WhiteBalanceGains};

/// How much of a region's colour speaks for one class.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ColorScore {
    /// The class's colour.
    pub color: BallColor,
    /// The share of the region's votes (chroma-weighted) in its band (0–1).
    pub score: f64,
}

/// The least lead, in share of the votes, of the best class over the next: below it a region's
/// colour cannot be told and it is reported with both candidates.
pub const COLOR_MARGIN: f64 = 0.2;

/// The frame a region's pixels are read from, its white balance, and the ball filter with its
/// pixel figures at this frame's size.
pub(crate) struct Frame<'a> {
    pub rgb: &'a [u8],
    pub width: usize,
    pub height: usize,
    pub wb: &'a WhiteBalanceGains,
    pub filter: &'a crate::config::BallFilter,
}

impl Frame<'_> {
    /// Pixel (`x`, `y`) after white balance.
    pub fn balanced(&self, x: u32, y: u32) -> [u8; 3] {
        self.balance(self.pixel(x, y))
    }

    /// The raw pixel (`x`, `y`), three bytes.
    pub fn pixel(&self, x: u32, y: u32) -> &[u8] {
        let i = (y as usize * self.width + x as usize) * 3;
        &self.rgb[i..i + 3]
    }

    /// The raw pixels of `runs`, three bytes each, run by run.
    pub fn runs_pixels<'a>(&'a self, runs: &'a [Run]) -> impl Iterator<Item = &'a [u8]> + 'a {
        runs.iter().flat_map(|&r| self.run_pixels(r))
    }

    /// The raw pixels of run `r`, three bytes each, in order: one slice of the frame (a table's
    /// runs are hundreds of thousands of pixels), which steps over pixels without reading them.
    pub fn run_pixels(&self, r: Run) -> std::slice::ChunksExact<'_, u8> {
        let start = (r.y as usize * self.width + r.x0 as usize) * 3;
        let end = start + (r.x1 - r.x0) as usize * 3;
        self.rgb[start..end].chunks_exact(3)
    }

    /// A raw pixel (of [`Frame::run_pixels`]) after white balance.
    pub fn balance(&self, p: &[u8]) -> [u8; 3] {
        let (r, g, b) = self.wb.apply(p[0], p[1], p[2]);
        [r, g, b]
    }

    /// The class of pixel (`x`, `y`) as the classifying pass gives it (0 for none).
    pub fn class_at(&self, table: &ClassTable, x: u32, y: u32) -> u8 {
        let p = self.pixel(x, y);
        table.classify_raw(self.wb, [p[0], p[1], p[2]])
    }
}

/// The vote of a region's pixels.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ColorVote {
    /// (class index, share of the votes), best first; only classes with votes.
    pub scores: Vec<(usize, f64)>,
    /// The voters' median hue (degrees, after white balance).
    pub hue_deg: f64,
    /// Whether the vote rests on clipped pixels (too few others voted), whose hue is the
    /// sensor's ceiling, not the ball's, and what their true colours could be.
    pub clipped: Clipping,
}

/// What a region's clipped pixels say of its colour.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Clipping {
    /// The vote rests on unclipped pixels.
    No,
    /// It rests on clipped pixels, and the colours they could truly have lie in one class.
    Bounded(usize),
    /// It rests on clipped pixels whose true colours span several classes: (class index, share
    /// of the clipped votes whose range reaches it), most first.
    Unsure(Vec<(usize, f64)>),
}

/// The least share of a region's clipped votes whose range must reach a class for it to be a
/// candidate: a few rim pixels near a band's edge do not make a ball unsure.
const REACH_SHARE: f64 = 0.2;

impl ColorVote {
    /// The winning class, unless the runner-up is within [`COLOR_MARGIN`].
    pub fn decided(&self) -> Option<usize> {
        match self.clipped {
            Clipping::Bounded(class) => return Some(class),
            Clipping::Unsure(_) => return None,
            Clipping::No => {}
        }
        match self.scores[..] {
            [(best, _)] => Some(best),
            [(best, a), (_, b), ..] if a - b >= COLOR_MARGIN => Some(best),
            _ => None,
        }
    }

    /// The scores by colour name.
    pub fn named(&self, table: &ClassTable) -> Vec<ColorScore> {
        self.scores
            .iter()
            .map(|&(k, score)| ColorScore {
                color: table.names()[k].clone(),
                score,
            })
            .collect()
    }
}

/// Count the votes of `pixels` (each a raw pixel's three bytes). Pixels with a clipped channel
/// vote only when too few others do (an over-exposed ball); pixels no class takes (a highlight,
/// a shadow) do not vote. `None` when no pixel votes.
pub(crate) fn vote<'a>(
    frame: &Frame,
    table: &ClassTable,
    pixels: impl Iterator<Item = &'a [u8]>,
) -> Option<ColorVote> {
    let n = table.names().len();
    // Votes and hue histograms (1° bins) of the unclipped pixels [0] and of the clipped [1].
    let mut votes = [vec![0u32; n], vec![0u32; n]];
    let mut hues = [[0u32; 360], [0u32; 360]];
    let mut voters = [0usize; 2];
    // Per class, the clipped votes whose range of true colours reaches it; a frame's clipped
    // pixels repeat the same few values, so their ranges are kept.
    let mut reach = vec![0u32; n];
    let mut ranges = std::collections::HashMap::new();
    for p in pixels {
        let [r, g, b] = [p[0], p[1], p[2]];
        let (rb, gb, bb) = frame.wb.apply(r, g, b);
        let (class, bin) = table.bands().classify_binned(rb, gb, bb);
        let set = usize::from(r.max(g).max(b) >= CLIPPED);
        // An over-exposed white has a clipped channel: only such a pixel need be asked.
        if class == 0 || (set == 1 && crate::white_balance::over_exposed_white([r, g, b])) {
            continue;
        }
        let chroma = (rb.max(gb).max(bb) - rb.min(gb).min(bb)) as u32;
        votes[set][class as usize - 1] += chroma;
        // Whole degrees: half the table's bin.
        hues[set][(bin / 2).min(359)] += chroma;
        voters[set] += 1;
        if set == 1 {
            let range = *ranges
                .entry([r, g, b])
                .or_insert_with(|| crate::clipping::possible_classes(table, frame.wb, [r, g, b]));
            match range {
                Some(classes) => classes.iter().filter(|&k| k < n).for_each(|k| reach[k] += chroma),
                None => reach[class as usize - 1] += chroma,
            }
        }
    }
    let [clean, clipped] = voters;
    let on_clipped = !(clean >= clipped / 3 && clean > 0);
    let clipping = if on_clipped {
        judge_clipped(&reach, votes[1].iter().sum())
    } else {
        Clipping::No
    };
    let (votes, hues) = if !on_clipped {
        (votes[0].clone(), hues[0])
    } else {
        let both: Vec<u32> = (0..n).map(|k| votes[0][k] + votes[1][k]).collect();
        (both, std::array::from_fn(|k| hues[0][k] + hues[1][k]))
    };
    let total = votes.iter().sum::<u32>();
    if total == 0 {
        return None;
    }
    let mut scores: Vec<(usize, f64)> = votes
        .iter()
        .enumerate()
        .filter(|(_, v)| **v > 0)
        .map(|(k, &v)| (k, v as f64 / total as f64))
        .collect();
    scores.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    Some(ColorVote {
        scores,
        hue_deg: circular_median(&hues),
        clipped: clipping,
    })
}

/// A vote on clipped pixels judged by the classes their ranges reach (`reach`, of `total`
/// clipped votes): one class reached by enough of them decides; several leave it unsure.
fn judge_clipped(reach: &[u32], total: u32) -> Clipping {
    if total == 0 {
        return Clipping::Unsure(Vec::new());
    }
    let mut candidates: Vec<(usize, f64)> = reach
        .iter()
        .enumerate()
        .map(|(k, &v)| (k, v as f64 / total as f64))
        .filter(|&(_, share)| share >= REACH_SHARE)
        .collect();
    candidates.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    match candidates[..] {
        [(class, _)] => Clipping::Bounded(class),
        _ => Clipping::Unsure(candidates),
    }
}

/// The (weighted) median of a hue histogram on the circle: counted from the point opposite the mean.
fn circular_median(hist: &[u32; 360]) -> f64 {
    let (mut c, mut s) = (0.0, 0.0);
    for (deg, &n) in hist.iter().enumerate() {
        let a = (deg as f64 + 0.5).to_radians();
        c += n as f64 * a.cos();
        s += n as f64 * a.sin();
    }
    let mean = s.atan2(c).to_degrees().rem_euclid(360.0);
    let start = ((mean + 180.0) as usize) % 360;
    let half = hist.iter().sum::<u32>().div_ceil(2);
    let mut seen = 0;
    for k in 0..360 {
        let bin = (start + k) % 360;
        seen += hist[bin];
        if seen >= half {
            return bin as f64 + 0.5;
        }
    }
    mean
}

impl Detector {
    /// A ball-shaped region (or piece) given the colour its pixels voted for, or rejected when
    /// they could not decide (and kept for the frame's other balls to decide). A rejection
    /// reports region `c` with moments `m` (a carved piece's).
    pub(crate) fn colored(
        &self,
        mut ball: Ball,
        vote: Option<ColorVote>,
        (c, m): (&Component, &Moments),
        found: &mut Findings,
    ) {
        let Some(vote) = vote else {
            // Every pixel is material but none votes: only when white balance moved them all.
            ball.color = self.table.names()[ball.class].clone();
            found.balls.push(ball);
            return;
        };
        let scores = vote.named(&self.table);
        if let Clipping::Unsure(reach) = &vote.clipped {
            // The classes the clipped pixels' true colours could have, most reached first.
            let candidates: Vec<ColorScore> = reach
                .iter()
                .map(|&(k, score)| ColorScore {
                    color: self.table.names()[k].clone(),
                    score,
                })
                .collect();
            let name = candidates.first().map_or(&scores[0].color, |c| &c.color).clone();
            let why = RejectReason::Clipped { candidates };
            return found.rejected.push(Rejected::of(&name, c, m, why));
        }
        match vote.decided() {
            Some(class) if !self.table.is_target(class) => {
                let color = self.table.names()[class].clone();
                let why = RejectReason::NotATarget {
                    color: color.clone(),
                    hue_deg: vote.hue_deg,
                };
                found.rejected.push(Rejected::of(&color, c, m, why));
            }
            Some(class) => {
                ball.class = class;
                ball.color = self.table.names()[class].clone();
                ball.hue_deg = vote.hue_deg;
                ball.color_scores = scores;
                found.balls.push(ball);
            }
            None => {
                let name = scores[0].color.clone();
                ball.hue_deg = vote.hue_deg;
                ball.color_scores = scores.clone();
                let why = RejectReason::AmbiguousColor { candidates: scores };
                let rejection = Rejected::of(&name, c, m, why);
                let candidates = [vote.scores[0].0, vote.scores[1].0];
                found.undecided.push(Undecided {
                    ball,
                    rejected: rejection.clone(),
                    candidates,
                });
                found.rejected.push(rejection);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_median_hue_crosses_the_seam() {
        let mut h = [0u32; 360];
        h[355] = 3;
        h[2] = 5;
        h[8] = 1;
        assert_eq!(circular_median(&h), 2.5);
        let mut h = [0u32; 360];
        h[100] = 1;
        h[110] = 2;
        h[120] = 1;
        assert_eq!(circular_median(&h), 110.5);
    }

    #[test]
    fn a_lead_below_the_margin_is_no_decision() {
        let vote = |scores: Vec<(usize, f64)>| ColorVote {
            scores,
            hue_deg: 0.0,
            clipped: Clipping::No,
        };
        assert_eq!(vote(vec![(2, 1.0)]).decided(), Some(2));
        assert_eq!(vote(vec![(0, 0.7), (1, 0.3)]).decided(), Some(0));
        assert_eq!(vote(vec![(0, 0.55), (1, 0.45)]).decided(), None);
    }
}
