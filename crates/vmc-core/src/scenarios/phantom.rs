//! The phantom track of Sec. 8.3: four ECAVs against four radars, one
//! phantom from `[−6709.4, −4357.1, 3600]` to `[−2975, −3642.4, 3918.1]` m
//! (east-north-up), PCP end values of Table 8.8.
//!
//! The text gives no mission time. [`PHANTOM_TF`] is the phantom's chord
//! over the mean of its soft end speeds, `3815.459 / 145 = 26.3135 s`: the
//! time of the straight phantom at 145 m/s (`PHANTOM_LVLH.md` 1.8).

use crate::phantom::{Ecav, PhantomTrack};
use crate::problem::ProblemError;

/// The phantom's start (m).
pub const PHANTOM_START: [f64; 3] = [-6709.4, -4357.1, 3600.0];
/// The phantom's end (m).
pub const PHANTOM_END: [f64; 3] = [-2975.0, -3642.4, 3918.1];
/// Radars 1–4 (m), ECAV `i` paired with radar `i`.
pub const PHANTOM_RADARS: [[f64; 3]; 4] = [
    [1000.0, -4000.0, 10.0],
    [0.0, 4000.0, 60.0],
    [-10000.0, -7000.0, -30.0],
    [5000.0, -9000.0, 50.0],
];
/// `ν(t_0)`, `ν(t_f)` of ECAVs 1–4 (Table 8.8).
pub const PHANTOM_PCPS: [[f64; 2]; 4] = [[0.7, 0.65], [0.5, 0.44], [0.51, 0.54], [0.6, 0.55]];
/// The mission time (s): not in the text (module docs).
pub const PHANTOM_TF: f64 = 26.3135;
/// The node counts of Tables 8.9–8.10.
pub const PHANTOM_NODES: [usize; 5] = [6, 8, 10, 12, 14];

/// The phantom track with the ECAVs `ecavs` (numbered 1–4 as in the
/// dissertation, e.g. `&[1, 2]` for the second row of Tables 8.9–8.10).
///
/// # Errors
///
/// [`ProblemError::Invalid`] naming `ecavs` for an empty set or a number
/// outside 1–4.
pub fn phantom(ecavs: &[usize]) -> Result<PhantomTrack, ProblemError> {
    let chosen = ecavs
        .iter()
        .map(|&i| match i {
            1..=4 => Ok(Ecav {
                radar: PHANTOM_RADARS[i - 1],
                pcp: PHANTOM_PCPS[i - 1],
            }),
            _ => Err(ProblemError::Invalid {
                field: "ecavs".into(),
                reason: format!("ECAV {i} does not exist: the dissertation has ECAVs 1-4"),
            }),
        })
        .collect::<Result<Vec<_>, _>>()?;
    PhantomTrack::new(chosen, PHANTOM_START, PHANTOM_END, PHANTOM_TF)
}
