//! Minimum s-t cut for the boundary step's alpha-expansion moves ([`super::boundary`]), by the
//! Boykov-Kolmogorov maximum-flow algorithm (Boykov and Kolmogorov 2004, "An experimental
//! comparison of min-cut/max-flow algorithms for energy minimization in vision").
//!
//! Two search trees grow from the source and the sink over residual arcs; where they touch,
//! the path is augmented, and the nodes cut off by saturated arcs (orphans) look for a new
//! parent in their tree. The trees are kept from one augmentation to the next, which on the
//! moves' grid-like face graphs (short paths, many of them) is several times faster than
//! Dinic's breadth-first phases (kept as the tests' reference).
//!
//! The cut returned does not depend on which maximum flow was found: it is the set of nodes
//! that can still reach the sink in the residual graph, the smallest sink side of all minimum
//! cuts. No max-flow crate is in the package lists. Sequential and in a fixed order: the same
//! graph gives the same cut whatever the thread count.

use std::collections::VecDeque;

/// Residual capacities at or below this count as saturated.
const EPS: f64 = 1e-12;

/// `parent` of a node in no tree.
const FREE: u32 = u32::MAX;
/// `parent` of a tree's root: a node whose terminal arc has residual capacity.
const TERMINAL: u32 = u32::MAX - 1;
/// `parent` of a node whose arc to its parent just saturated.
const ORPHAN: u32 = u32::MAX - 2;

/// A flow network over inner nodes `0..n` plus an implicit source and sink. Arc `a` runs
/// from `head[a ^ 1]` to `head[a]`; its reverse is `a ^ 1`. [`FlowGraph::reset`] reuses the
/// buffers for the next graph (one alpha-expansion move after another).
pub struct FlowGraph {
    nodes: usize,
    head: Vec<u32>,
    /// Residual capacity of each arc.
    residual: Vec<f64>,
    /// Residual terminal capacity of each node: > 0 from the source, < 0 to the sink.
    terminal: Vec<f64>,
    /// Arcs out of each node, compressed: node u's arcs are `out[first[u]..first[u + 1]]`.
    first: Vec<u32>,
    out: Vec<u32>,
    /// Search trees: each node's arc towards its parent (from the node to the parent), or
    /// one of [`FREE`], [`TERMINAL`], [`ORPHAN`]; the tree it is in; and the distance
    /// heuristic of the paper (`stamp`: the augmentation at which `dist`, the number of nodes
    /// to the root, was last known correct).
    parent: Vec<u32>,
    in_sink_tree: Vec<bool>,
    stamp: Vec<u64>,
    dist: Vec<u32>,
    time: u64,
    /// Nodes whose free neighbours are still to be claimed, first in first out.
    active: VecDeque<u32>,
    queued: Vec<bool>,
    orphans: VecDeque<u32>,
}

impl FlowGraph {
    /// `n` inner nodes and no arcs.
    pub fn new(n: usize) -> Self {
        let mut g = FlowGraph {
            nodes: 0,
            head: Vec::new(),
            residual: Vec::new(),
            terminal: Vec::new(),
            first: Vec::new(),
            out: Vec::new(),
            parent: Vec::new(),
            in_sink_tree: Vec::new(),
            stamp: Vec::new(),
            dist: Vec::new(),
            time: 0,
            active: VecDeque::new(),
            queued: Vec::new(),
            orphans: VecDeque::new(),
        };
        g.reset(n);
        g
    }

    /// Empty the graph to `n` inner nodes and no arcs, keeping the allocations.
    pub fn reset(&mut self, n: usize) {
        self.nodes = n;
        self.head.clear();
        self.residual.clear();
        self.terminal.clear();
        self.terminal.resize(n, 0.0);
    }

    /// Terminal capacities of node `p`: `to_sink_side` is paid when p ends on the sink side
    /// (source arc), `to_source_side` when it stays on the source side (sink arc). Only their
    /// difference matters to the cut; both are paid in part by every cut.
    pub fn add_terminal(&mut self, p: usize, to_source_side: f64, to_sink_side: f64) {
        self.terminal[p] += to_sink_side - to_source_side;
    }

