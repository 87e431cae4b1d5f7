//! Multistart over routes: the `k` best routes solved in parallel, each
//! skipped once its lower bound cannot beat the best solution found.
//!
//! The routes of [`super::route_candidates`] come shortest first, and for a
//! minimum-time problem each carries a lower bound on the final time of any
//! path in its class (its [`crate::route::Route::lower_bound`] over the top
//! speed). Workers take the candidates in that order; a worker skips a
//! candidate whose bound, less [`BOUND_SLACK`], is above the cost of the
//! best valid solution so far. The first routes are usually the best, so
//! the long detours, which are also the slow solves, are the ones skipped.

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use super::{
    Candidate, MultiStart, SolveOptions, Standing, TranscribeError, Transcription, attempt,
    route_candidates,
};
use crate::model::Model;
use crate::problem::Problem;
use crate::solution::Solution;

/// How far (relative) below a route's lower bound a solution may come and
/// still be counted as valid: the bound holds for the continuous path,
/// while the transcription keeps the obstacles out at the nodes and the
/// dense check tolerates a little between them.
pub const BOUND_SLACK: f64 = 0.02;

/// An attempt's solution and record, or the input error that stopped it.
type Outcome = Result<(Solution, super::Attempt), TranscribeError>;

/// Solves `problem` from the `k` best routes around its obstacles (one per
/// homotopy class, [`super::route_candidates`]) in parallel and keeps the
/// best, as [`solve_candidates`]. Where nothing blocks the straight line it
/// is one solve from [`super::Guess::StraightLine`].
///
/// # Errors
///
/// As [`super::solve`].
pub fn solve_routes<M, T>(
    method: &T,
    problem: &Problem<M>,
    nodes: usize,
    k: usize,
    options: &SolveOptions,
) -> Result<MultiStart, TranscribeError>
where
    M: Model + Sync,
    T: Transcription<M> + Sync,
{
    solve_candidates(
        method,
        problem,
        nodes,
        &route_candidates(problem, k),
        options,
    )
}

/// Solves from each candidate on rayon's threads and keeps the best, ranked
/// as [`super::solve_multistart`] ranks its attempts. Candidates are taken
/// in order; one whose [`Candidate::lower_bound`] (less `BOUND_SLACK`)
/// cannot beat the least cost of a valid solution found so far is skipped
/// and appears in no attempt. Each attempt has a fresh solver.
///
/// # Errors
///
/// As [`super::solve`]; [`TranscribeError::Guess`] for no candidates.
pub fn solve_candidates<M, T>(
    method: &T,
    problem: &Problem<M>,
    nodes: usize,
    candidates: &[Candidate],
    options: &SolveOptions,
) -> Result<MultiStart, TranscribeError>
where
    M: Model + Sync,
    T: Transcription<M> + Sync,
{
    if candidates.is_empty() {
        return Err(TranscribeError::Guess {
            field: "guesses".into(),
            reason: "at least one guess is needed".into(),
        });
    }
    options.validate()?;
    let next = AtomicUsize::new(0);
    let incumbent = Mutex::new(f64::INFINITY);
    let results: Mutex<Vec<(usize, Outcome)>> = Mutex::new(Vec::with_capacity(candidates.len()));
    let workers = rayon::current_num_threads().min(candidates.len()).max(1);
    let work = || {
        loop {
            let i = next.fetch_add(1, Ordering::SeqCst);
            let Some(c) = candidates.get(i) else { break };
            let best = *incumbent.lock().unwrap_or_else(|e| e.into_inner());
            if let Some(lb) = c.lower_bound
                && lb * (1.0 - BOUND_SLACK) >= best
            {
                continue;
            }
            let r = attempt(method, problem, nodes, &c.guess, options);
            if let Ok((sol, _)) = &r
                && sol.is_success()
            {
                let mut b = incumbent.lock().unwrap_or_else(|e| e.into_inner());
                *b = b.min(sol.cost);
            }
            results
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .push((i, r));
        }
    };
    if workers == 1 {
        work();
    } else {
        rayon::scope(|s| {
            for _ in 0..workers {
                s.spawn(|_| work());
            }
        });
    }
    let mut results = results.into_inner().unwrap_or_else(|e| e.into_inner());
    results.sort_by_key(|(i, _)| *i);
    let mut attempts = Vec::with_capacity(results.len());
    let mut best: Option<(usize, Solution)> = None;
    for (_, r) in results {
        let (sol, a) = r?;
        attempts.push(a);
        let j = attempts.len() - 1;
        let better = match &best {
            None => true,
            Some((k, b)) => Standing::of(&sol, attempts[j].feasible)
                .beats(&Standing::of(b, attempts[*k].feasible)),
        };
        if better {
            best = Some((j, sol));
        }
    }
    let (best_index, best) = best.expect("the first candidate is never skipped");
    Ok(MultiStart {
        best,
        best_index,
        attempts,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenarios::{RobotCase, robot};
    use crate::transcribe::{Bvmc, Guess, solve};

    #[test]
    fn the_default_guess_is_the_best_route_and_the_multistart_skips_long_ones() {
        // Case 2: its best class is valid between the nodes at 25 nodes (Case
        // 3's best, north-west of C2-C5, cuts 0.019 into C5 between them, the
        // minimum itself; `ViolatedBetweenNodes` from every guess)
        let p = robot(RobotCase::Two).unwrap();
        let c = route_candidates(&p, 16);
        assert!(c.len() >= 4, "{}", c.len());
        // shortest first, bounds in order and below the guessed final times
        for w in c.windows(2) {
            assert!(w[0].lower_bound.unwrap() <= w[1].lower_bound.unwrap() + 1e-9);
        }
        for cand in &c {
            let Guess::Trajectory(tr) = &cand.guess else {
                panic!("a route is a trajectory")
            };
            let tf = *tr.times.last().unwrap();
            assert!(cand.lower_bound.unwrap() <= tf);
        }
        let options = SolveOptions::default();
        let one = solve(&Bvmc::default(), &p, 25, &Guess::Route, &options).unwrap();
        assert!(one.is_success(), "{:?} {}", one.status, one.message);
        let ms = solve_routes(&Bvmc::default(), &p, 25, 16, &options).unwrap();
        assert!(ms.best.is_success());
        assert!(ms.attempts.len() < c.len(), "the long routes are skipped");
        // the default is within 0.5 % of the best of 16 routes
        assert!(one.tf <= ms.best.tf * 1.005, "{} vs {}", one.tf, ms.best.tf);
    }
}
