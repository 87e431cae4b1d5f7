//! Many solves at once: a slice of problems (with their methods, node counts and
//! guesses) solved on a pool of threads, one solve per core.
//!
//! Trajectory studies rarely solve one problem: parameter sweeps, Monte-Carlo
//! runs over obstacle fields and initial conditions, fleets, comparisons of the
//! methods. Each solve here is exactly the one-at-a-time [`transcribe::solve`]
//! (a fresh [`crate::nlp::SqpSolver`] per item, nothing shared between items),
//! so a batch returns, item by item and to the bit, what a loop of single solves
//! returns, in input order, whatever the number of threads.
//!
//! Every item is isolated: invalid input is that item's
//! [`BatchError::Transcribe`], and a panic inside its solve (a user
//! [`Model`] that panics, a bug) is caught and becomes
//! that item's [`BatchError::Panicked`]; the other items go on. A progress
//! callback hears of every finished item, and a cancel flag stops the items
//! that have not started ([`BatchError::Cancelled`]).
//!
//! [`map`] is the engine (any per-item closure); [`solve_many`] is the common
//! case of one method and node count over many problems.
//!
//! # Example
//!
//! ```
//! use vmc_core::batch::{BatchSettings, solve_many};
//! use vmc_core::scenarios::breakwell;
//! use vmc_core::transcribe::{Baseline, Guess, SolveOptions};
//!
//! let problems = [breakwell(0.1)?, breakwell(0.2)?, breakwell(0.3)?];
//! let solutions = solve_many(
//!     &Baseline::default(),
//!     &problems,
//!     15,
//!     &Guess::StraightLine,
//!     &SolveOptions::default(),
//!     &BatchSettings::default(),
//!     |_| {},
//! )?;
//! assert_eq!(solutions.len(), 3);
//! assert!(solutions.iter().all(|s| s.as_ref().is_ok_and(|s| s.is_success())));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::any::Any;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::model::Model;
use crate::problem::Problem;
use crate::solution::Solution;
use crate::transcribe::{self, Guess, SolveOptions, TranscribeError, Transcription};

/// Settings of a batch.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BatchSettings {
    /// Worker threads. Default 0: one per core (rayon's count, which honours
    /// `RAYON_NUM_THREADS`). 1 solves the items in order on the calling thread.
    pub workers: usize,
}

/// Why a batch could not start.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[non_exhaustive]
pub enum BatchSetupError {
    /// The thread pool could not be built (e.g. the system refused the threads).
    #[error("workers: the thread pool could not be started ({reason})")]
    Pool {
        /// The reason the system gave.
        reason: String,
    },
}

/// Why one item of a batch has no solution (the others are unaffected).
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum BatchError {
    /// The item's input was rejected (too few nodes, a guess that does not
    /// fit, invalid settings, ...).
    #[error(transparent)]
    Transcribe(#[from] TranscribeError),
    /// The item's solve panicked; the panic was caught.
    #[error("item {index}: the solve panicked: {message}")]
    Panicked {
        /// The item's position in the input.
        index: usize,
        /// The panic's message (its `&str` or `String` payload).
        message: String,
    },
    /// The batch was cancelled before the item started.
    #[error("item {index}: cancelled before it started")]
    Cancelled {
        /// The item's position in the input.
        index: usize,
    },
}

/// One finished item, as the progress callback sees it.
#[derive(Debug)]
pub struct Progress<'a, R> {
    /// The item's position in the input.
    pub index: usize,
    /// Items finished so far, this one included (1 to `total`).
    pub done: usize,
    /// Items in the batch.
    pub total: usize,
    /// The item's result.
    pub result: &'a Result<R, BatchError>,
}

/// The message of a caught panic.
fn panic_message(payload: &(dyn Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_owned()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic without a message".to_owned()
    }
}

