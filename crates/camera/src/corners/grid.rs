//! Stages 4 and 5: growing the grid from a seed corner along its edges, and normalising its
//! orientation; with the checks that a grid is a real board's (smooth rows, a smooth index →
//! pixel map).

use nalgebra::Vector2;

use super::planes::Coarse;
use super::{BoardCorner, BoardDetection, BoardError, Candidate, CornerParams};

/// A corner of a grown grid: its grid index (i, j), pixel, and whether the square between its
/// +i and +j edges is dark.
pub(super) type GridCorner = (i32, i32, Vector2<f64>, bool);

/// A grid node: candidate index, grid index, its signed axes, and spacing along each.
#[derive(Debug, Clone, Copy)]
pub(super) struct Node {
    cand: usize,
    i: i32,
    j: i32,
    ex: Vector2<f64>,
    ey: Vector2<f64>,
    sx: Option<f64>,
    sy: Option<f64>,
}

/// Whether the square in the quadrant between +ex and +ey is darker than the next one.
pub(super) fn quadrant_dark(
    img: &Coarse,
    p: Vector2<f64>,
    ex: Vector2<f64>,
    ey: Vector2<f64>,
    r: f64,
) -> Option<bool> {
    let a = p + (ex + ey).normalize() * r;
    let b = p + (ex - ey).normalize() * r;
    Some(img.sample(a.x, a.y)? < img.sample(b.x, b.y)?)
}

/// Every grid of at least `params.min_corners` grown from the candidates, the largest first
/// (each candidate in one grid at most), and the size of the largest grown: the largest is
/// usually the board, but a keyboard's keys or a tiled floor can grow a lattice as large that
/// the board's checks then refuse, and the next one is the board.
pub(super) fn grids(c: &[Candidate], img: &Coarse, params: &CornerParams) -> (Vec<Vec<GridCorner>>, usize) {
    let mut found: Vec<Vec<Node>> = Vec::new();
    let mut largest = 0;
    let mut tried = vec![false; c.len()];
    // Seeds in order of how many candidates are close around them (board centre first).
    let mut order: Vec<usize> = (0..c.len()).collect();
    // Each count once (a sort's key function runs on every comparison: n² log n distances).
    let crowd = |k: usize| c.iter().filter(|o| (o.p - c[k].p).norm() < 120.0).count();
    order.sort_by_cached_key(|&k| std::cmp::Reverse(crowd(k)));
    for &seed in &order {
        if tried[seed] {
            continue;
        }
        let grid = grow(c, seed, img, params);
        for n in &grid {
            tried[n.cand] = true;
        }
        largest = largest.max(grid.len());
        let most = grid.len() * 2 > c.len();
        if grid.len() >= params.min_corners {
            found.push(grid);
        }
        if most {
            break;
        }
    }
    // Stable: among grids of one size, the first seeded (the most crowded) first.
    found.sort_by_key(|g| std::cmp::Reverse(g.len()));
    let r = params.ring_radius as f64;
    let grids = found
        .iter()
        .map(|grid| {
            grid.iter()
                .map(|n| {
                    (
                        n.i,
                        n.j,
                        c[n.cand].p,
                        quadrant_dark(img, c[n.cand].p, n.ex, n.ey, r).unwrap_or(false),
                    )
                })
                .collect()
        })
        .collect();
    (grids, largest)
}

