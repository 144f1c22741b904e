//! The nearest node of a growing tree, for the RRTs' one query per iteration.
//!
//! A bucketed k-d tree built by insertion (as kiddo's `KdTree`), written here for its leaves:
//! each keeps its points' coordinates as three `f32` lanes, scanned without a branch per point
//! (four points per SSE2 instruction on the baseline x86-64 target), and only the points whose
//! `f32` distance is within a proven rounding bound of the leaf's least are measured exactly in
//! `f64`. kiddo scans a leaf point by point in `f64` with a branch on each distance; on the
//! corridor's RRT its `nearest_one` was half of a plan (BENCHMARKS.md, planning v2). A leaf splits
//! at the median of its widest axis (kiddo cycles through the axes), which suits long halls.
//!
//! The answer is the node with the least exact `f64` squared distance, the lowest index among
//! equals (a point equal to one already held is not indexed: the earlier one answers for it).

use nalgebra::Vector3;

/// Points per leaf (a multiple of [`LANES`]).
const BUCKET: usize = 128;
/// Distances compared per step of the branch-free scan.
const LANES: usize = 8;
/// `f32`'s unit roundoff, 2⁻²⁴.
const U: f32 = f32::EPSILON / 2.0;
/// A cell's computed squared distance times this is below its true one, and below the computed
/// distance of every point in it.
const CELL_SHRINK: f64 = 1.0 - 16.0 * f64::EPSILON;
/// Beyond this magnitude (m) the `f32` lanes could overflow: leaves are scanned in `f64`.
const F32_SAFE: f64 = 1e15;

#[derive(Debug, Clone)]
struct Leaf {
    x: [f32; BUCKET],
    y: [f32; BUCKET],
    z: [f32; BUCKET],
    id: [u32; BUCKET],
    len: usize,
}

impl Leaf {
    fn new() -> Self {
        // Unused lanes lie infinitely far: they never hold the least distance.
        Self {
            x: [f32::INFINITY; BUCKET],
            y: [f32::INFINITY; BUCKET],
            z: [f32::INFINITY; BUCKET],
            id: [0; BUCKET],
            len: 0,
        }
    }

    fn push(&mut self, p: &Vector3<f64>, id: u32) {
        let k = self.len;
        self.x[k] = p[0] as f32;
        self.y[k] = p[1] as f32;
        self.z[k] = p[2] as f32;
        self.id[k] = id;
        self.len += 1;
    }
}

#[derive(Debug, Clone, Copy)]
enum Node {
    /// Points with `p[dim] < split` are under `left`, the others under `right`.
    Stem {
        dim: usize,
        split: f64,
        left: u32,
        right: u32,
    },
    Leaf(u32),
}

/// Nearest-point index over the positions of a tree (indices into the caller's `pos`).
#[derive(Debug, Clone)]
pub(crate) struct NodeIndex {
    nodes: Vec<Node>,
    leaves: Vec<Leaf>,
    /// Largest coordinate magnitude held, m (bounds the `f32` rounding).
    max_abs: f64,
    /// The traversal's stack, kept between queries.
    stack: Vec<Pending>,
    /// A leaf's squared `f32` distances, kept between queries (not filled anew for each).
    dist: Vec<[f32; LANES]>,
}

fn dist2(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let (dx, dy, dz) = (a[0] - b[0], a[1] - b[1], a[2] - b[2]);
    dx * dx + dy * dy + dz * dz
}

impl NodeIndex {
    /// An index without buffers (it allocates nothing; [`NodeIndex::clear`] makes it usable).
    pub(crate) fn empty() -> Self {
        Self {
            nodes: Vec::new(),
            leaves: Vec::new(),
            max_abs: 0.0,
            stack: Vec::new(),
            dist: Vec::new(),
        }
    }