    /// Arc p -> q, paid when p is on the source side and q on the sink side.
    pub fn add_pair(&mut self, p: usize, q: usize, cap: f64) {
        if cap > 0.0 {
            self.head.push(q as u32);
            self.residual.push(cap);
            self.head.push(p as u32);
            self.residual.push(0.0);
        }
    }

    /// Maximum flow, then the minimum cut's sink side: `true` for the nodes that can still
    /// reach the sink in the residual graph (the smallest sink side, so ties leave a node on
    /// the source side).
    pub fn min_cut_sink_side(&mut self) -> Vec<bool> {
        self.index_arcs();
        self.plant_trees();
        let mut current: Option<usize> = None;
        loop {
            let resumed = current.take().filter(|&i| {
                self.queued[i] = false;
                self.parent[i] != FREE
            });
            let Some(i) = resumed.or_else(|| self.next_active()) else { break };
            let bridge = self.grow(i);
            self.time += 1;
            if let Some(bridge) = bridge {
                // i may have more paths to the other tree: grow from it again next.
                self.queued[i] = true;
                current = Some(i);
                self.augment(bridge);
                self.adopt_orphans();
            }
        }
        self.reaching_sink()
    }

    /// Build `first` / `out` from the arc list: each node's arcs in the order added.
    fn index_arcs(&mut self) {
        let n = self.nodes;
        self.first.clear();
        self.first.resize(n + 1, 0);
        for a in 0..self.head.len() {
            self.first[self.head[a ^ 1] as usize + 1] += 1;
        }
        for u in 0..n {
            self.first[u + 1] += self.first[u];
        }
        self.out.clear();
        self.out.resize(self.head.len(), 0);
        let mut fill: Vec<u32> = self.first[..n].to_vec();
        for a in 0..self.head.len() {
            let u = self.head[a ^ 1] as usize;
            self.out[fill[u] as usize] = a as u32;
            fill[u] += 1;
        }
    }

    /// Every node with terminal capacity is a root of its tree and active; the rest are free.
    fn plant_trees(&mut self) {
        let n = self.nodes;
        self.parent.clear();
        self.parent.resize(n, FREE);
        self.in_sink_tree.clear();
        self.in_sink_tree.resize(n, false);
        self.stamp.clear();
        self.stamp.resize(n, 0);
        self.dist.clear();
        self.dist.resize(n, 0);
        self.queued.clear();
        self.queued.resize(n, false);
        self.active.clear();
        self.orphans.clear();
        self.time = 0;
        for i in 0..n {
            let t = self.terminal[i];
            if t.abs() > EPS {
                self.parent[i] = TERMINAL;
                self.in_sink_tree[i] = t < 0.0;
                self.dist[i] = 1;
                self.set_active(i);
            }
        }
    }

    fn set_active(&mut self, i: usize) {
        if !self.queued[i] {
            self.queued[i] = true;
            self.active.push_back(i as u32);
        }
    }

    /// The next active node still in a tree.
    fn next_active(&mut self) -> Option<usize> {
        while let Some(i) = self.active.pop_front() {
            let i = i as usize;
            self.queued[i] = false;
            if self.parent[i] != FREE {
                return Some(i);
            }
        }
        None
    }

    /// Residual capacity along arc `a` in the direction flow takes in a tree: away from the
    /// root in the source tree, towards it in the sink tree.
    fn tree_residual(&self, a: usize, sink_tree: bool) -> f64 {
        if sink_tree {
            self.residual[a ^ 1]
        } else {
            self.residual[a]
        }
    }

    /// Growth stage: node i's tree claims its free neighbours over residual arcs. Returns the
    /// arc from the source tree to the sink tree where the trees touch, if they do.
    fn grow(&mut self, i: usize) -> Option<usize> {
        let sink_tree = self.in_sink_tree[i];
        for k in self.first[i] as usize..self.first[i + 1] as usize {
            let a = self.out[k] as usize;
            if self.tree_residual(a, sink_tree) <= EPS {
                continue;
            }
            let j = self.head[a] as usize;
            if self.parent[j] == FREE {
                self.in_sink_tree[j] = sink_tree;
                self.parent[j] = (a ^ 1) as u32;
                self.stamp[j] = self.stamp[i];
                self.dist[j] = self.dist[i] + 1;
                self.set_active(j);
            } else if self.in_sink_tree[j] != sink_tree {
                return Some(if sink_tree { a ^ 1 } else { a });
            } else if self.stamp[j] <= self.stamp[i] && self.dist[j] > self.dist[i] {
                // A shorter path to the root for j (the paper's distance heuristic).
                self.parent[j] = (a ^ 1) as u32;
                self.stamp[j] = self.stamp[i];
                self.dist[j] = self.dist[i] + 1;
            }
        }
        None
    }

