//! Yen's k shortest loopless paths (Yen 1971), resumable: asking for `2k` paths after `k`
//! continues the enumeration instead of starting it again.
//!
//! The explorer asks for `4k, 8k, …` paths until it has `k` classes (`super::search`).
//! `pathfinding::directed::yen::yen` computes each of those rounds from the start, so where
//! fewer classes exist than are asked for, the rounds up to the cap of 256 paths enumerated
//! 12 + 24 + … + 256 = 628 paths instead of 256 (`docs/homotopy.md`, "Yen's paths, once").
//! No crate offers a resumable Yen; this one is written for the visibility graph.
//!
//! **The same paths as `pathfinding`'s, bit for bit.** Yen's iteration `i` takes the `i`-th
//! path found, and for every node of it (the spur node) the shortest path to the goal that
//! leaves the root (the path up to the spur node) by an edge no earlier path with that root
//! took and visits no root node again (Dijkstra, `pathfinding::directed::dijkstra`); new
//! candidates go into a min-heap by cost, then node count. The cheapest candidate becomes
//! the next path, and with it every other candidate of exactly the same cost. The crate takes
//! those ties only up to its `k`-th path, where it ends; here every tie is taken, so the
//! paths of a run asked for `k` are the first `k` of the one sequence every budget shares, and
//! [`Yen::shortest`] sorts them as the crate does (`sort_unstable` by cost, then node count).

use std::cmp::{Ordering, Reverse};
use std::collections::{BinaryHeap, HashSet};

use ordered_float::OrderedFloat;

use super::VisibilityGraph;

/// A path of node indices and its length (m).
#[derive(Debug, Clone, PartialEq, Eq)]
struct Route {
    nodes: Vec<usize>,
    cost: OrderedFloat<f64>,
}

impl Ord for Route {
    /// By cost, then by node count.
    fn cmp(&self, other: &Self) -> Ordering {
        self.cost
            .cmp(&other.cost)
            .then(self.nodes.len().cmp(&other.nodes.len()))
    }
}

impl PartialOrd for Route {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// The enumeration of a graph's loopless paths from [`VisibilityGraph::START`] to
/// [`VisibilityGraph::GOAL`], shortest first, resumable.
pub(super) struct Yen<'g> {
    graph: &'g VisibilityGraph,
    /// The paths found, in the order they were found.
    routes: Vec<Route>,
    /// Candidates not yet taken.
    candidates: BinaryHeap<Reverse<Route>>,
    /// Every candidate ever made (a spur path found twice is not a new candidate).
    seen: HashSet<Vec<usize>>,
    /// The next path to take spurs from.
    next_spur: usize,
    started: bool,
    /// Dijkstra's work space, kept between searches.
    search: Dijkstra,
}

impl<'g> Yen<'g> {
    pub(super) fn new(graph: &'g VisibilityGraph) -> Self {
        Self {
            graph,
            routes: Vec::new(),
            candidates: BinaryHeap::new(),
            seen: HashSet::new(),
            next_spur: 0,
            started: false,
            search: Dijkstra::new(graph.nodes().len()),
        }
    }

