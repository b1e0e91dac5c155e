//! Minimum s-t cut by Dinic's maximum-flow algorithm (Dinic 1970), for the boundary step's
//! alpha-expansion moves ([`super::boundary`]).
//!
//! The graphs are small (the faces within a few rows of one region's border), so a plain
//! Dinic with f64 capacities is enough; no max-flow crate is in the package lists. Sequential
//! and in a fixed order: the same graph gives the same cut whatever the thread count.

/// Residual capacities below this count as saturated.
const EPS: f64 = 1e-12;

struct Edge {
    to: usize,
    cap: f64,
}

/// A flow network over nodes `0..n` plus a source and a sink. [`FlowGraph::reset`] reuses
/// its buffers for the next graph (one alpha-expansion move after another).
pub struct FlowGraph {
    edges: Vec<Edge>,
    /// Edges out of each node in insertion order, compressed: node u's edge ids are
    /// `incident[first[u]..first[u + 1]]` (built by [`FlowGraph::index_edges`]).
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

impl FlowGraph {
    /// `n` inner nodes; the source is node `n`, the sink `n + 1`.
    pub fn new(n: usize) -> Self {
        let mut g = FlowGraph {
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
                let pushed = self.path.iter().map(|&e| edges[e].cap).fold(f64::INFINITY, f64::min);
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

#[cfg(test)]
mod tests {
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
    }

    #[test]
    fn diamond_flow_matches_the_brute_force_cut() {
        // Every assignment of 4 nodes checked against the cut's cost.
        let terminals = [(3.0, 1.0), (0.5, 2.0), (2.0, 2.5), (1.0, 4.0)];
        let pairs = [(0, 1, 1.5), (1, 2, 0.7), (0, 2, 2.0), (2, 3, 1.2), (3, 0, 0.4)];
        let cost = |sink: &[bool]| -> f64 {
            let mut c = 0.0;
            for (p, &(src, snk)) in terminals.iter().enumerate() {
                c += if sink[p] { snk } else { src };
            }
            for &(p, q, w) in &pairs {
                if !sink[p] && sink[q] {
                    c += w;
                }
            }
            c
        };
        let mut g = FlowGraph::new(4);
        for (p, &(src, snk)) in terminals.iter().enumerate() {
            g.add_terminal(p, src, snk);
        }
        for &(p, q, w) in &pairs {
            g.add_pair(p, q, w);
        }
        let cut = g.min_cut_sink_side();
        let best = (0..16u32)
            .map(|m| cost(&(0..4).map(|i| m >> i & 1 == 1).collect::<Vec<_>>()))
            .fold(f64::INFINITY, f64::min);
        assert!((cost(&cut) - best).abs() < 1e-9, "{} vs {}", cost(&cut), best);
    }
}
