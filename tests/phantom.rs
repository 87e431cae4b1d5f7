//! The phantom track of Sec. 8.3 by decentralized VMC, checked against
//! truths that do not come from our own outputs: an independent CasADi +
//! IPOPT run on the straight phantom (`PHANTOM_LVLH.md` 1.12), the lines of
//! sight, the flight envelope with its rates at the nodes, and the aircraft's
//! equations of motion integrated from the planned controls.

use vmc::collocation::Lgl;
use vmc::model::{Aircraft, Bound, FlightEnvelope, Model};
use vmc::nlp::{SqpSettings, Status};
use vmc::phantom::PhantomTrack;
use vmc::scenarios::phantom;
use vmc::solution::Solution;
use vmc::transcribe::{
    CentralPhantom, Centralized, Decentralized, PHANTOM_CANDIDATES, PhantomSolution, SolveOptions,
    TranscribeError, solve_centralized, solve_decentralized,
};

fn straight(ecavs: &[usize], nodes: usize) -> PhantomSolution {
    let settings = Decentralized {
        candidates: vec![[1, 1, 1]],
        ..Decentralized::default()
    };
    solve_decentralized(&phantom(ecavs).unwrap(), nodes, &settings).unwrap()
}

/// Single-ECAV optima with the straight phantom at 145 m/s, `t_f = 26.3135`,
/// the Sec. 8.3 envelope and rates through `D`, from an independent CasADi +
/// IPOPT transcription, as printed: ECAV, LGL points, `J` (N² s), its
/// significant figures.
const IPOPT: [(usize, usize, f64, i32); 9] = [
    (1, 6, 7.29e7, 3),
    (1, 8, 8.14e6, 3),
    (1, 10, 8.64e5, 3),
    (1, 14, 9.84e3, 3),
    (2, 6, 2.04e6, 3),
    (2, 8, 7.01e4, 3),
    (2, 10, 2.1e3, 2),
    (3, 8, 2.4145e10, 5),
    (3, 14, 2.4145e10, 5),
];

#[test]
fn the_straight_phantom_matches_an_independent_solver() {
    for (ecav, nodes, want, digits) in IPOPT {
        let sol = straight(&[ecav], nodes);
        let c = &sol.candidates[0];
        assert!(c.converged(), "ECAV {ecav}, {nodes} nodes: {}", sol.message);
        // within half a unit of the last printed digit
        let unit = 10f64.powf(want.log10().floor() - f64::from(digits - 1));
        assert!(
            (c.cost - want).abs() <= 0.5 * unit,
            "ECAV {ecav}, {nodes} nodes: {} against {want}",
            c.cost
        );
    }
}

#[test]
fn the_ecavs_separate() {
    // with the straight phantom (no free coefficients) the phantom does not
    // depend on the ECAV set, and J is the sum of the single-ECAV optima
    let both = straight(&[1, 2], 8);
    let one = straight(&[1], 8);
    let two = straight(&[2], 8);
    let sum = one.cost + two.cost;
    assert!(
        (both.cost - sum).abs() < 1e-9 * sum,
        "{} vs {sum}",
        both.cost
    );
}