    fn successors(&self, n: usize) -> impl Iterator<Item = (usize, OrderedFloat<f64>)> + '_ {
        self.graph
            .neighbours(n)
            .iter()
            .map(|&(m, c)| (m, OrderedFloat(c)))
    }

    /// The length of a path: the costs of its edges added in order (every edge to the next
    /// node counted, as `pathfinding` does).
    fn cost(&self, nodes: &[usize]) -> OrderedFloat<f64> {
        let mut cost = OrderedFloat(0.0);
        for w in nodes.windows(2) {
            for (m, c) in self.successors(w[0]) {
                if m == w[1] {
                    cost += c;
                }
            }
        }
        cost
    }

    /// Finds paths until there are at least `n` or the graph has no more loopless paths.
    fn extend_to(&mut self, n: usize) {
        if !self.started {
            self.started = true;
            let first = self
                .search
                .run(self.graph, VisibilityGraph::START, |_, _| true);
            if let Some((nodes, cost)) = first {
                self.routes.push(Route { nodes, cost });
            }
        }
        let nodes = self.graph.nodes().len();
        let (mut on_root, mut taken) = (vec![false; nodes], vec![false; nodes]);
        let mut marked = Vec::new();
        while self.routes.len() < n && self.next_spur < self.routes.len() {
            let previous = self.routes[self.next_spur].nodes.clone();
            self.next_spur += 1;
            for i in 0..previous.len().saturating_sub(1) {
                let (root, spur) = (&previous[..i], previous[i]);
                // The root's nodes are not visited again, and the spur node is not left by
                // an edge an earlier path with this root took.
                root.iter().for_each(|&r| on_root[r] = true);
                marked.clear();
                marked.extend(
                    self.routes
                        .iter()
                        .filter(|r| {
                            r.nodes.len() > i + 1 && &r.nodes[..i] == root && r.nodes[i] == spur
                        })
                        .map(|r| r.nodes[i + 1]),
                );
                marked.iter().for_each(|&m| taken[m] = true);
                let found = self.search.run(self.graph, spur, |from, to| {
                    !(on_root[to] || (from == spur && taken[to]))
                });
                root.iter().for_each(|&r| on_root[r] = false);
                marked.iter().for_each(|&m| taken[m] = false);
                if let Some((tail, _)) = found {
                    let nodes: Vec<usize> = root.iter().copied().chain(tail).collect();
                    if !self.seen.contains(&nodes) {
                        let cost = self.cost(&nodes);
                        self.seen.insert(nodes.clone());
                        self.candidates.push(Reverse(Route { nodes, cost }));
                    }
                }
            }
            if let Some(Reverse(next)) = self.candidates.pop() {
                let cost = next.cost;
                self.routes.push(next);
                // Every candidate of the same cost is as short as any later path can be.
                while self
                    .candidates
                    .peek()
                    .is_some_and(|Reverse(r)| r.cost == cost)
                {
                    if let Some(Reverse(tie)) = self.candidates.pop() {
                        self.routes.push(tie);
                    }
                }
            }
        }
    }

    /// The `n` shortest loopless paths (fewer when the graph has fewer), with their lengths,
    /// shortest first: what `pathfinding::directed::yen::yen` returns for `n`.
    pub(super) fn shortest(&mut self, n: usize) -> Vec<(Vec<usize>, OrderedFloat<f64>)> {
        self.extend_to(n);
        let mut paths: Vec<Route> = self.routes.iter().take(n).cloned().collect();
        paths.sort_unstable();
        paths.into_iter().map(|r| (r.nodes, r.cost)).collect()
    }
}

/// A heap entry of [`Dijkstra`]: a node's discovery index and the cost it was reached at,
/// ordered by cost alone, cheapest first.
struct Entry {
    cost: OrderedFloat<f64>,
    index: usize,
}

impl PartialEq for Entry {
    fn eq(&self, other: &Self) -> bool {
        self.cost == other.cost
    }
}

impl Eq for Entry {}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        other.cost.cmp(&self.cost)
    }
}

/// Dijkstra's shortest path to [`VisibilityGraph::GOAL`] on arrays indexed by node, kept
/// between searches (Yen runs thousands on one graph).
///
/// The tie-breaking is `pathfinding::directed::dijkstra`'s, so Yen's paths are the crate's
/// bit for bit: nodes are numbered in the order they are first reached, a node's parent
/// changes only for a strictly cheaper cost, the heap holds (cost, number) entries compared
/// by cost alone and pushed in the same order, and the goal ends the search when it is
/// popped (before an entry is skipped as stale).
struct Dijkstra {
    /// The discovery number of each node (`usize::MAX`: not reached).
    number: Vec<usize>,
    /// By discovery number: the node, its parent's number and its cost.
    reached: Vec<(usize, usize, OrderedFloat<f64>)>,
    heap: BinaryHeap<Entry>,
}

impl Dijkstra {
    fn new(nodes: usize) -> Self {
        Self {
            number: vec![usize::MAX; nodes],
            reached: Vec::new(),
            heap: BinaryHeap::new(),
        }
    }