    /// An empty index with room for about `points` points.
    pub(crate) fn with_capacity(points: usize) -> Self {
        let leaves = points / (BUCKET / 2) + 1;
        let mut leaf_vec = Vec::with_capacity(leaves);
        leaf_vec.push(Leaf::new());
        let mut nodes = Vec::with_capacity(2 * leaves);
        nodes.push(Node::Leaf(0));
        Self {
            nodes,
            leaves: leaf_vec,
            max_abs: 0.0,
            stack: Vec::with_capacity(64),
            dist: vec![[0.0; LANES]; BUCKET / LANES],
        }
    }

    /// Bytes its buffers hold (their capacities).
    pub(crate) fn heap_bytes(&self) -> usize {
        self.nodes.capacity() * std::mem::size_of::<Node>()
            + self.leaves.capacity() * std::mem::size_of::<Leaf>()
            + self.stack.capacity() * std::mem::size_of::<Pending>()
            + self.dist.capacity() * std::mem::size_of::<[f32; LANES]>()
    }

    /// Empties the index, keeping its buffers (a spare tree's, for the next plan).
    pub(crate) fn clear(&mut self) {
        self.nodes.clear();
        self.nodes.push(Node::Leaf(0));
        self.leaves.truncate(1);
        if self.leaves.is_empty() {
            self.leaves.push(Leaf::new());
        }
        self.dist.resize(BUCKET / LANES, [0.0; LANES]);
        let leaf = &mut self.leaves[0];
        // Lanes from `len` on are already unused (infinitely far).
        let len = leaf.len;
        for lane in [&mut leaf.x, &mut leaf.y, &mut leaf.z] {
            lane[..len].fill(f32::INFINITY);
        }
        leaf.len = 0;
        self.max_abs = 0.0;
    }

    /// Indexes `pos[id]` (every earlier `pos[i]` it was given stays as it was).
    pub(crate) fn add(&mut self, pos: &[Vector3<f64>], id: u32) {
        let p = pos[id as usize];
        for v in p.iter() {
            if v.abs() > self.max_abs {
                self.max_abs = v.abs();
            }
        }
        let mut n = 0;
        loop {
            match self.nodes[n] {
                Node::Stem {
                    dim,
                    split,
                    left,
                    right,
                } => n = if p[dim] < split { left } else { right } as usize,
                Node::Leaf(l) => {
                    let l = l as usize;
                    if self.leaves[l].len < BUCKET {
                        self.leaves[l].push(&p, id);
                        return;
                    }
                    if !self.split(n, l, pos, &p) {
                        // Every point of the leaf equals `p`: the earliest answers for it.
                        return;
                    }
                    // `n` is now a stem whose side for `p` has room.
                }
            }
        }
    }

    /// Splits the full leaf `l` (node `n`) so that the side `p` falls on has room. False when
    /// the leaf's points and `p` are all one point (nothing to split).
    fn split(&mut self, n: usize, l: usize, pos: &[Vector3<f64>], p: &Vector3<f64>) -> bool {
        let leaf = &self.leaves[l];
        let ids = leaf.id;
        // The axis of widest spread, read from the f32 lanes (any axis keeps the index exact;
        // the widest keeps it shallow).
        let p32 = [p.x as f32, p.y as f32, p.z as f32];
        let mut dim = 0;
        let mut widest = -1.0f32;
        for (d, lane) in [&leaf.x, &leaf.y, &leaf.z].into_iter().enumerate() {
            let (mut lo, mut hi) = (p32[d], p32[d]);
            for &v in lane.iter() {
                lo = if v < lo { v } else { lo };
                hi = if v > hi { v } else { hi };
            }
            if hi - lo > widest {
                widest = hi - lo;
                dim = d;
            }
        }
        // Rounded lanes can hide a spread the exact values have: the other axes follow.
        let Some((dim, split)) = [dim, (dim + 1) % 3, (dim + 2) % 3]
            .into_iter()
            .find_map(|d| split_value(&ids, pos, p, d).map(|v| (d, v)))
        else {
            return false;
        };
        let (mut a, mut b) = (Leaf::new(), Leaf::new());
        for &id in &ids {
            let q = &pos[id as usize];
            if q[dim] < split {
                a.push(q, id);
            } else {
                b.push(q, id);
            }
        }
        self.leaves[l] = a;
        let lb = self.leaves.len() as u32;
        self.leaves.push(b);
        let left = self.nodes.len() as u32;
        self.nodes.push(Node::Leaf(l as u32));
        self.nodes.push(Node::Leaf(lb));
        self.nodes[n] = Node::Stem {
            dim,
            split,
            left,
            right: left + 1,
        };
        true
    }

