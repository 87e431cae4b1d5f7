//! The energy-optimal motion-camouflage rendezvous in the LVLH frame (Ch. 7)
//! with the project's numbers: the dissertation gives none for it. A circular
//! orbit of radius 6778 km about the Earth, lengths in km, the free shadowee
//! of `PHANTOM_LVLH.md`'s general trials, the shadower starting at a fixed
//! reference point and flying motion camouflage toward the shadowee.

use crate::lvlh::McRendezvous;
use crate::model::ClohessyWiltshire;

/// The Earth's gravitational parameter μ⊕ (km³/s²).
pub const RENDEZVOUS_MU: f64 = 398_600.441_8;
/// The orbit's radius (km).
pub const RENDEZVOUS_ORBIT_RADIUS: f64 = 6778.0;
/// The shadowee's `[x, y, z, ẋ, ẏ, ż]` at `t = 0` (km, km/s).
pub const RENDEZVOUS_SHADOWEE: [f64; 6] = [0.5, -1.0, 0.3, 5e-4, -1.1e-3, 2e-4];
/// The fixed reference point, where the shadower starts (km).
pub const RENDEZVOUS_REFERENCE: [f64; 3] = [3.0, 2.0, 1.5];
/// The final time (s).
pub const RENDEZVOUS_TF: f64 = 1500.0;
/// The PCP's rates `ν̇(0)` and `ν̇(t_f)` (1/s).
pub const RENDEZVOUS_NU_DOT: [f64; 2] = [2e-4, 0.0];

/// The scenario's orbit: `n = √(μ⊕ / R³)`.
pub fn rendezvous_orbit() -> ClohessyWiltshire {
    ClohessyWiltshire::from_orbit(RENDEZVOUS_MU, RENDEZVOUS_ORBIT_RADIUS)
        .expect("the scenario's orbit is valid")
}

/// The rendezvous problem with the scenario's numbers, from `t = 0`.
pub fn rendezvous() -> McRendezvous {
    let [nu_dot0, nu_dot_f] = RENDEZVOUS_NU_DOT;
    McRendezvous::new(
        rendezvous_orbit(),
        RENDEZVOUS_SHADOWEE,
        0.0,
        RENDEZVOUS_TF,
        RENDEZVOUS_REFERENCE,
        nu_dot0,
        nu_dot_f,
    )
    .expect("the scenario's numbers are valid")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lvlh::SimulationConfig;

    #[test]
    fn the_orbit_is_the_simulations_default() {
        let n = rendezvous_orbit().mean_motion;
        assert_eq!(n, SimulationConfig::default().cw.mean_motion);
        // a 6778 km orbit's period is about 92.6 minutes
        let period = 2.0 * std::f64::consts::PI / n / 60.0;
        assert!((period - 92.56).abs() < 0.05, "{period}");
    }
}
