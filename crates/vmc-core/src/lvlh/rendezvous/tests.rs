//! The energy-optimal MC rendezvous against the full-space baseline of the
//! same problem and the Gramian lower bound. The scenario is the project's
//! own (the dissertation gives no LVLH numbers): the orbit μ⊕, R = 6778 km,
//! lengths in km, the shadowee of the specification's general trials.

use super::*;
use crate::nlp::Status;

use crate::scenarios::{
    RENDEZVOUS_REFERENCE as R_REF, RENDEZVOUS_SHADOWEE as SHADOWEE, RENDEZVOUS_TF as T_F,
    rendezvous as problem, rendezvous_orbit as cw,
};

fn solve(method: RendezvousMethod) -> RendezvousPlan {
    let plan = problem().solve(method, &SqpSettings::default()).unwrap();
    assert_eq!(plan.sqp.status, Status::Solved, "{method:?}");
    plan
}

const BVMC: RendezvousMethod = RendezvousMethod::Bvmc {
    n_control: 10,
    degree: 4,
    nodes_per_span: 8,
};

#[test]
fn mc_costs_are_ordered_above_the_baseline_and_the_gramian_bound() {
    let gram = problem().gramian_minimum().unwrap();
    let base = solve(RendezvousMethod::Baseline { nodes: 24 });
    let vmc = solve(RendezvousMethod::Vmc { nodes: 16 });
    let bvmc = solve(BVMC);
    // the MC restriction costs a lot more than the free transfer
    assert!(
        base.cost > 1.5 * gram.cost,
        "{} vs {}",
        base.cost,
        gram.cost
    );
    for plan in [&vmc, &bvmc] {
        assert!(
            plan.cost >= base.cost * (1.0 - 1e-6),
            "{:?}: {} < baseline {}",
            plan.method,
            plan.cost,
            base.cost
        );
        assert!(plan.cost <= base.cost * (1.0 + 1e-3), "{:?}", plan.method);
    }
    // every plan meets the end states
    for plan in [&vmc, &bvmc, &base] {
        let p = plan.problem();
        for (s, x) in [
            (plan.states[0], p.start_state()),
            (*plan.states.last().unwrap(), p.end_state()),
        ] {
            for i in 0..6 {
                let scale = if i < 3 { 1.0 } else { cw().mean_motion };
                assert!((s[i] - x[i]).abs() < 1e-9 * scale, "{:?}", plan.method);
            }
        }
    }
}

#[test]
fn vmc_converges_to_the_baseline_as_the_nodes_grow() {
    let reference = solve(RendezvousMethod::Baseline { nodes: 30 }).cost;
    let errors: Vec<f64> = [5, 7, 9, 12]
        .iter()
        .map(|&nodes| (solve(RendezvousMethod::Vmc { nodes }).cost / reference - 1.0).abs())
        .collect();
    // spectral: each two more nodes gain at least a factor 10 until the
    // round-off floor
    assert!(
        errors.windows(2).take(2).all(|e| e[1] < 0.1 * e[0]),
        "{errors:?}"
    );
    assert!(errors[3] < 1e-10, "{errors:?}");
}