    /// The nodes of a shortest path from `from` to the goal over the edges `(a, b)` that
    /// `allowed(a, b)` lets through, and its cost; `None` when there is none.
    fn run(
        &mut self,
        graph: &VisibilityGraph,
        from: usize,
        allowed: impl Fn(usize, usize) -> bool,
    ) -> Option<(Vec<usize>, OrderedFloat<f64>)> {
        for &(node, _, _) in &self.reached {
            self.number[node] = usize::MAX;
        }
        self.reached.clear();
        self.heap.clear();
        self.number[from] = 0;
        self.reached.push((from, usize::MAX, OrderedFloat(0.0)));
        self.heap.push(Entry {
            cost: OrderedFloat(0.0),
            index: 0,
        });
        while let Some(Entry { cost, index }) = self.heap.pop() {
            let (node, _, best) = self.reached[index];
            if node == VisibilityGraph::GOAL {
                let total = best;
                let mut path = Vec::new();
                let mut i = index;
                while let Some(&(n, parent, _)) = self.reached.get(i) {
                    path.push(n);
                    i = parent;
                }
                path.reverse();
                return Some((path, total));
            }
            if cost > best {
                continue;
            }
            for &(next, c) in graph.neighbours(node) {
                if !allowed(node, next) {
                    continue;
                }
                let through = cost + OrderedFloat(c);
                let k = match self.number[next] {
                    usize::MAX => {
                        self.number[next] = self.reached.len();
                        self.reached.push((next, index, through));
                        self.reached.len() - 1
                    }
                    k if self.reached[k].2 > through => {
                        self.reached[k] = (next, index, through);
                        k
                    }
                    _ => continue,
                };
                self.heap.push(Entry {
                    cost: through,
                    index: k,
                });
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Ellipse;
    use crate::planner::homotopy::VisibilityEdges;
    use nalgebra::{Matrix2, Vector2};
    use pathfinding::directed::yen::yen;

    fn crate_yen(g: &VisibilityGraph, n: usize) -> Vec<(Vec<usize>, OrderedFloat<f64>)> {
        yen(
            &VisibilityGraph::START,
            |&m| {
                g.neighbours(m)
                    .iter()
                    .map(|&(k, c)| (k, OrderedFloat(c)))
                    .collect::<Vec<_>>()
            },
            |&m| m == VisibilityGraph::GOAL,
            n,
        )
    }

    #[test]
    fn resumed_rounds_give_the_crates_paths_bit_for_bit() {
        let disc = |x: f64, y: f64, r: f64| {
            Ellipse::new(Vector2::new(x, y), Matrix2::identity() / (r * r))
        };
        // A symmetric case (exact ties above and below), an asymmetric pair, and a field
        // of discs, on the tangent and the full graph.
        let cases: Vec<(Vec<Ellipse>, [f64; 2])> = vec![
            (vec![disc(2.0, 0.0, 1.0)], [4.0, 0.0]),
            (vec![disc(2.0, 0.0, 1.0), disc(2.8, 0.3, 1.0)], [5.0, 0.0]),
            (
                (0..6)
                    .map(|i| disc(1.0 + 1.3 * (i % 3) as f64, 1.2 * (i / 3) as f64 - 0.4, 0.4))
                    .collect(),
                [4.5, 1.0],
            ),
        ];
        let mut compared = 0;
        for (ellipses, goal) in &cases {
            for edges in [VisibilityEdges::Tangent, VisibilityEdges::All] {
                let g = VisibilityGraph::build([0.0, 0.0], *goal, ellipses, 16, 0.15, edges);
                let mut resumed = Yen::new(&g);
                for n in [12, 24, 48, 96, 192, 256] {
                    let want = crate_yen(&g, n);
                    assert_eq!(resumed.shortest(n), want, "{n} paths, {edges:?}");
                    compared += want.len();
                }
            }
        }
        // The cases have paths to compare (not only the one of an empty graph).
        assert!(compared > 1000, "{compared}");
    }

    #[test]
    fn a_graph_without_a_path_gives_none() {
        let wall = Ellipse::new(Vector2::zeros(), Matrix2::identity() / 4.0);
        // The start inside the obstacle: no edge leaves it.
        let g = VisibilityGraph::build(
            [0.0, 0.0],
            [5.0, 0.0],
            &[wall],
            16,
            0.15,
            VisibilityEdges::Tangent,
        );
        let paths = Yen::new(&g).shortest(12);
        assert!(paths.is_empty(), "{paths:?}");
        assert_eq!(paths, crate_yen(&g, 12));
    }
}