    /// Augmentation stage: push the bottleneck along source root -> bridge -> sink root;
    /// nodes below arcs it saturates become orphans.
    fn augment(&mut self, bridge: usize) {
        let source_end = self.head[bridge ^ 1] as usize;
        let sink_end = self.head[bridge] as usize;
        let mut pushed = self.residual[bridge];
        let mut i = source_end;
        while self.parent[i] != TERMINAL {
            let a = self.parent[i] as usize;
            pushed = pushed.min(self.residual[a ^ 1]);
            i = self.head[a] as usize;
        }
        pushed = pushed.min(self.terminal[i]);
        let mut i = sink_end;
        while self.parent[i] != TERMINAL {
            let a = self.parent[i] as usize;
            pushed = pushed.min(self.residual[a]);
            i = self.head[a] as usize;
        }
        pushed = pushed.min(-self.terminal[i]);

        self.residual[bridge] -= pushed;
        self.residual[bridge ^ 1] += pushed;
        let mut i = source_end;
        while self.parent[i] != TERMINAL {
            let a = self.parent[i] as usize;
            self.residual[a] += pushed;
            self.residual[a ^ 1] -= pushed;
            if self.residual[a ^ 1] <= EPS {
                self.make_orphan_front(i);
            }
            i = self.head[a] as usize;
        }
        self.terminal[i] -= pushed;
        if self.terminal[i] <= EPS {
            self.make_orphan_front(i);
        }
        let mut i = sink_end;
        while self.parent[i] != TERMINAL {
            let a = self.parent[i] as usize;
            self.residual[a ^ 1] += pushed;
            self.residual[a] -= pushed;
            if self.residual[a] <= EPS {
                self.make_orphan_front(i);
            }
            i = self.head[a] as usize;
        }
        self.terminal[i] += pushed;
        if self.terminal[i] >= -EPS {
            self.make_orphan_front(i);
        }
    }

    fn make_orphan_front(&mut self, i: usize) {
        self.parent[i] = ORPHAN;
        self.orphans.push_front(i as u32);
    }

    /// Adoption stage: every orphan takes the neighbour in its tree closest to the root as
    /// its parent, or, having none, leaves the tree and orphans its children.
    fn adopt_orphans(&mut self) {
        while let Some(i) = self.orphans.pop_front() {
            self.adopt(i as usize);
        }
    }

    fn adopt(&mut self, i: usize) {
        let sink_tree = self.in_sink_tree[i];
        let mut best: Option<(usize, u32)> = None;
        for k in self.first[i] as usize..self.first[i + 1] as usize {
            let a = self.out[k] as usize;
            // Flow would come to i over a's reverse in the source tree, leave over a in the sink tree.
            if self.tree_residual(a ^ 1, sink_tree) <= EPS {
                continue;
            }
            let j = self.head[a] as usize;
            if self.parent[j] == FREE || self.in_sink_tree[j] != sink_tree {
                continue;
            }
            if let Some(d) = self.root_distance(j) {
                if !matches!(best, Some((_, shortest)) if shortest <= d) {
                    best = Some((a, d));
                }
                self.stamp_path(j, d);
            }
        }
        if let Some((a, d)) = best {
            self.parent[i] = a as u32;
            self.stamp[i] = self.time;
            self.dist[i] = d + 1;
            return;
        }
        for k in self.first[i] as usize..self.first[i + 1] as usize {
            let a = self.out[k] as usize;
            let j = self.head[a] as usize;
            let pj = self.parent[j];
            if pj == FREE || self.in_sink_tree[j] != sink_tree {
                continue;
            }
            if self.tree_residual(a ^ 1, sink_tree) > EPS {
                // j may reach i again once i has a new parent.
                self.set_active(j);
            }
            if pj != TERMINAL && pj != ORPHAN && self.head[pj as usize] as usize == i {
                self.parent[j] = ORPHAN;
                self.orphans.push_back(j as u32);
            }
        }
        self.parent[i] = FREE;
    }