pub(super) fn grow(c: &[Candidate], seed: usize, img: &Coarse, params: &CornerParams) -> Vec<Node> {
    use std::collections::{HashMap, HashSet, VecDeque};
    let r = params.ring_radius as f64;
    let mut at: HashMap<(i32, i32), usize> = HashMap::new();
    let mut taken: HashSet<usize> = HashSet::new();
    let mut nodes: Vec<Node> = Vec::new();
    let [e1, e2] = c[seed].edges;
    nodes.push(Node {
        cand: seed,
        i: 0,
        j: 0,
        ex: e1,
        ey: e2,
        sx: None,
        sy: None,
    });
    at.insert((0, 0), 0);
    taken.insert(seed);
    let mut queue = VecDeque::from([0usize]);
    while let Some(k) = queue.pop_front() {
        let n = nodes[k];
        let p = c[n.cand].p;
        let Some(dark) = quadrant_dark(img, p, n.ex, n.ey, r) else {
            continue;
        };
        for (di, dj) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
            let key = (n.i + di, n.j + dj);
            if at.contains_key(&key) {
                continue;
            }
            let step = if di != 0 {
                Step {
                    axis: n.ex * di as f64,
                    other: n.ey,
                    spacing: n.sx,
                    other_spacing: n.sy,
                }
            } else {
                Step {
                    axis: n.ey * dj as f64,
                    other: n.ex,
                    spacing: n.sy,
                    other_spacing: n.sx,
                }
            };
            let Some(q) = nearest_along(c, n.cand, &step, |q| taken.contains(&q), r) else {
                continue;
            };
            let cand = c[q];
            let dist = (cand.p - p).norm();
            let (ea, eb) = signed_edges(&cand, (cand.p - p) / dist, &step);
            let (ex, ey) = if di != 0 {
                (ea * di as f64, eb)
            } else {
                (eb, ea * dj as f64)
            };
            // Squares alternate: the neighbour's (+x, +y) quadrant has the other colour.
            match quadrant_dark(img, cand.p, ex, ey, r) {
                Some(d2) if d2 != dark => {}
                _ => continue,
            }
            let (sx, sy) = if di != 0 {
                (Some(dist), n.sy.or(n.sx))
            } else {
                (n.sx.or(n.sy), Some(dist))
            };
            nodes.push(Node {
                cand: q,
                i: key.0,
                j: key.1,
                ex,
                ey,
                sx,
                sy,
            });
            at.insert(key, nodes.len() - 1);
            taken.insert(q);
            if di != 0 {
                nodes[k].sx.get_or_insert(dist);
            } else {
                nodes[k].sy.get_or_insert(dist);
            }
            queue.push_back(nodes.len() - 1);
        }
    }
    nodes
}

/// One step of the growth from a node: the edge to follow (signed), the other edge, and the
/// corner spacing measured so far along each.
struct Step {
    axis: Vector2<f64>,
    other: Vector2<f64>,
    spacing: Option<f64>,
    other_spacing: Option<f64>,
}

/// The nearest free candidate in a cone along the step's edge from candidate `from`, at the
/// expected spacing when known, with an edge of its own along the step.
fn nearest_along(
    c: &[Candidate],
    from: usize,
    step: &Step,
    taken: impl Fn(usize) -> bool,
    r: f64,
) -> Option<usize> {
    let p = c[from].p;
    let mut pick: Option<(usize, f64)> = None;
    for (q, cand) in c.iter().enumerate() {
        if q == from || taken(q) {
            continue;
        }
        let d = cand.p - p;
        let dist = d.norm();
        if dist < 2.0 * r || dist > 250.0 {
            continue;
        }
        let cos = d.dot(&step.axis) / dist;
        if cos < 0.92 {
            continue;
        }
        // At the expected spacing; before it is known along this axis, near the spacing
        // along the other one (squares are square, foreshortened by at most ~2×).
        // Without this a step could leap over a hidden corner to the next one.
        match (step.spacing, step.other_spacing) {
            (Some(s), _) if (dist - s).abs() > 0.3 * s => continue,
            (None, Some(o)) if dist < 0.5 * o || dist > 1.6 * o => continue,
            _ => {}
        }
        let along = cand
            .edges
            .iter()
            .map(|e| (e.dot(&d) / dist).abs())
            .fold(0.0, f64::max);
        if along < 0.9 {
            continue;
        }
        let score = dist * (2.0 - cos);
        if pick.is_none_or(|(_, s)| score < s) {
            pick = Some((q, score));
        }
    }
    pick.map(|(q, _)| q)
}

/// The neighbour's edges, the one along the step (`dirn`) first, signed to agree with ours.
fn signed_edges(cand: &Candidate, dirn: Vector2<f64>, step: &Step) -> (Vector2<f64>, Vector2<f64>) {
    let (ea, eb) = if cand.edges[0].dot(&dirn).abs() > cand.edges[1].dot(&dirn).abs() {
        (cand.edges[0], cand.edges[1])
    } else {
        (cand.edges[1], cand.edges[0])
    };
    let ea = if ea.dot(&step.axis) < 0.0 { -ea } else { ea };
    let eb = if eb.dot(&step.other) < 0.0 { -eb } else { eb };
    (ea, eb)
}