    /// The index of the point nearest `q` (`None` when empty).
    pub(crate) fn nearest(&mut self, pos: &[Vector3<f64>], q: &Vector3<f64>) -> Option<u32> {
        let m = q
            .iter()
            .fold(self.max_abs, |m, v| if v.abs() > m { v.abs() } else { m });
        let query = Query {
            pos,
            q,
            q32: [q.x as f32, q.y as f32, q.z as f32],
            // Per axis, |Δx_f32 − Δx| ≤ 2u(|x| + |q|)(1 + u) ≤ 4uM(1 + u): `delta` is twice that.
            delta: 8.0 * U * m as f32,
            fast: m <= F32_SAFE,
        };
        let mut best = (f64::INFINITY, u32::MAX);
        // Depth-first, nearer side first, on an explicit stack (a tree grown in order along a
        // hall is deep: no recursion).
        let stack = &mut self.stack;
        stack.clear();
        // The root is visited first without going through the stack (its pop would wait on the
        // push's stores).
        let mut next = Some(Pending {
            node: 0,
            rd: 0.0,
            off: [0.0; 3],
        });
        while let Some(Pending { mut node, rd, off }) = next.take().or_else(|| stack.pop()) {
            if rd > best.0 {
                continue;
            }
            // Down the nearer sides to a leaf, leaving the farther ones on the stack.
            while let Node::Stem {
                dim,
                split,
                left,
                right,
            } = self.nodes[node as usize]
            {
                let (near, far) = if q[dim] < split {
                    (left, right)
                } else {
                    (right, left)
                };
                let new = (q[dim] - split).abs();
                // Selects, not `off[dim]`: indexing by `dim` would send `off` through memory.
                let [o0, o1, o2] = off;
                let far_off = [
                    if dim == 0 { new } else { o0 },
                    if dim == 1 { new } else { o1 },
                    if dim == 2 { new } else { o2 },
                ];
                // The far cell's squared distance, summed afresh and shrunk by more than its
                // rounding (each offset within 1 ulp, each square and sum within 1 more): no
                // point whose computed distance is below the best is ever cut off.
                let far_rd =
                    (far_off[0] * far_off[0] + far_off[1] * far_off[1] + far_off[2] * far_off[2])
                        * CELL_SHRINK;
                if far_rd <= best.0 {
                    stack.push(Pending {
                        node: far,
                        rd: far_rd,
                        off: far_off,
                    });
                }
                node = near;
            }
            let Node::Leaf(l) = self.nodes[node as usize] else {
                continue;
            };
            let leaf = &self.leaves[l as usize];
            if query.fast {
                scan_f32(leaf, &query, &mut self.dist, &mut best);
            } else {
                for &id in &leaf.id[..leaf.len] {
                    consider(id, pos, q, &mut best);
                }
            }
        }
        (best.1 != u32::MAX).then_some(best.1)
    }
}

/// A subtree still to visit: its node, and the squared distance from the query to its cell (a
/// lower bound on its points' distances) with the per-axis offsets that make it.
#[derive(Debug, Clone, Copy)]
struct Pending {
    node: u32,
    rd: f64,
    off: [f64; 3],
}

/// One nearest-point query.
struct Query<'a> {
    pos: &'a [Vector3<f64>],
    q: &'a Vector3<f64>,
    q32: [f32; 3],
    /// Twice the bound on one axis's `f32` difference error, m.
    delta: f32,
    /// The `f32` lanes are safe at these magnitudes.
    fast: bool,
}