    /// Number of nodes from j to its tree's root (both counted), or `None` when the path
    /// meets an orphan. Roots met are stamped with the current time.
    fn root_distance(&mut self, mut j: usize) -> Option<u32> {
        let mut d = 0;
        loop {
            if self.stamp[j] == self.time {
                return Some(d + self.dist[j]);
            }
            let a = self.parent[j];
            d += 1;
            if a == TERMINAL {
                self.stamp[j] = self.time;
                self.dist[j] = 1;
                return Some(d);
            }
            if a == ORPHAN || a == FREE {
                return None;
            }
            j = self.head[a as usize] as usize;
        }
    }

    /// Record the distances along j's path to its root, found to be `d` at j.
    fn stamp_path(&mut self, mut j: usize, mut d: u32) {
        while self.stamp[j] != self.time {
            self.stamp[j] = self.time;
            self.dist[j] = d;
            d -= 1;
            j = self.head[self.parent[j] as usize] as usize;
        }
    }

    /// Nodes from which the sink is reachable over residual arcs.
    fn reaching_sink(&mut self) -> Vec<bool> {
        let mut reach = vec![false; self.nodes];
        let queue = &mut self.active;
        queue.clear();
        for (i, &t) in self.terminal.iter().enumerate() {
            if t < -EPS {
                reach[i] = true;
                queue.push_back(i as u32);
            }
        }
        while let Some(v) = queue.pop_front() {
            let v = v as usize;
            for &a in &self.out[self.first[v] as usize..self.first[v + 1] as usize] {
                // a runs v -> u; the residual arc u -> v is its reverse.
                let u = self.head[a as usize] as usize;
                if !reach[u] && self.residual[a as usize ^ 1] > EPS {
                    reach[u] = true;
                    queue.push_back(u as u32);
                }
            }
        }
        reach
    }
}

/// Dinic's algorithm, the flow used before: the reference the tests check against.
#[cfg(test)]
mod dinic {
    use super::EPS;

    struct Edge {
        to: usize,
        cap: f64,
    }

    /// A flow network over nodes `0..n` plus a source and a sink. [`Dinic::reset`] reuses
    /// its buffers for the next graph (one alpha-expansion move after another).
    pub struct Dinic {
        edges: Vec<Edge>,
        /// Edges out of each node in insertion order, compressed: node u's edge ids are
        /// `incident[first[u]..first[u + 1]]` (built by [`Dinic::index_edges`]).
        first: Vec<usize>,
        incident: Vec<usize>,
        nodes: usize,
        source: usize,
        sink: usize,
        /// Scratch of the searches, kept to reuse their allocations.
        level: Vec<usize>,
        next: Vec<usize>,
        queue: std::collections::VecDeque<usize>,
        path: Vec<usize>,
    }

    impl Dinic {
        /// `n` inner nodes; the source is node `n`, the sink `n + 1`.
        pub fn new(n: usize) -> Self {
            let mut g = Dinic {
                edges: Vec::new(),
                first: Vec::new(),
                incident: Vec::new(),
                nodes: 0,
                source: n,
                sink: n + 1,
                level: Vec::new(),
                next: Vec::new(),
                queue: std::collections::VecDeque::new(),
                path: Vec::new(),
            };
            g.reset(n);
            g
        }

        /// Empty the graph to `n` inner nodes and no edges, keeping the allocations.
        pub fn reset(&mut self, n: usize) {
            self.edges.clear();
            self.nodes = n + 2;
            self.source = n;
            self.sink = n + 1;
        }

        fn add_edge(&mut self, from: usize, to: usize, cap: f64, back_cap: f64) {
            self.edges.push(Edge { to, cap });
            self.edges.push(Edge { to: from, cap: back_cap });
        }

