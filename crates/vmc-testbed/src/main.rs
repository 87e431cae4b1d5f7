//! `vmc-testbed`: the camera → vision → planner → controller → robots loop of
//! the dissertation's Sec. 8.4.

fn main() {
    println!("vmc-testbed {}", env!("CARGO_PKG_VERSION"));
}
