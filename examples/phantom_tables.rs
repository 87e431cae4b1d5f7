//! Table 8.10 (decentralized phantom track) in the dissertation's layout:
//! ECAV sets {1} … {1,2,3,4} × 6 … 14 nodes, CPU time and index, ours beside
//! the dissertation's.
//!
//! "n-node" is read as n LGL points (N = n − 1). The absolute indices are not
//! reproducible from the printed data (the mission time, the phantom's shape
//! and ν's bounds are not given; `PHANTOM_LVLH.md` 1.12): compare the
//! structure, not the values.
//!
//! `cargo run --release --example phantom_tables [-- --nodes 6,8]`

use vmc::scenarios::{PHANTOM_NODES, phantom};
use vmc::transcribe::{Decentralized, solve_decentralized};

/// Table 8.10: (CPU time s, index) per ECAV set and node count.
const TABLE_8_10: [[(f64, f64); 5]; 4] = [
    [
        (1.06, 248994.08),
        (1.08, 238455.45),
        (1.13, 237681.10),
        (1.15, 236878.54),
        (1.59, 235628.30),
    ],
    [
        (0.99, 549076.30),
        (1.01, 528893.10),
        (1.08, 528235.99),
        (1.11, 526424.92),
        (1.30, 524572.43),
    ],
    [
        (0.97, 1250044.0),
        (0.99, 1215156.0),
        (1.05, 1208292.0),
        (1.08, 1200567.0),
        (1.26, 1200893.0),
    ],
    [
        (0.95, 1603942.0),
        (1.05, 1561380.0),
        (1.04, 1552859.0),
        (1.07, 1543076.0),
        (1.21, 1541672.0),
    ],
];

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let nodes: Vec<usize> = match args.iter().position(|a| a == "--nodes") {
        Some(i) => args[i + 1].split(',').map(|s| s.parse().unwrap()).collect(),
        None => PHANTOM_NODES.to_vec(),
    };
    println!("Table 8.10, decentralized: ours (dissertation); n-node = n LGL points");
    println!(
        "{:<10} {:>6} {:>10} {:>10} {:>14} {:>14}  {}",
        "ECAVs", "nodes", "ms", "(s)", "index", "(index)", "best candidate / status"
    );
    for set in 1..=4 {
        let ecavs: Vec<usize> = (1..=set).collect();
        let track = phantom(&ecavs).unwrap();
        for &n in &nodes {
            let col = PHANTOM_NODES.iter().position(|&x| x == n);
            let sol = solve_decentralized(&track, n, &Decentralized::default()).unwrap();
            let (cpu, index) = col.map_or((f64::NAN, f64::NAN), |c| TABLE_8_10[set - 1][c]);
            let best = sol
                .best()
                .map_or("none".to_string(), |c| format!("{:?}", c.degrees));
            println!(
                "{:<10} {:>6} {:>10.2} {:>10.2} {:>14.6e} {:>14.1}  {best} {:?}",
                format!("{ecavs:?}"),
                n,
                1e3 * sol.wall_time,
                cpu,
                sol.cost,
                index,
                sol.status
            );
            for c in &sol.candidates {
                let what = match &c.rejected {
                    Some(r) => format!("rejected: {r}"),
                    None => format!(
                        "J {:.6e}, ECAVs {:?}",
                        c.cost,
                        c.ecavs.iter().map(|s| s.status).collect::<Vec<_>>()
                    ),
                };
                println!(
                    "    {:?} end speeds {:.1}/{:.1}: {what}",
                    c.degrees, c.end_speeds[0], c.end_speeds[1]
                );
            }
        }
    }
}