        /// Terminal edges of node `p`: `to_sink_side` is paid when p ends on the sink side
        /// (source edge), `to_source_side` when it stays on the source side (sink edge).
        pub fn add_terminal(&mut self, p: usize, to_source_side: f64, to_sink_side: f64) {
            if to_sink_side > 0.0 {
                self.add_edge(self.source, p, to_sink_side, 0.0);
            }
            if to_source_side > 0.0 {
                self.add_edge(p, self.sink, to_source_side, 0.0);
            }
        }

        /// Edge p -> q, paid when p is on the source side and q on the sink side.
        pub fn add_pair(&mut self, p: usize, q: usize, cap: f64) {
            if cap > 0.0 {
                self.add_edge(p, q, cap, 0.0);
            }
        }

        /// Maximum flow, then the minimum cut's sink side: `true` for the inner nodes that can
        /// still reach the sink in the residual graph (the smallest sink side, so ties leave a
        /// node on the source side).
        pub fn min_cut_sink_side(&mut self) -> Vec<bool> {
            self.index_edges();
            while self.levels() {
                self.next.clear();
                self.next.extend_from_slice(&self.first[..self.nodes]);
                self.path.clear();
                while self.augment() > EPS {}
            }
            let reach = self.reaching_sink();
            reach[..self.source].to_vec()
        }

        /// BFS levels from the source over residual edges into `self.level`; false once the sink
        /// is unreachable.
        fn levels(&mut self) -> bool {
            self.level.clear();
            self.level.resize(self.nodes, usize::MAX);
            self.queue.clear();
            self.queue.push_back(self.source);
            self.level[self.source] = 0;
            while let Some(u) = self.queue.pop_front() {
                for &e in &self.incident[self.first[u]..self.first[u + 1]] {
                    let v = self.edges[e].to;
                    if self.edges[e].cap > EPS && self.level[v] == usize::MAX {
                        self.level[v] = self.level[u] + 1;
                        self.queue.push_back(v);
                    }
                }
            }
            self.level[self.sink] != usize::MAX
        }

        /// One blocking-flow path search (iterative DFS along increasing levels); returns the
        /// flow pushed (0 when no path is left in this phase). The search resumes at the tail of
        /// the last path's first saturated edge: a restart from the source would walk the same
        /// unsaturated prefix again, since each node's `next` edge is unchanged along it.
        fn augment(&mut self) -> f64 {
            let mut u = self.path.last().map_or(self.source, |&e| self.edges[e].to);
            loop {
                if u == self.sink {
                    let edges = &mut self.edges;
                    let pushed =
                        self.path.iter().map(|&e| edges[e].cap).fold(f64::INFINITY, f64::min);
                    for &e in &self.path {
                        edges[e].cap -= pushed;
                        edges[e ^ 1].cap += pushed;
                    }
                    let saturated = self.path.iter().position(|&e| edges[e].cap <= EPS);
                    self.path.truncate(saturated.unwrap_or(self.path.len()));
                    return pushed;
                }
                match self.advance(u) {
                    Some(e) => {
                        self.path.push(e);
                        u = self.edges[e].to;
                    }
                    None => {
                        // Dead end: retreat one edge and skip it in this phase.
                        let Some(e) = self.path.pop() else { return 0.0 };
                        u = self.edges[e ^ 1].to;
                        self.next[u] += 1;
                    }
                }
            }
        }

        /// Build `first` / `incident` from the edge list: each node's edges in the order added.
        fn index_edges(&mut self) {
            self.first.clear();
            self.first.resize(self.nodes + 1, 0);
            for e in 0..self.edges.len() {
                self.first[self.edges[e ^ 1].to + 1] += 1;
            }
            for u in 0..self.nodes {
                self.first[u + 1] += self.first[u];
            }
            self.incident.clear();
            self.incident.resize(self.edges.len(), 0);
            self.next.clear();
            self.next.extend_from_slice(&self.first[..self.nodes]);
            for e in 0..self.edges.len() {
                let u = self.edges[e ^ 1].to;
                self.incident[self.next[u]] = e;
                self.next[u] += 1;
            }
        }

        /// The next admissible residual edge out of `u` in this phase, if any.
        fn advance(&mut self, u: usize) -> Option<usize> {
            while self.next[u] < self.first[u + 1] {
                let e = self.incident[self.next[u]];
                let v = self.edges[e].to;
                if self.edges[e].cap > EPS && self.level[v] == self.level[u] + 1 {
                    return Some(e);
                }
                self.next[u] += 1;
            }
            None
        }