/// Indices from 0, x along the longer side, right-handed, dark origin square when decidable.
pub(super) fn normalise(grid: Vec<GridCorner>) -> Result<BoardDetection, BoardError> {
    let (min_i, min_j) = grid
        .iter()
        .fold((i32::MAX, i32::MAX), |(a, b), g| (a.min(g.0), b.min(g.1)));
    let mut g: Vec<GridCorner> = grid
        .into_iter()
        .map(|(i, j, p, d)| (i - min_i, j - min_j, p, d))
        .collect();
    let extent = |g: &[GridCorner]| g.iter().fold((0, 0), |(a, b), x| (a.max(x.0), b.max(x.1)));
    let (mut mi, mut mj) = extent(&g);
    if mi < mj {
        for x in g.iter_mut() {
            (x.0, x.1) = (x.1, x.0);
            // Swapping axes swaps the quadrant's sides: (+y, +x) is the same square.
        }
        (mi, mj) = (mj, mi);
    }
    // Image directions of +x and +y, averaged over neighbours.
    let lookup: std::collections::HashMap<(i32, i32), Vector2<f64>> =
        g.iter().map(|x| ((x.0, x.1), x.2)).collect();
    let (mut dx, mut dy) = (Vector2::zeros(), Vector2::zeros());
    for x in &g {
        if let Some(q) = lookup.get(&(x.0 + 1, x.1)) {
            dx += q - x.2;
        }
        if let Some(q) = lookup.get(&(x.0, x.1 + 1)) {
            dy += q - x.2;
        }
    }
    if dx.x * dy.y - dx.y * dy.x < 0.0 {
        // Flip y: the (+x, +y) quadrant becomes (+x, −y), the square's neighbour: colour flips.
        for x in g.iter_mut() {
            x.1 = mj - x.1;
            x.3 = !x.3;
        }
    }
    // Colour of cell (0, 0) by majority: a corner (i, j) whose (+x, +y) square is dark says
    // cell (0, 0) is dark when i + j is even.
    let votes: i32 = g
        .iter()
        .map(|x| if x.3 == ((x.0 + x.1) % 2 == 0) { 1 } else { -1 })
        .sum();
    let (cols, rows) = (mi as usize + 1, mj as usize + 1);
    let ambiguous = (cols + rows) % 2 == 0;
    if votes < 0 && !ambiguous {
        for x in g.iter_mut() {
            (x.0, x.1) = (mi - x.0, mj - x.1);
        }
    }
    let mut corners: Vec<BoardCorner> = g
        .iter()
        .map(|x| BoardCorner {
            index: (x.0 as usize, x.1 as usize),
            pixel: x.2,
        })
        .collect();
    corners.sort_by_key(|c| (c.index.1, c.index.0));
    check_rows(&corners)?;
    prune_off_grid(&mut corners)?;
    Ok(BoardDetection {
        cols,
        rows,
        corners,
        ambiguous_origin: ambiguous,
    })
}

/// Rows and columns must bend smoothly: across the row, the second difference of three
/// neighbours stays small next to the spacing (distortion bends lines gently; a mis-assigned
/// corner kinks them).
pub(super) fn check_rows(corners: &[BoardCorner]) -> Result<(), BoardError> {
    let at: std::collections::HashMap<(usize, usize), Vector2<f64>> =
        corners.iter().map(|c| (c.index, c.pixel)).collect();
    let (mut bad, mut total) = (0, 0);
    for c in corners {
        let (i, j) = c.index;
        for (a, b) in [
            ((i.wrapping_sub(1), j), (i + 1, j)),
            ((i, j.wrapping_sub(1)), (i, j + 1)),
        ] {
            if let (Some(pa), Some(pb)) = (at.get(&a), at.get(&b)) {
                total += 1;
                // Only the offset across the row is a kink: along it, perspective
                // foreshortening legitimately makes neighbouring steps differ.
                let second = pa + pb - c.pixel * 2.0;
                let along = (pb - pa).normalize();
                let across = (second - along * second.dot(&along)).norm();
                if across > 0.25 * (pb - pa).norm() / 2.0 {
                    bad += 1;
                }
            }
        }
    }
    if total > 0 && bad * 10 > total {
        return Err(BoardError::Inconsistent(format!(
            "{bad} of {total} corner triples kink (rows drifting)"
        )));
    }
    Ok(())
}