/// Where to split the leaf points `ids` and `p` along `dim`: their median, or, if nothing lies
/// below it, the least value above their minimum, so that both sides are non-empty; `None` when
/// they are all one value along `dim`.
fn split_value(
    ids: &[u32; BUCKET],
    pos: &[Vector3<f64>],
    p: &Vector3<f64>,
    dim: usize,
) -> Option<f64> {
    let mut vals = [0.0; BUCKET + 1];
    for (v, &id) in vals.iter_mut().zip(ids) {
        *v = pos[id as usize][dim];
    }
    vals[BUCKET] = p[dim];
    let least = vals
        .iter()
        .fold(f64::INFINITY, |a, &v| if v < a { v } else { a });
    let (_, &mut median, _) = vals.select_nth_unstable_by(BUCKET / 2, f64::total_cmp);
    if median > least {
        return Some(median);
    }
    let above = vals.iter().fold(
        f64::INFINITY,
        |a, &v| if v > least && v < a { v } else { a },
    );
    above.is_finite().then_some(above)
}

/// Measures `pos[id]` exactly and keeps it if nearer (or as near with a lower index).
#[inline]
fn consider(id: u32, pos: &[Vector3<f64>], q: &Vector3<f64>, best: &mut (f64, u32)) {
    let d = dist2(&pos[id as usize], q);
    if d < best.0 || (d == best.0 && id < best.1) {
        *best = (d, id);
    }
}