fn rk4(f: impl Fn(f64) -> [f64; 3], s0: [f64; 6], t_f: f64, steps: usize) -> Vec<[f64; 6]> {
    let m = cw();
    let rate = |s: &[f64; 6], t: f64| {
        let mut d = [0.0; 6];
        m.dynamics(&s[..], &f(t)[..], t, &mut d);
        d
    };
    let h = t_f / steps as f64;
    let mut s = s0;
    let mut out = vec![s];
    for k in 0..steps {
        let t = k as f64 * h;
        let k1 = rate(&s, t);
        let k2 = rate(
            &std::array::from_fn(|i| s[i] + 0.5 * h * k1[i]),
            t + 0.5 * h,
        );
        let k3 = rate(
            &std::array::from_fn(|i| s[i] + 0.5 * h * k2[i]),
            t + 0.5 * h,
        );
        let k4 = rate(&std::array::from_fn(|i| s[i] + h * k3[i]), t + h);
        s = std::array::from_fn(|i| s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        out.push(s);
    }
    out
}

#[test]
fn the_planned_thrust_flies_the_planned_path() {
    let steps = 1500;
    for plan in [solve(RendezvousMethod::Vmc { nodes: 12 }), solve(BVMC)] {
        let path = rk4(|t| plan.thrust_at(t), plan.states[0], T_F, steps);
        let mut worst: f64 = 0.0;
        for (k, s) in path.iter().enumerate() {
            let t = T_F * k as f64 / steps as f64;
            let planned = plan.state_at(t);
            worst = worst.max(norm(&sub(&s[..3], &planned[..3])));
            // and the planned path is on the line of sight
            let q = sub(&plan.problem().shadowee(t).r, &R_REF);
            let r = sub(&planned[..3], &R_REF);
            let cross = norm(&[
                r[1] * q[2] - r[2] * q[1],
                r[2] * q[0] - r[0] * q[2],
                r[0] * q[1] - r[1] * q[0],
            ]);
            assert!(
                cross < 1e-12 * norm(&q).powi(2),
                "{:?} off the line",
                plan.method
            );
        }
        assert!(worst < 1e-9, "{:?}: {worst:e} km", plan.method);
    }
    // the baseline's interpolated controls reproduce its nodes to the mesh error
    let base = solve(RendezvousMethod::Baseline { nodes: 24 });
    let path = rk4(|t| base.thrust_at(t), base.states[0], T_F, steps);
    let end = path.last().unwrap();
    assert!(norm(&sub(&end[..3], &base.states.last().unwrap()[..3])) < 1e-6);
}

#[test]
fn the_gramian_transfer_is_the_closed_form_minimum() {
    let p = problem();
    let (x0, xf) = (p.start_state(), p.end_state());
    let gram = p.gramian_minimum().unwrap();
    // Van Loan's Φ is the CW closed form
    let (phi, _) = gramian(1.7);
    let closed = unit_transition(1.7);
    assert!((phi - closed).abs().max() < 1e-13);
    // it starts and ends on the states, and its thrust flies it there
    let (s0, sf) = (gram.state_at(0.0), gram.state_at(T_F));
    for i in 0..6 {
        assert!(
            (s0[i] - x0[i]).abs() < 1e-12 && (sf[i] - xf[i]).abs() < 1e-11,
            "{i}"
        );
    }
    let path = rk4(|t| gram.thrust_at(t), x0, T_F, 1500);
    for (k, s) in path.iter().enumerate().step_by(100) {
        let planned = gram.state_at(T_F * k as f64 / 1500.0);
        assert!(norm(&sub(&s[..3], &planned[..3])) < 1e-10);
    }
    // its cost is the quadrature of its thrust
    let lgl = Lgl::new(40).unwrap();
    let j: f64 = lgl
        .times(0.0, T_F)
        .unwrap()
        .iter()
        .zip(lgl.weights())
        .map(|(&t, w)| {
            let u = gram.thrust_at(t);
            0.5 * T_F * w * dot(&u, &u)
        })
        .sum();
    assert!((j / gram.cost - 1.0).abs() < 1e-10, "{j} vs {}", gram.cost);
}

#[test]
fn bad_input_is_named() {
    let e = McRendezvous::new(cw(), SHADOWEE, 10.0, 10.0, R_REF, 0.0, 0.0).unwrap_err();
    assert!(matches!(e, LvlhError::NonPositiveDuration { .. }));
    let on = [SHADOWEE[0], SHADOWEE[1], SHADOWEE[2]];
    let e = McRendezvous::new(cw(), SHADOWEE, 0.0, T_F, on, 0.0, 0.0).unwrap_err();
    assert!(matches!(e, LvlhError::ReferenceOnShadowee { .. }));
    let e =
        McRendezvous::new(cw(), SHADOWEE, 0.0, T_F, [f64::NAN, 0.0, 0.0], 0.0, 0.0).unwrap_err();
    assert!(e.to_string().starts_with("r_ref[0]"), "{e}");
    let s = SqpSettings::default();
    for (method, field) in [
        (RendezvousMethod::Vmc { nodes: 4 }, "nodes"),
        (RendezvousMethod::Baseline { nodes: 2 }, "nodes"),
        (
            RendezvousMethod::Bvmc {
                n_control: 8,
                degree: 1,
                nodes_per_span: 5,
            },
            "degree",
        ),
        (
            RendezvousMethod::Bvmc {
                n_control: 4,
                degree: 3,
                nodes_per_span: 5,
            },
            "n_control",
        ),
        (
            RendezvousMethod::Bvmc {
                n_control: 8,
                degree: 3,
                nodes_per_span: 2,
            },
            "nodes_per_span",
        ),
    ] {
        let e = problem().solve(method, &s).unwrap_err();
        assert!(e.to_string().starts_with(field), "{method:?}: {e}");
    }
    // the shadowee passes through the reference at the middle node
    let mid = cw().propagate(&SHADOWEE, 0.5 * T_F);
    let p =
        McRendezvous::new(cw(), SHADOWEE, 0.0, T_F, [mid[0], mid[1], mid[2]], 0.0, 0.0).unwrap();
    let e = p.solve(RendezvousMethod::Vmc { nodes: 5 }, &s).unwrap_err();
    assert!(matches!(e, LvlhError::SingularGeometry { .. }), "{e}");
    let e = GramianRendezvous::new(cw(), [0.0; 6], [0.0; 6], 5.0, 1.0).unwrap_err();
    assert!(matches!(e, LvlhError::NonPositiveDuration { .. }));
}