/// Runs `work(index, item)` for every item on `settings.workers` threads and
/// returns the results in input order.
///
/// Each call is isolated: an error is that item's, a panic is caught and
/// becomes its [`BatchError::Panicked`]. `progress` is called once per finished
/// item, from the thread that ran it, in completion order (it must be cheap:
/// the thread waits for it). When `cancel` is set, items that have not started
/// end as [`BatchError::Cancelled`]; running ones finish.
///
/// # Errors
///
/// [`BatchSetupError::Pool`] if the threads cannot be started.
pub fn map<I, R, E, W, P>(
    items: &[I],
    settings: &BatchSettings,
    work: W,
    progress: P,
    cancel: Option<&AtomicBool>,
) -> Result<Vec<Result<R, BatchError>>, BatchSetupError>
where
    I: Sync,
    R: Send,
    E: Into<BatchError>,
    W: Fn(usize, &I) -> Result<R, E> + Sync,
    P: Fn(Progress<'_, R>) + Sync,
{
    let total = items.len();
    let done = AtomicUsize::new(0);
    let one = |index: usize, item: &I| -> Result<R, BatchError> {
        if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            return Err(BatchError::Cancelled { index });
        }
        let result = match catch_unwind(AssertUnwindSafe(|| work(index, item))) {
            Ok(r) => r.map_err(Into::into),
            Err(payload) => Err(BatchError::Panicked {
                index,
                message: panic_message(payload.as_ref()),
            }),
        };
        let finished = done.fetch_add(1, Ordering::Relaxed) + 1;
        // A panicking progress callback must not lose the item's result either.
        let _ = catch_unwind(AssertUnwindSafe(|| {
            progress(Progress {
                index,
                done: finished,
                total,
                result: &result,
            })
        }));
        result
    };
    if settings.workers == 1 || total <= 1 {
        return Ok(items.iter().enumerate().map(|(i, x)| one(i, x)).collect());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(settings.workers)
        .thread_name(|i| format!("vmc-batch-{i}"))
        .build()
        .map_err(|e| BatchSetupError::Pool {
            reason: e.to_string(),
        })?;
    // One item per task: solves take milliseconds and vary tenfold between
    // items, so rayon's work stealing balances the load better than chunks would.
    Ok(pool.install(|| {
        items
            .par_iter()
            .with_max_len(1)
            .enumerate()
            .map(|(i, x)| one(i, x))
            .collect()
    }))
}

/// Solves every problem of `problems` with `method` on `nodes` points from
/// `guess`, exactly as [`transcribe::solve`] does one at a time, on
/// `settings.workers` threads; the solutions in input order.
///
/// # Errors
///
/// [`BatchSetupError::Pool`] if the threads cannot be started; each item's own
/// failure is its entry of the result.
pub fn solve_many<M, T, P>(
    method: &T,
    problems: &[Problem<M>],
    nodes: usize,
    guess: &Guess,
    options: &SolveOptions,
    settings: &BatchSettings,
    progress: P,
) -> Result<Vec<Result<Solution, BatchError>>, BatchSetupError>
where
    M: Model + Clone + Sync,
    T: Transcription<M> + Sync,
    P: Fn(Progress<'_, Solution>) + Sync,
{
    map(
        problems,
        settings,
        |_, p| transcribe::solve(method, p, nodes, guess, options),
        progress,
        None,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenarios::{RobotCase, breakwell, robot};
    use crate::transcribe::{Baseline, Bvmc};
    use std::sync::Mutex;

    fn same(a: &Solution, b: &Solution) {
        assert_eq!(a.status, b.status);
        assert_eq!(a.cost.to_bits(), b.cost.to_bits());
        assert_eq!(a.tf.to_bits(), b.tf.to_bits());
        assert_eq!(a.stats.iterations, b.stats.iterations);
        assert_eq!(a.states, b.states);
        assert_eq!(a.controls, b.controls);
    }

    /// The batch on two threads is the loop of single solves, item by item and
    /// to the bit, in input order; progress hears of every item once.
    #[test]
    fn equals_one_at_a_time_in_order() {
        let problems: Vec<_> = [0.08, 0.3, 0.1, 0.2, 0.15, 0.12]
            .iter()
            .map(|&l| breakwell(l).unwrap())
            .collect();
        let options = SolveOptions::default();
        let method = Baseline::default();
        let seen = Mutex::new(Vec::new());
        let batch = solve_many(
            &method,
            &problems,
            12,
            &Guess::StraightLine,
            &options,
            &BatchSettings { workers: 2 },
            |p| {
                assert_eq!(p.total, problems.len());
                seen.lock().unwrap().push((p.index, p.done));
            },
        )
        .unwrap();
        assert_eq!(batch.len(), problems.len());
        for (p, b) in problems.iter().zip(&batch) {
            let one = transcribe::solve(&method, p, 12, &Guess::StraightLine, &options).unwrap();
            same(&one, b.as_ref().unwrap());
        }
        let mut seen = seen.into_inner().unwrap();
        let mut dones: Vec<_> = seen.iter().map(|s| s.1).collect();
        dones.sort_unstable();
        assert_eq!(dones, (1..=problems.len()).collect::<Vec<_>>());
        seen.sort_unstable();
        assert!(seen.iter().map(|s| s.0).eq(0..problems.len()));
    }

    /// A BVMC batch of the robot cases equals the single solves.
    #[test]
    fn bvmc_robot_batch_equals_single_solves() {
        let problems: Vec<_> = RobotCase::ALL.iter().map(|&c| robot(c).unwrap()).collect();
        let method = Bvmc::default();
        let options = SolveOptions::default();
        let batch = solve_many(
            &method,
            &problems,
            10,
            &Guess::StraightLine,
            &options,
            &BatchSettings { workers: 2 },
            |_| {},
        )
        .unwrap();
        for (p, b) in problems.iter().zip(&batch) {
            let one = transcribe::solve(&method, p, 10, &Guess::StraightLine, &options).unwrap();
            same(&one, b.as_ref().unwrap());
        }
    }

    /// A failing item (too few nodes) and a panicking one are their own
    /// entries; the items around them are solved.
    #[test]
    fn a_failure_or_a_panic_stays_in_its_item() {
        let problems: Vec<_> = [0.1, 0.2, 0.3, 0.4]
            .iter()
            .map(|&l| breakwell(l).unwrap())
            .collect();
        let nodes = [12, 1, 12, 12];
        let options = SolveOptions::default();
        let results = map(
            &problems,
            &BatchSettings { workers: 2 },
            |i, p| {
                if i == 2 {
                    panic!("user callback failed on item {i}");
                }
                transcribe::solve(
                    &Baseline::default(),
                    p,
                    nodes[i],
                    &Guess::StraightLine,
                    &options,
                )
            },
            |_| {},
            None,
        )
        .unwrap();
        assert!(results[0].as_ref().is_ok_and(Solution::is_success));
        assert!(matches!(
            results[1],
            Err(BatchError::Transcribe(TranscribeError::TooFewNodes {
                nodes: 1,
                ..
            }))
        ));
        match &results[2] {
            Err(BatchError::Panicked { index: 2, message }) => {
                assert_eq!(message, "user callback failed on item 2")
            }
            other => panic!("expected a caught panic, got {other:?}"),
        }
        assert!(results[3].as_ref().is_ok_and(Solution::is_success));
    }

    /// A set cancel flag stops the items that have not started; a panicking
    /// progress callback loses nothing.
    #[test]
    fn cancel_and_progress_panics() {
        let items = [1, 2, 3];
        let cancel = AtomicBool::new(true);
        let results = map(
            &items,
            &BatchSettings { workers: 1 },
            |_, &x| Ok::<_, TranscribeError>(x * 2),
            |_| {},
            Some(&cancel),
        )
        .unwrap();
        assert!(matches!(
            results[0],
            Err(BatchError::Cancelled { index: 0 })
        ));
        let results = map(
            &items,
            &BatchSettings { workers: 2 },
            |_, &x| Ok::<_, TranscribeError>(x * 2),
            |_| panic!("progress"),
            None,
        )
        .unwrap();
        let values: Vec<_> = results.into_iter().map(Result::unwrap).collect();
        assert_eq!(values, [2, 4, 6]);
    }
}