        /// Nodes from which the sink is reachable over residual edges.
        fn reaching_sink(&mut self) -> Vec<bool> {
            let mut reach = vec![false; self.nodes];
            let queue = &mut self.queue;
            queue.clear();
            queue.push_back(self.sink);
            reach[self.sink] = true;
            while let Some(v) = queue.pop_front() {
                for &e in &self.incident[self.first[v]..self.first[v + 1]] {
                    // e runs v -> u; the residual edge u -> v is its pair e ^ 1.
                    let u = self.edges[e].to;
                    if !reach[u] && self.edges[e ^ 1].cap > EPS {
                        reach[u] = true;
                        queue.push_back(u);
                    }
                }
            }
            reach
        }
    }
}

#[cfg(test)]
mod tests {
    use super::dinic::Dinic;
    use super::*;

    #[test]
    fn cut_of_a_chain_takes_its_cheapest_edge() {
        // s -> 0 -> 1 -> 2 -> t with capacities 5, 2, 3 inside: the cut is 0->1, so nodes 1
        // and 2 are on the sink side.
        let mut g = FlowGraph::new(3);
        g.add_terminal(0, 0.0, 10.0);
        g.add_pair(0, 1, 2.0);
        g.add_pair(1, 2, 3.0);
        g.add_terminal(2, 10.0, 0.0);
        assert_eq!(g.min_cut_sink_side(), vec![false, true, true]);
    }

    #[test]
    fn ties_stay_on_the_source_side() {
        // One node paying 1 either way: the smallest sink side leaves it on the source side.
        let mut g = FlowGraph::new(1);
        g.add_terminal(0, 1.0, 1.0);
        assert_eq!(g.min_cut_sink_side(), vec![false]);
        // A chain whose two inner edges tie: the cut nearest the sink is taken.
        let mut g = FlowGraph::new(3);
        g.add_terminal(0, 0.0, 9.0);
        g.add_pair(0, 1, 2.0);
        g.add_pair(1, 2, 2.0);
        g.add_terminal(2, 9.0, 0.0);
        assert_eq!(g.min_cut_sink_side(), vec![false, false, true]);
    }

    /// A graph as the tests build it: terminal (to_source_side, to_sink_side) per node and
    /// pair arcs (p, q, capacity).
    struct Case {
        terminals: Vec<(f64, f64)>,
        pairs: Vec<(usize, usize, f64)>,
    }

    impl Case {
        fn cost(&self, sink: &[bool]) -> f64 {
            let unary: f64 =
                self.terminals.iter().zip(sink).map(|(&(s, t), &k)| if k { t } else { s }).sum();
            let pairs: f64 =
                self.pairs.iter().filter(|&&(p, q, _)| !sink[p] && sink[q]).map(|x| x.2).sum();
            unary + pairs
        }

        fn bk_cut(&self) -> Vec<bool> {
            let mut g = FlowGraph::new(7);
            g.reset(self.terminals.len());
            for (p, &(s, t)) in self.terminals.iter().enumerate() {
                g.add_terminal(p, s, t);
            }
            for &(p, q, w) in &self.pairs {
                g.add_pair(p, q, w);
            }
            g.min_cut_sink_side()
        }

        fn dinic_cut(&self) -> Vec<bool> {
            let mut g = Dinic::new(self.terminals.len());
            for (p, &(s, t)) in self.terminals.iter().enumerate() {
                g.add_terminal(p, s, t);
            }
            for &(p, q, w) in &self.pairs {
                g.add_pair(p, q, w);
            }
            g.min_cut_sink_side()
        }
    }

    /// Deterministic pseudo-random numbers (64-bit LCG, high bits).
    struct Lcg(u64);

    impl Lcg {
        fn below(&mut self, n: u64) -> u64 {
            self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (self.0 >> 33) % n
        }
    }