fn norm(a: &[f64]) -> f64 {
    a.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn within(b: &Bound, v: f64, what: &str) {
    let slack = 1e-6 * b.lower.abs().max(b.upper.abs()).max(1.0);
    assert!(
        v >= b.lower - slack && v <= b.upper + slack,
        "{what} = {v} outside [{}, {}]",
        b.lower,
        b.upper
    );
}

/// Every ECAV of the best candidate on its line of sight, in the envelope
/// and within the rate bounds at the nodes.
#[test]
fn the_best_candidate_keeps_the_lines_of_sight_and_the_envelope() {
    let track = phantom(&[1, 2, 3, 4]).unwrap();
    let sol = solve_decentralized(&track, 10, &Decentralized::default()).unwrap();
    on_the_lines_of_sight(&track, &sol);
}

/// At a fine mesh the optimal ECAV 2 glides (its thrust at the lower bound
/// at most nodes) and every ECAV's three end-position rows have rank one:
/// the 4-ECAV solve is still `Solved`, on the lines of sight and in the
/// envelope, with no candidate's ECAV failing (those of a candidate lost on
/// its cost may be stopped).
#[test]
fn the_four_ecavs_solve_at_a_fine_mesh() {
    let track = phantom(&[1, 2, 3, 4]).unwrap();
    let nodes = 40;
    let sol = solve_decentralized(&track, nodes, &Decentralized::default()).unwrap();
    assert_eq!(sol.status, Status::Solved, "{}", sol.message);
    for c in &sol.candidates {
        assert!(
            c.ecavs
                .iter()
                .all(|e| e.converged_at_nodes() || e.stats.sqp_status == Status::Interrupted),
            "{:?}: {:?}",
            c.degrees,
            c.ecavs.iter().map(|e| e.status).collect::<Vec<_>>()
        );
    }
    on_the_lines_of_sight(&track, &sol);
}

/// Giving up lost candidates changes nothing of the answer: each candidate
/// solved alone (no earlier candidate to lose against, every ECAV run
/// unless a sibling fails) picks the same best candidate, `J` and status.
#[test]
fn lost_candidates_do_not_change_the_answer() {
    let track = phantom(&[1, 2, 3, 4]).unwrap();
    for nodes in [8, 14] {
        let all = solve_decentralized(&track, nodes, &Decentralized::default()).unwrap();
        let alone: Vec<PhantomSolution> = PHANTOM_CANDIDATES
            .iter()
            .map(|&d| {
                let settings = Decentralized {
                    candidates: vec![d],
                    ..Decentralized::default()
                };
                solve_decentralized(&track, nodes, &settings).unwrap()
            })
            .collect();
        let best = (0..alone.len())
            .filter(|&i| alone[i].best.is_some())
            .min_by(|&a, &b| alone[a].cost.total_cmp(&alone[b].cost));
        assert_eq!(all.best, best, "{nodes} nodes: {}", all.message);
        let b = best.expect("a converged candidate");
        assert_eq!(all.status, alone[b].status);
        assert_eq!(all.cost, alone[b].cost, "{nodes} nodes");
        // a candidate lost on its cost would have cost more than the answer
        for (c, one) in all.candidates.iter().zip(&alone) {
            if c.lost.is_some() && one.best.is_some() {
                assert!(one.cost > all.cost, "{:?}", c.degrees);
            }
        }
    }
}

/// At 14 nodes the gliding ECAVs of the curved candidates (thrust at its
/// lower bound over long arcs, `J` down to 1e-8 N² s) converge, each
/// candidate's four ECAVs solved together cost the sum of its single-ECAV
/// optima (`PHANTOM_LVLH.md` P13: given the phantom the ECAVs separate),
/// and the answer is the least of those sums.
#[test]
fn the_curved_candidates_converge_and_separate_at_14_nodes() {
    let nodes = 14;
    let ecavs = [1, 2, 3, 4];
    let all = phantom(&ecavs).unwrap();
    let alone: Vec<PhantomTrack> = ecavs.iter().map(|&i| phantom(&[i]).unwrap()).collect();
    let mut sums = Vec::new();
    for &d in &PHANTOM_CANDIDATES {
        let settings = Decentralized {
            candidates: vec![d],
            ..Decentralized::default()
        };
        let four = solve_decentralized(&all, nodes, &settings).unwrap();
        let c = &four.candidates[0];
        assert!(c.rejected.is_none(), "{d:?}: {:?}", c.rejected);
        assert!(c.lost.is_none(), "{d:?}: {:?}", c.lost);
        for (i, e) in c.ecavs.iter().enumerate() {
            assert_eq!(
                e.status,
                Status::Solved,
                "{d:?}, ECAV {}: {}",
                i + 1,
                e.message
            );
        }
        let mut sum = 0.0;
        for (i, track) in alone.iter().enumerate() {
            let one = solve_decentralized(track, nodes, &settings).unwrap();
            let o = &one.candidates[0];
            // the same phantom (the first loop's fit does not bind on the
            // other radars here), so the same NLP as in the fleet
            assert_eq!(o.coefficients, c.coefficients, "{d:?}, ECAV {}", i + 1);
            assert_eq!(one.status, Status::Solved, "{d:?}, ECAV {}", i + 1);
            sum += one.cost;
        }
        assert!(
            (c.cost - sum).abs() <= 1e-9 * sum,
            "{d:?}: {} against the single-ECAV sum {sum}",
            c.cost
        );
        sums.push(sum);
    }
    let sol = solve_decentralized(&all, nodes, &Decentralized::default()).unwrap();
    assert_eq!(sol.status, Status::Solved, "{}", sol.message);
    let least = (0..sums.len())
        .min_by(|&a, &b| sums[a].total_cmp(&sums[b]))
        .unwrap();
    assert_eq!(sol.best, Some(least), "{}", sol.message);
    assert!((sol.cost - sums[least]).abs() <= 1e-9 * sums[least]);
    // a curved phantom wins: ECAV 3's climb under the flight-path bound
    // is cheaper behind it than behind the straight one
    assert_ne!(PHANTOM_CANDIDATES[least], [1, 1, 1]);
}

fn on_the_lines_of_sight(track: &PhantomTrack, sol: &PhantomSolution) {
    let best = sol.best().expect("a converged candidate");
    let phantom_at = |t: f64| -> Vec<f64> {
        let s = t / track.tf();
        best.coefficients
            .iter()
            .map(|k| {
                k.iter()
                    .enumerate()
                    .map(|(m, x)| x * s.powi(m as i32))
                    .sum()
            })
            .collect()
    };
    for (i, e) in best.ecavs.iter().enumerate() {
        let radar = track.ecavs()[i].radar;
        let [start, end] = track.ecav_ends(i);
        for c in 0..3 {
            assert!(
                (e.positions[0][c] - start[c]).abs() < 1e-6,
                "ECAV {i} start"
            );
            let last = e.positions.last().unwrap();
            assert!((last[c] - end[c]).abs() < 1e-6, "ECAV {i} end");
        }
        for (k, r) in e.positions.iter().enumerate() {
            let a: Vec<f64> = (0..3).map(|c| r[c] - radar[c]).collect();
            let p = phantom_at(e.times[k]);
            let b: Vec<f64> = (0..3).map(|c| p[c] - radar[c]).collect();
            let cross = [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ];
            assert!(
                norm(&cross) < 1e-9 * norm(&a) * norm(&b),
                "ECAV {i} node {k}"
            );
            let nu = norm(&a) / norm(&b);
            within(&track.pcp_bounds(), nu, "ν");
        }
        in_envelope(e, &format!("ECAV {i}"));
    }
}

/// Every state, control and control rate of `e` within the Sec. 8.3
/// envelope at the nodes (the rates through an independent `D`).
fn in_envelope(e: &Solution, label: &str) {
    let env = FlightEnvelope::section_8_3();
    let n = e.times.len();
    let lgl = Lgl::new(n - 1).unwrap();
    let d = lgl.differentiation_matrix();
    for k in 0..n {
        let (x, u) = (&e.states[k], &e.controls[k]);
        for (j, b) in env.state_bounds().iter().enumerate() {
            within(b, x[j], &format!("{label} node {k} state {j}"));
        }
        for (j, b) in env.control_bounds().iter().enumerate() {
            within(b, u[j], &format!("{label} node {k} control {j}"));
        }
        for (j, b) in env.control_rate_bounds().iter().enumerate() {
            let du: f64 = (0..n).map(|l| d[(k, l)] * e.controls[l][j]).sum();
            let rate = 2.0 * du / (e.tf - e.t0);
            within(b, rate, &format!("{label} node {k} rate {j}"));
        }
    }
}

/// Eq. 6.1 integrated by RK4 from the planned initial state with the
/// planned controls (interpolated through the nodes): the flat map is the
/// dynamics, so the aircraft flies the planned path.
fn flown_end(sol: &Solution, steps: usize) -> Vec<f64> {
    let model = Aircraft::default();
    let n = sol.times.len();
    let interp = Lgl::new(n - 1)
        .unwrap()
        .interpolator(sol.t0, sol.tf)
        .unwrap();
    let column = |j: usize| -> Vec<f64> { sol.controls.iter().map(|u| u[j]).collect() };
    let cols: Vec<Vec<f64>> = (0..3).map(column).collect();
    let u_at = |t: f64| -> Vec<f64> { cols.iter().map(|c| interp.eval(c, t).unwrap()).collect() };
    let f = |t: f64, x: &[f64]| -> Vec<f64> {
        let mut dx = vec![0.0; 6];
        model.dynamics(x, &u_at(t), t, &mut dx);
        dx
    };
    let h = (sol.tf - sol.t0) / steps as f64;
    let mut x = sol.states[0].clone();
    for s in 0..steps {
        let t = sol.t0 + s as f64 * h;
        let k1 = f(t, &x);
        let y: Vec<f64> = (0..6).map(|i| x[i] + 0.5 * h * k1[i]).collect();
        let k2 = f(t + 0.5 * h, &y);
        let y: Vec<f64> = (0..6).map(|i| x[i] + 0.5 * h * k2[i]).collect();
        let k3 = f(t + 0.5 * h, &y);
        let y: Vec<f64> = (0..6).map(|i| x[i] + h * k3[i]).collect();
        let k4 = f(t + h, &y);
        for i in 0..6 {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    x[..3].to_vec()
}

#[test]
fn the_planned_controls_fly_the_planned_path() {
    let sol = straight(&[1], 14);
    let e = &sol.candidates[0].ecavs[0];
    let planned = e.positions.last().unwrap();
    let flown = flown_end(e, 4000);
    let miss = norm(&(0..3).map(|c| flown[c] - planned[c]).collect::<Vec<_>>());
    let chord = norm(
        &(0..3)
            .map(|c| planned[c] - e.positions[0][c])
            .collect::<Vec<_>>(),
    );
    // the controls are polynomials through the nodes, as is the path: what
    // is left is the integrator's error
    assert!(miss < 1e-7 * chord, "missed the planned end by {miss} m");
}

#[test]
fn bad_settings_name_the_field() {
    let track = phantom(&[1]).unwrap();
    for (candidates, field) in [
        (vec![[1, 1, 1], [0, 1, 1]], "candidates[1]"),
        (vec![[7, 1, 1]], "candidates[0]"),
    ] {
        let settings = Decentralized {
            candidates,
            ..Decentralized::default()
        };
        match solve_decentralized(&track, 6, &settings) {
            Err(TranscribeError::Unsupported { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{other:?}"),
        }
    }
    assert!(phantom(&[5]).is_err());
}

#[test]
fn the_centralized_phantom_is_no_worse_than_the_decentralized() {
    let track = phantom(&[1, 2]).unwrap();
    // the nodal phantom is the freer one: its ECAVs glide
    let nodal = Centralized {
        phantom: CentralPhantom::Nodal,
        ..Centralized::default()
    };
    let free = solve_centralized(&track, 8, &nodal).unwrap();
    assert!(free.cost <= free.decentralized.cost * (1.0 + 1e-9));
    // a cubic phantom lets them glide too: J falls from 3.2e5 to about 0,
    // with the thrust at its lower bound at most nodes, where the SQP may
    // stop short of its tolerances (LineSearchFailed); the point is feasible
    let cen = solve_centralized(&track, 8, &Centralized::default()).unwrap();
    let dec = cen.decentralized.cost;
    assert!(cen.cost <= dec * (1.0 + 1e-9), "{} > {dec}", cen.cost);
    for (i, e) in cen.ecavs.iter().enumerate() {
        in_envelope(e, &format!("centralized ECAV {i}"));
    }
    // the phantom keeps its own bounds and end-speed windows at the nodes
    let env = FlightEnvelope::section_8_3();
    let p = &cen.phantom;
    for (x, u) in p.states.iter().zip(&p.controls) {
        within(&env.speed, x[3], "phantom speed");
        within(&env.thrust, u[0], "phantom thrust");
    }
    let [w0, wf] = track.end_speed_windows();
    within(&w0, p.states[0][3], "phantom start speed");
    within(&wf, p.states.last().unwrap()[3], "phantom end speed");
    // and every ECAV is on its line of sight through it
    for (i, e) in cen.ecavs.iter().enumerate() {
        let radar = track.ecavs()[i].radar;
        for (r, q) in e.positions.iter().zip(&p.positions) {
            let a: Vec<f64> = (0..3).map(|c| r[c] - radar[c]).collect();
            let b: Vec<f64> = (0..3).map(|c| q[c] - radar[c]).collect();
            let dot: f64 = (0..3).map(|c| a[c] * b[c]).sum();
            assert!((dot / (norm(&a) * norm(&b)) - 1.0).abs() < 1e-9, "ECAV {i}");
        }
    }
}

/// A joint solve cut short (a few SQP iterations from the feasible warm
/// start) reports that it did not converge, and returns a feasible point
/// no worse than the decentralized one: on the lines of sight through its
/// phantom, in the envelope, within the phantom's bounds.
#[test]
fn a_centralized_solve_cut_short_keeps_the_best_feasible_point() {
    let track = phantom(&[1, 2]).unwrap();
    for max_iter in [1, 2, 4] {
        let settings = Centralized {
            phantom: CentralPhantom::Nodal,
            joint: Some(SolveOptions {
                sqp: SqpSettings {
                    max_iter,
                    ..SqpSettings::default()
                },
                ..SolveOptions::default()
            }),
            ..Centralized::default()
        };
        let cen = solve_centralized(&track, 8, &settings).unwrap();
        assert!(!cen.status.is_success(), "{max_iter}: {:?}", cen.status);
        let dec = cen.decentralized.cost;
        assert!(cen.cost <= dec, "{max_iter}: {} > {dec}", cen.cost);
        for (i, e) in cen.ecavs.iter().enumerate() {
            in_envelope(e, &format!("{max_iter}: ECAV {i}"));
            let radar = track.ecavs()[i].radar;
            for (r, q) in e.positions.iter().zip(&cen.phantom.positions) {
                let a: Vec<f64> = (0..3).map(|c| r[c] - radar[c]).collect();
                let b: Vec<f64> = (0..3).map(|c| q[c] - radar[c]).collect();
                let dot: f64 = (0..3).map(|c| a[c] * b[c]).sum();
                assert!((dot / (norm(&a) * norm(&b)) - 1.0).abs() < 1e-9);
            }
        }
        let env = FlightEnvelope::section_8_3();
        for (x, u) in cen.phantom.states.iter().zip(&cen.phantom.controls) {
            within(&env.speed, x[3], "phantom speed");
            within(&env.thrust, u[0], "phantom thrust");
        }
        eprintln!("{max_iter}: {:?} {}", cen.status, cen.message);
    }
}