/// The leaf's candidates for `best`: squared `f32` distances in lanes, their least `m`, then
/// the exact distance of each point within the rounding bound of `m`.
///
/// With `s` a computed distance (`√d₃₂`) and `t` the exact one, `|s − t| ≤ √3·delta/2 + 3u·t`
/// (per-axis error, then the sum's and root's relative error). The exact nearest `i` of the
/// leaf has `t_i ≤ t_j` for the point `j` of least `s` (`r = s_j`), so `s_i ≤ r + 2e` with
/// `e = 2·delta + 16u·r` (above twice the two terms): every point beyond `(r + 2e)²` is farther
/// than `j`, and no point is nearer than `r − e`.
#[inline]
fn scan_f32(leaf: &Leaf, query: &Query, d: &mut [[f32; LANES]], best: &mut (f64, u32)) {
    let (q32, delta) = (&query.q32, query.delta);
    // Only the chunks that hold points (a young tree's leaves are part full).
    let chunks = leaf.len.div_ceil(LANES);
    let mut lanes = [f32::INFINITY; LANES];
    for (c, dc) in d.iter_mut().enumerate().take(chunks) {
        for (j, (dk, m)) in dc.iter_mut().zip(lanes.iter_mut()).enumerate() {
            let k = c * LANES + j;
            let (dx, dy, dz) = (leaf.x[k] - q32[0], leaf.y[k] - q32[1], leaf.z[k] - q32[2]);
            let v = dx * dx + dy * dy + dz * dz;
            *dk = v;
            *m = if v < *m { v } else { *m };
        }
    }
    let least = lanes
        .iter()
        .fold(f32::INFINITY, |a, &v| if v < a { v } else { a });
    if !least.is_finite() {
        return; // an empty leaf
    }
    // The bounds below in squared form, with √least ≤ max(least, 1) in place of the root (no
    // square root on the query's critical path): (r + 2e)² ≤ reach, (r − e)² ≥ lower.
    let rb = if least > 1.0 { least } else { 1.0 };
    let (grow, shrink) = (1.0 + 32.0 * U, 1.0 - 16.0 * U);
    let lower = least * shrink * shrink - 4.0 * delta * rb;
    if f64::from(lower) > best.0 {
        return;
    }
    let reach = least * grow * grow + 8.0 * delta * rb * grow + 16.0 * delta * delta;
    for (c, chunk) in d.iter().enumerate().take(chunks) {
        if chunk.iter().fold(false, |a, &v| a | (v <= reach)) {
            for (j, &v) in chunk.iter().enumerate() {
                if v <= reach {
                    consider(leaf.id[c * LANES + j], query.pos, query.q, best);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The brute-force answer: least exact squared distance, lowest index among equals.
    fn brute(pos: &[Vector3<f64>], q: &Vector3<f64>) -> Option<u32> {
        (0..pos.len() as u32).min_by(|&a, &b| {
            dist2(&pos[a as usize], q)
                .total_cmp(&dist2(&pos[b as usize], q))
                .then(a.cmp(&b))
        })
    }

    fn check(pos: &[Vector3<f64>], queries: &[Vector3<f64>]) {
        let mut index = NodeIndex::with_capacity(16);
        for (i, q) in queries.iter().enumerate() {
            if i < pos.len() {
                index.add(pos, i as u32);
            }
            let held = &pos[..(i + 1).min(pos.len())];
            assert_eq!(index.nearest(held, q), brute(held, q), "query {i} {q:?}");
        }
    }

    #[test]
    fn a_cleared_index_answers_as_a_new_one() {
        // A spare tree's index: grown past a split, cleared, grown again on other points.
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut draw = |n: usize| -> Vec<Vector3<f64>> {
            (0..n)
                .map(|_| Vector3::from_fn(|_, _| rng.gen_range(-5.0..5.0)))
                .collect()
        };
        let (first, pos, queries) = (draw(700), draw(300), draw(400));
        for reuse in [NodeIndex::with_capacity(16), NodeIndex::empty()] {
            let mut index = reuse;
            index.clear();
            for i in 0..first.len() {
                index.add(&first, i as u32);
            }
            index.clear();
            for (i, q) in queries.iter().enumerate() {
                if i < pos.len() {
                    index.add(&pos, i as u32);
                }
                let held = &pos[..(i + 1).min(pos.len())];
                assert_eq!(index.nearest(held, q), brute(held, q), "query {i} {q:?}");
            }
        }
    }

    #[test]
    fn nearest_is_the_brute_force_answer_as_the_tree_grows() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for (scale, offset) in [
            (1.0, 0.0),
            (12.0, 0.0),
            (30.0, -15.0),
            (1e-3, 1e3),
            (1e6, 0.0),
        ] {
            let draw = |rng: &mut ChaCha8Rng| {
                Vector3::from_fn(|k, _| offset + scale * rng.gen_range(0.0..[1.0, 0.2, 0.1][k]))
            };
            let pos: Vec<Vector3<f64>> = (0..2000).map(|_| draw(&mut rng)).collect();
            let queries: Vec<Vector3<f64>> = (0..2500).map(|_| draw(&mut rng)).collect();
            check(&pos, &queries);
        }
    }

    #[test]
    fn near_ties_and_points_on_the_splits_are_resolved_exactly() {
        // A lattice (many equal coordinates, points on every split) and queries a rounding
        // step off its points: the f32 lanes cannot tell such points apart, the f64 check must.
        let pos: Vec<Vector3<f64>> = (0..1000)
            .map(|i| {
                Vector3::new(
                    (i % 10) as f64 * 0.1,
                    ((i / 10) % 10) as f64 * 0.1,
                    (i / 100) as f64 * 0.1,
                )
            })
            .collect();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let queries: Vec<Vector3<f64>> = (0..3000)
            .map(|i| {
                let p = pos[rng.gen_range(0..pos.len())];
                let tiny = [1e-12, -1e-12, 3e-9][i % 3];
                Vector3::new(p.x + tiny, p.y + 0.05 * (i % 2) as f64, p.z - tiny)
            })
            .collect();
        check(&pos, &queries);
    }

    #[test]
    fn repeated_points_never_stall_the_index() {
        // More copies of one point than a leaf holds, then of a second: the earliest copy
        // answers, and every insert ends.
        let n = 3 * BUCKET;
        let mut pos = vec![Vector3::new(1.0, 2.0, 3.0); n];
        pos.extend(vec![Vector3::new(1.0, 2.0, 3.5); n]);
        let mut index = NodeIndex::with_capacity(16);
        for i in 0..pos.len() {
            index.add(&pos, i as u32);
        }
        assert_eq!(index.nearest(&pos, &Vector3::new(1.0, 2.0, 3.1)), Some(0));
        assert_eq!(
            index.nearest(&pos, &Vector3::new(1.0, 2.0, 3.4)),
            Some(n as u32)
        );
        assert_eq!(
            NodeIndex::with_capacity(1).nearest(&[], &Vector3::zeros()),
            None
        );
    }

    #[test]
    fn points_closer_than_f32_resolution_are_split_and_told_apart() {
        // At 1000 m, f32 steps by 6e-5 m: these points are one point in the lanes, the split
        // must find their spread in f64 (on y here, after x and z show none).
        let pos: Vec<Vector3<f64>> = (0..4 * BUCKET)
            .map(|i| Vector3::new(1000.0, 1000.0 + i as f64 * 1e-9, 1000.0))
            .collect();
        let queries: Vec<Vector3<f64>> = (0..4 * BUCKET)
            .map(|i| {
                Vector3::new(
                    1000.0,
                    1000.0 + (4 * BUCKET - i) as f64 * 1e-9 + 3e-10,
                    1000.0,
                )
            })
            .collect();
        check(&pos, &queries);
    }

    /// A tie on a cell's corner: both points are 1 + 2⁻⁵² away (squared) and the earlier must
    /// win, though the corner's cell bound, built split by split, rounds to 1 + 2⁻⁵¹ (found by a
    /// review's search; the bound is now summed afresh and shrunk).
    #[test]
    fn a_tie_on_a_cell_corner_keeps_the_earlier_point() {
        let s = (0.6 * f64::EPSILON).sqrt();
        let mut pos = vec![Vector3::new(s, s, 1.0), Vector3::new(1.0, s, 0.0)];
        pos.extend((0..63).map(|i| Vector3::new(5.0, 5.0, -3.0 + 0.05 * i as f64)));
        pos.extend((0..64).map(|i| Vector3::new(5.0, 5.0, 1.5 + 0.05 * i as f64)));
        pos.extend(
            (0..64).map(|i| Vector3::new(-10.0 + 0.1 * i as f64, 5.0, 1.5 + 0.01 * i as f64)),
        );
        pos.extend(
            (0..64).map(|i| Vector3::new(5.0, -20.0 + 0.2 * i as f64, 1.5 + 0.01 * i as f64)),
        );
        let mut index = NodeIndex::with_capacity(16);
        for i in 0..pos.len() {
            index.add(&pos, i as u32);
        }
        let q = Vector3::zeros();
        assert_eq!(dist2(&pos[0], &q), dist2(&pos[1], &q));
        assert_eq!(index.nearest(&pos, &q), brute(&pos, &q));
        assert_eq!(index.nearest(&pos, &q), Some(0));
    }

    /// Distances that overflow to infinity all tie: the earliest point answers (a bound of
    /// ∞ − ∞ once pruned every subtree).
    #[test]
    fn overflowing_distances_tie_and_the_earliest_answers() {
        let mut pos = vec![Vector3::new(3e154, 0.0, 0.0)];
        pos.extend((1..400).map(|i| Vector3::new(2e154 + i as f64 * 1e150, 0.0, 0.0)));
        let mut index = NodeIndex::with_capacity(16);
        for i in 0..pos.len() {
            index.add(&pos, i as u32);
        }
        assert_eq!(index.nearest(&pos, &Vector3::zeros()), Some(0));
    }

    #[test]
    fn huge_coordinates_fall_back_to_exact_scans() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let pos: Vec<Vector3<f64>> = (0..300)
            .map(|_| Vector3::from_fn(|_, _| rng.gen_range(-1e20..1e20)))
            .collect();
        let queries: Vec<Vector3<f64>> = (0..400)
            .map(|_| Vector3::from_fn(|_, _| rng.gen_range(-1e20..1e20)))
            .collect();
        check(&pos, &queries);
    }
}