/// The grid index → pixel map of a real board is smooth even through a strong lens: a cubic
/// in (i, j) follows it to a pixel or two. Corners far off the fitted surface carry a wrong
/// index (a step that went astray around an occluder); drop them, refit, and give up on the
/// view when too many go.
pub(super) fn prune_off_grid(corners: &mut Vec<BoardCorner>) -> Result<(), BoardError> {
    let basis = |i: f64, j: f64| {
        [
            1.0,
            i,
            j,
            i * i,
            i * j,
            j * j,
            i * i * i,
            i * i * j,
            i * j * j,
            j * j * j,
        ]
    };
    let original = corners.len();
    for _ in 0..4 {
        if corners.len() < 16 {
            return Ok(());
        }
        let a = nalgebra::DMatrix::from_fn(corners.len(), 10, |r, c| {
            let (i, j) = corners[r].index;
            basis(i as f64, j as f64)[c]
        });
        let bx = nalgebra::DVector::from_iterator(corners.len(), corners.iter().map(|c| c.pixel.x));
        let by = nalgebra::DVector::from_iterator(corners.len(), corners.iter().map(|c| c.pixel.y));
        let svd = a.clone().svd(true, true);
        let (Ok(cx), Ok(cy)) = (svd.solve(&bx, 1e-9), svd.solve(&by, 1e-9)) else {
            return Ok(());
        };
        let (px, py) = (&a * cx, &a * cy);
        let resid: Vec<f64> = (0..corners.len())
            .map(|r| (px[r] - bx[r]).hypot(py[r] - by[r]))
            .collect();
        // Spacing scale from the fitted surface's derivative is overkill: the median distance
        // of neighbours in the grid does.
        let mut steps: Vec<f64> = Vec::new();
        let at: std::collections::HashMap<(usize, usize), Vector2<f64>> =
            corners.iter().map(|c| (c.index, c.pixel)).collect();
        for c in corners.iter() {
            if let Some(q) = at.get(&(c.index.0 + 1, c.index.1)) {
                steps.push((q - c.pixel).norm());
            }
        }
        steps.sort_by(f64::total_cmp);
        let spacing = steps.get(steps.len() / 2).copied().unwrap_or(50.0);
        let limit = 0.2 * spacing;
        let worst = resid.iter().cloned().fold(0.0, f64::max);
        if worst <= limit {
            break;
        }
        // Drop the worst few at a time: one bad corner drags the fit towards itself.
        let cut = worst.max(limit) * 0.7;
        let mut k = 0;
        corners.retain(|_| {
            let keep = resid[k] <= cut.max(limit);
            k += 1;
            keep
        });
    }
    if corners.len() * 10 < original * 7 {
        return Err(BoardError::Inconsistent(format!(
            "only {} of {original} corners lie on one smooth grid",
            corners.len()
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::corners::fixture::{Truth, view};
    use crate::corners::ring::ring;
    use crate::corners::saddles::coarse_stage;

    fn candidates() -> (Vec<Candidate>, Coarse, Truth) {
        let (img, truth) = view();
        let params = CornerParams::default();
        let (coarse, _) = coarse_stage(&img, &params);
        let c = truth
            .iter()
            .map(|(_, p)| Candidate {
                p: *p,
                edges: ring(&coarse, *p, &params).expect("an X corner"),
            })
            .collect();
        (c, coarse, truth)
    }

    #[test]
    fn the_grid_grows_over_every_corner_and_normalises_to_the_board() {
        let (c, coarse, truth) = candidates();
        let grid = grids(&c, &coarse, &CornerParams::default()).0.swap_remove(0);
        assert_eq!(grid.len(), truth.len());
        let det = normalise(grid).unwrap();
        assert_eq!((det.cols, det.rows), (8, 5));
        // An odd number of corners along one side tells the origin: the indices are the board's.
        assert!(!det.ambiguous_origin);
        for corner in &det.corners {
            let (_, p) = truth.iter().find(|(i, _)| *i == corner.index).unwrap();
            assert!((corner.pixel - p).norm() < 1e-9, "{:?}", corner.index);
        }
    }

    #[test]
    fn a_kinked_row_is_refused() {
        let (_, truth) = view();
        let mut corners: Vec<BoardCorner> = truth
            .iter()
            .map(|&(index, pixel)| BoardCorner { index, pixel })
            .collect();
        check_rows(&corners).unwrap();
        // Half a square off the line, in the middle of the board: a corner given a wrong index.
        for c in corners
            .iter_mut()
            .filter(|c| c.index.1 == 2 && (2..=4).contains(&c.index.0))
        {
            let sign = if c.index.0 % 2 == 0 { 1.0 } else { -1.0 };
            c.pixel += Vector2::new(16.0, 16.0) * sign;
        }
        assert!(matches!(check_rows(&corners), Err(BoardError::Inconsistent(_))));
    }

    #[test]
    fn a_corner_off_the_smooth_grid_is_pruned() {
        let (_, truth) = view();
        let mut corners: Vec<BoardCorner> = truth
            .iter()
            .map(|&(index, pixel)| BoardCorner { index, pixel })
            .collect();
        let astray = corners.iter().position(|c| c.index == (3, 2)).unwrap();
        corners[astray].pixel += Vector2::new(9.0, 7.0);
        prune_off_grid(&mut corners).unwrap();
        assert_eq!(corners.len(), truth.len() - 1);
        assert!(corners.iter().all(|c| c.index != (3, 2)));
    }
}
