//! A* over (node, H-signature) pairs: the shortest route of each class, in
//! order of length.

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};
use std::f64::consts::TAU;

use super::graph::{Body, TangentGraph, norm, sub};
use super::path::{Piece, Route};

#[derive(Debug, Clone, Copy, PartialEq)]
struct Open {
    f: f64,
    state: usize,
}

impl Eq for Open {}

impl Ord for Open {
    fn cmp(&self, o: &Self) -> Ordering {
        // BinaryHeap is a max-heap: the least f first, ties by age.
        o.f.total_cmp(&self.f).then(o.state.cmp(&self.state))
    }
}

impl PartialOrd for Open {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

struct State {
    node: usize,
    signature: Box<[i8]>,
    /// The angle turned about each body's reference point so far.
    winding: Box<[f64]>,
    cost: f64,
    slack: f64,
    /// The state and the edge (index in the parent node's list) it came from.
    parent: Option<(usize, usize)>,
}

/// The `k` shortest routes of distinct signatures from node 0 to node 1.
///
/// Routes that loop around a body (turn `2 pi` or more about its reference
/// point) are distinct classes but no use as guesses (a route passes each
/// body on one side), and are not explored; nor are signatures with a count
/// beyond one.
pub(super) fn k_shortest(
    g: &TangentGraph,
    bodies: &[Body],
    obstacles: usize,
    k: usize,
    max_expansions: usize,
) -> Vec<Route> {
    let goal = g.points[1];
    let h = |node: usize| norm(sub(goal, g.points[node]));
    let mut states = vec![State {
        node: 0,
        signature: vec![0; g.bodies].into_boxed_slice(),
        winding: vec![0.0; g.bodies].into_boxed_slice(),
        cost: 0.0,
        slack: 0.0,
        parent: None,
    }];
    let mut best: HashMap<(usize, Box<[i8]>), f64> = HashMap::new();
    best.insert((0, states[0].signature.clone()), 0.0);
    let mut open = BinaryHeap::new();
    open.push(Open { f: h(0), state: 0 });
    let mut found: Vec<usize> = Vec::new();
    let mut expansions = 0;
    while let Some(Open { state, .. }) = open.pop() {
        let (node, cost) = (states[state].node, states[state].cost);
        let key = (node, states[state].signature.clone());
        if best.get(&key).is_some_and(|&c| cost > c) {
            continue;
        }
        if node == 1 {
            // The first arrival of a signature is its shortest route.
            if !found
                .iter()
                .any(|&f| states[f].signature == states[state].signature)
            {
                found.push(state);
                if found.len() == k {
                    break;
                }
            }
            continue;
        }
        expansions += 1;
        if expansions > max_expansions {
            break;
        }
        for (e, edge) in g.edges[node].iter().enumerate() {
            let mut signature = states[state].signature.clone();
            let mut ok = true;
            for &(b, c) in &edge.crossings {
                let s = signature[b] + c;
                if s.abs() > 1 {
                    ok = false;
                    break;
                }
                signature[b] = s;
            }
            if !ok {
                continue;
            }
            let winding: Box<[f64]> = states[state]
                .winding
                .iter()
                .zip(&edge.winding)
                .map(|(a, b)| a + b)
                .collect();
            if winding.iter().any(|w| w.abs() >= TAU) {
                continue;
            }
            let c = cost + edge.length;
            let key = (edge.to, signature);
            if best.get(&key).is_some_and(|&b| b <= c) {
                continue;
            }
            let signature = key.1.clone();
            best.insert(key, c);
            states.push(State {
                node: edge.to,
                signature,
                winding,
                cost: c,
                slack: states[state].slack + edge.slack,
                parent: Some((state, e)),
            });
            open.push(Open {
                f: c + h(edge.to),
                state: states.len() - 1,
            });
        }
    }
    found
        .into_iter()
        .map(|s| {
            let mut pieces = Vec::new();
            let mut at = s;
            while let Some((parent, e)) = states[at].parent {
                let piece = &g.edges[states[parent].node][e].piece;
                if piece.length() > 0.0 {
                    pieces.push(piece.clone());
                }
                at = parent;
            }
            pieces.reverse();
            if pieces.is_empty() {
                pieces.push(Piece::Line {
                    from: g.points[0],
                    to: goal,
                });
            }
            let mut signature = vec![0; obstacles];
            for (b, body) in bodies.iter().enumerate() {
                signature[body.obstacle] = states[s].signature[b];
            }
            Route {
                pieces,
                length: states[s].cost,
                lower_bound: states[s].cost - states[s].slack,
                signature,
            }
        })
        .collect()
}
