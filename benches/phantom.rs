//! The phantom track (Ch. 6, Sec. 8.3): the four ECAVs at 14 LGL points,
//! decentralized over the six candidates of Sec. 8.3, and centralized
//! (the joint NLP alone, from the best decentralized candidate).
//!
//! Run: `cargo bench --bench phantom`. The tables at every node count and
//! ECAV set: `cargo run --release --example phantom_tables`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use vmc::scenarios::phantom;
use vmc::transcribe::{Centralized, Decentralized, solve_centralized, solve_decentralized};

const NODES: usize = 14;

fn decentralized(c: &mut Criterion) {
    let track = phantom(&[1, 2, 3, 4]).expect("the Sec. 8.3 ECAVs");
    let settings = Decentralized::default();
    let sol = solve_decentralized(&track, NODES, &settings).expect("valid settings");
    println!(
        "decentralized, 4 ECAVs, {NODES} nodes: {:?}, J = {:.6e}, best {:?}",
        sol.status,
        sol.cost,
        sol.best().map(|b| b.degrees)
    );
    c.bench_function("phantom/decentralized_4ecavs_14", |b| {
        b.iter(|| solve_decentralized(black_box(&track), NODES, &settings).expect("valid settings"))
    });
}

fn centralized(c: &mut Criterion) {
    let track = phantom(&[1, 2, 3, 4]).expect("the Sec. 8.3 ECAVs");
    let settings = Centralized::default();
    let sol = solve_centralized(&track, NODES, &settings).expect("a warm start");
    println!(
        "centralized, 4 ECAVs, {NODES} nodes: {:?}, J = {:.6e}, joint solve {:.1} ms",
        sol.status,
        sol.cost,
        1e3 * sol.wall_time
    );
    // the whole call, the decentralized warm start included
    c.bench_function("phantom/centralized_4ecavs_14", |b| {
        b.iter(|| solve_centralized(black_box(&track), NODES, &settings).expect("a warm start"))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(10)
        .measurement_time(Duration::from_secs(3));
    targets = decentralized, centralized
}
criterion_main!(benches);