    /// Random graph: `rows` x `cols` grid (4-neighbours, both directions) plus a few random
    /// arcs; small integer capacities (so many ties), one side of each terminal zero as the
    /// boundary step builds them, or both sides set.
    fn random_case(rng: &mut Lcg, rows: usize, cols: usize, both_sides: bool) -> Case {
        let n = rows * cols;
        let cap = |rng: &mut Lcg| rng.below(5) as f64;
        let terminals = (0..n)
            .map(|_| {
                let (s, t) = (cap(rng), cap(rng));
                if both_sides {
                    (s, t)
                } else {
                    let low = s.min(t);
                    (s - low, t - low)
                }
            })
            .collect();
        let mut pairs = Vec::new();
        for r in 0..rows {
            for c in 0..cols {
                let p = r * cols + c;
                for q in [(c + 1 < cols).then_some(p + 1), (r + 1 < rows).then_some(p + cols)]
                    .into_iter()
                    .flatten()
                {
                    pairs.push((p, q, cap(rng)));
                    pairs.push((q, p, cap(rng)));
                }
            }
        }
        for _ in 0..n / 4 {
            let (p, q) = (rng.below(n as u64) as usize, rng.below(n as u64) as usize);
            if p != q {
                pairs.push((p, q, cap(rng)));
            }
        }
        Case { terminals, pairs }
    }

    #[test]
    fn random_grids_cut_as_the_reference_dinic_does() {
        let mut rng = Lcg(7);
        for round in 0..400 {
            let (rows, cols) = (1 + rng.below(12) as usize, 1 + rng.below(12) as usize);
            let case = random_case(&mut rng, rows, cols, round % 3 == 0);
            assert_eq!(case.bk_cut(), case.dinic_cut(), "round {round} ({rows} x {cols})");
        }
    }

    #[test]
    fn real_capacities_cut_as_the_reference_dinic_does() {
        // Costs of the boundary step's magnitude (sums of squared deviations) are not integers.
        let mut rng = Lcg(11);
        for round in 0..200 {
            let mut case = random_case(&mut rng, 2 + round % 9, 3 + round % 7, false);
            for (s, t) in &mut case.terminals {
                *s *= 0.37 + 1e-3 * rng.below(1000) as f64;
                *t *= 0.29 + 1e-3 * rng.below(1000) as f64;
            }
            for (_, _, w) in &mut case.pairs {
                *w *= 0.5;
            }
            let (bk, dinic) = (case.bk_cut(), case.dinic_cut());
            assert!((case.cost(&bk) - case.cost(&dinic)).abs() < 1e-9, "round {round}");
            assert_eq!(bk, dinic, "round {round}");
        }
    }

    #[test]
    fn small_graphs_give_the_smallest_minimum_sink_side() {
        // Every assignment checked: the cut costs the minimum, and its sink side is the
        // intersection of the sink sides of all minimum assignments.
        let mut rng = Lcg(3);
        for round in 0..300 {
            let (rows, cols) = (1 + rng.below(3) as usize, 1 + rng.below(4) as usize);
            let case = random_case(&mut rng, rows, cols, round % 2 == 0);
            let n = rows * cols;
            let assignments: Vec<Vec<bool>> =
                (0..1u32 << n).map(|m| (0..n).map(|i| m >> i & 1 == 1).collect()).collect();
            let best = assignments.iter().map(|a| case.cost(a)).fold(f64::INFINITY, f64::min);
            let mut smallest = vec![true; n];
            for a in assignments.iter().filter(|a| case.cost(a) == best) {
                smallest.iter_mut().zip(a).for_each(|(s, &x)| *s &= x);
            }
            let cut = case.bk_cut();
            assert_eq!(case.cost(&cut), best, "round {round}");
            assert_eq!(cut, smallest, "round {round}");
        }
    }

    #[test]
    fn reset_graphs_forget_the_previous_one() {
        let mut rng = Lcg(5);
        let (a, b) = (random_case(&mut rng, 6, 6, false), random_case(&mut rng, 4, 9, true));
        let mut g = FlowGraph::new(0);
        for case in [&a, &b, &a] {
            g.reset(case.terminals.len());
            for (p, &(s, t)) in case.terminals.iter().enumerate() {
                g.add_terminal(p, s, t);
            }
            for &(p, q, w) in &case.pairs {
                g.add_pair(p, q, w);
            }
            assert_eq!(g.min_cut_sink_side(), case.dinic_cut());
        }
    }
}
