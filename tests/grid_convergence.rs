//! Convergence over the mesh on a smooth problem whose optimum is not a
//! polynomial: the error of the LGL transcriptions must fall faster than
//! any fixed power of the node count (spectral accuracy), not merely be
//! small at one node count.
//!
//! A 1-D double integrator from rest at 0 to rest at `L = 1` in `T = 4`,
//! with `J = ½ ∫ (v² + u²) dt`. Since `x` enters only through `∫ v = L`, the
//! Euler–Lagrange equation of `½ ∫ (v² + v̇²) − λ (∫ v − L)` is
//! `v̈ = v − λ`, so with `v(0) = v(T) = 0`
//! `v = λ (1 − cosh(t − T/2) / cosh(T/2))` and `∫ v = λ (T − 2 tanh(T/2))`.
//! Integrating `∫ v̇²` by parts gives `∫ (v² + v̇²) = λ ∫ v = λ L`, hence
//! `J* = L² / (2 (T − 2 tanh(T/2)))`: an entire function of time, which no
//! polynomial of finite degree represents exactly.

use vmc::model::DoubleIntegrator;
use vmc::problem::{Cost, FinalTime, Lagrange, Problem};
use vmc::transcribe::{Baseline, Guess, SolveOptions, Transcription, Vmc, solve};

const T: f64 = 4.0;

fn optimum() -> f64 {
    1.0 / (2.0 * (T - 2.0 * (T / 2.0).tanh()))
}

/// `v(t)` of the optimum.
fn velocity(t: f64) -> f64 {
    let lambda = 1.0 / (T - 2.0 * (T / 2.0).tanh());
    lambda * (1.0 - (t - T / 2.0).cosh() / (T / 2.0).cosh())
}

fn problem() -> Problem<DoubleIntegrator> {
    Problem::builder(DoubleIntegrator::new(1).unwrap())
        .final_time(FinalTime::Fixed(T))
        .cost(Cost {
            mayer: Vec::new(),
            lagrange: vec![
                Lagrange::ControlEffort { weights: vec![1.0] },
                Lagrange::StateQuadratic {
                    weights: vec![0.0, 1.0],
                    target: vec![0.0, 0.0],
                },
            ],
        })
        .initial_position(vec![0.0])
        .initial_velocity(vec![0.0])
        .final_position(vec![1.0])
        .final_velocity(vec![0.0])
        .build()
        .unwrap()
}

/// Relative cost error and the largest velocity error at the nodes.
fn errors<T: Transcription<DoubleIntegrator>>(method: &T, nodes: usize) -> (f64, f64) {
    let options = SolveOptions {
        sqp: vmc::nlp::SqpSettings {
            tol: 1e-12,
            tol_feasibility: 1e-12,
            ..Default::default()
        },
        ..SolveOptions::default()
    };
    let sol = solve(method, &problem(), nodes, &Guess::default(), &options).unwrap();
    assert!(sol.stats.sqp_status.is_success(), "{}", sol.message);
    let cost = (sol.cost - optimum()).abs() / optimum();
    let v = sol
        .times
        .iter()
        .zip(&sol.states)
        .map(|(&t, x)| (x[1] - velocity(t)).abs())
        .fold(0.0, f64::max);
    (cost, v)
}

/// Errors at `nodes` (steps of two): each step of two nodes must cut the
/// error by a larger factor than the step before (the signature of
/// exponential decay: an error `C N^-p` would cut by a shrinking factor),
/// until the error reaches the solver's tolerance.
fn assert_spectral<T: Transcription<DoubleIntegrator>>(method: &T, label: &str, nodes: &[usize]) {
    let e: Vec<(f64, f64)> = nodes.iter().map(|&n| errors(method, n)).collect();
    eprintln!("{label}: {e:?}");
    for (which, pick) in [("cost", 0usize), ("velocity", 1)] {
        let err: Vec<f64> = e
            .iter()
            .map(|p| if pick == 0 { p.0 } else { p.1 })
            .collect();
        let floor = 1e-9;
        let mut last_cut = 1.0;
        for w in 0..err.len() - 1 {
            if err[w + 1] < floor {
                break;
            }
            let cut = err[w] / err[w + 1];
            assert!(
                cut > last_cut,
                "{label} {which}: the error fell by {cut:.2} from {} to {} nodes, \
                 less than {last_cut:.2} before: {err:?}",
                nodes[w],
                nodes[w + 1]
            );
            last_cut = cut;
        }
        assert!(err[err.len() - 1] < 1e-8, "{label} {which}: {err:?}");
    }
}

#[test]
fn the_baseline_converges_spectrally() {
    assert_spectral(&Baseline::new(), "baseline", &[4, 6, 8, 10, 12, 14]);
}

#[test]
fn polynomial_vmc_converges_spectrally() {
    // one position component: VMC spans every nodal path, the same NLP as
    // the baseline in other coordinates. At 4 nodes the four end conditions
    // fix every PCP and no variable is left.
    assert_spectral(&Vmc::default(), "vmc", &[6, 8, 10, 12, 14, 16]);
}
