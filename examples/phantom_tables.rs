//! Tables 8.9–8.12 (the phantom track) in the dissertation's layout: ECAV
//! sets {1} … {1,2,3,4} × 6 … 14 nodes, the decentralized and centralized
//! CPU times and indices, ours beside the dissertation's, then the two ratio
//! tables with the conventions `PHANTOM_LVLH.md` found: Table 8.11 is
//! `CPU_dec / CPU_cen`, Table 8.12 `(J_dec − J_cen) / J_dec`.
//!
//! "n-node" is read as n LGL points (N = n − 1). The absolute indices are not
//! reproducible from the printed data (the mission time, the phantom's shape
//! and ν's bounds are not given; `PHANTOM_LVLH.md` 1.12): compare the
//! structure, not the values.
//!
//! `cargo run --release --example phantom_tables [-- --nodes 6,8] [--candidates]`

use vmc::scenarios::{PHANTOM_NODES, phantom};
use vmc::transcribe::{Centralized, solve_centralized};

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

/// Table 8.9: (CPU time s, index) per ECAV set and node count.
const TABLE_8_9: [[(f64, f64); 5]; 4] = [
    [
        (2.22, 241272.7),
        (3.34, 236322.3),
        (11.23, 236493.4),
        (17.96, 236384.6),
        (36.05, 235474.9),
    ],
    [
        (3.15, 501820.1),
        (5.11, 488822.2),
        (15.13, 489491.4),
        (28.40, 488751.5),
        (71.04, 487030.8),
    ],
    [
        (4.35, 1125091.0),
        (8.88, 1107232.0),
        (19.64, 1099076.0),
        (53.34, 1095805.0),
        (111.39, 1095169.0),
    ],
    [
        (7.77, 1476896.0),
        (13.32, 1457767.0),
        (34.76, 1447756.0),
        (89.24, 1440355.0),
        (123.85, 1440015.0),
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
        "{:<10} {:>6} {:>10} {:>10} {:>14} {:>14}  best candidate / status",
        "ECAVs", "nodes", "ms", "(s)", "index", "(index)"
    );
    for set in 1..=4 {
        let ecavs: Vec<usize> = (1..=set).collect();
        let track = phantom(&ecavs).unwrap();
        for &n in &nodes {
            let col = PHANTOM_NODES.iter().position(|&x| x == n);
            let cen = solve_centralized(&track, n, &Centralized::default()).unwrap();
            let sol = &cen.decentralized;
            let (cpu, index) = col.map_or((f64::NAN, f64::NAN), |c| TABLE_8_10[set - 1][c]);
            let (cpu_c, index_c) = col.map_or((f64::NAN, f64::NAN), |c| TABLE_8_9[set - 1][c]);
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
            println!(
                "{:<10} {:>6} {:>10.2} {:>10.2} {:>14.6e} {:>14.1}  centralized {:?}",
                "",
                "",
                1e3 * cen.wall_time,
                cpu_c,
                cen.cost,
                index_c,
                cen.status
            );
            let time_ratio = 100.0 * sol.wall_time / cen.wall_time;
            let index_rise = 100.0 * (sol.cost - cen.cost) / sol.cost;
            let (t811, t812) = col.map_or((f64::NAN, f64::NAN), |c| {
                let (d, cc) = (TABLE_8_10[set - 1][c], TABLE_8_9[set - 1][c]);
                (100.0 * d.0 / cc.0, 100.0 * (d.1 - cc.1) / d.1)
            });
            println!(
                "{:<17} Table 8.11 CPU_dec/CPU_cen {time_ratio:.2} % ({t811:.2} %), Table 8.12 (J_dec - J_cen)/J_dec {index_rise:.2} % ({t812:.2} %)",
                ""
            );
            if !args.iter().any(|a| a == "--candidates") {
                continue;
            }
            for c in &sol.candidates {
                let ecavs = c
                    .ecavs
                    .iter()
                    .map(|s| {
                        (
                            s.status,
                            s.stats.iterations,
                            (1e3 * s.stats.wall_time).round(),
                        )
                    })
                    .collect::<Vec<_>>();
                let what = match (&c.rejected, &c.lost) {
                    (Some(r), _) => format!("rejected: {r}"),
                    (None, Some(l)) => {
                        format!("lost: {l}; ECAVs (status, SQP iterations, ms) {ecavs:?}")
                    }
                    (None, None) => format!(
                        "J {:.6e}, ECAVs (status, SQP iterations, ms) {ecavs:?}",
                        c.cost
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
