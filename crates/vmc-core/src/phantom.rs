//! Phantom track generation (Ch. 6): electronic combat air vehicles (ECAVs)
//! that make a radar network see one coherent aircraft, the phantom, where
//! there is none.
//!
//! ECAV `i` flies on the line of sight from its radar `R_i` to the phantom
//! `r_p` (Eq. 2.1 with the radar as the fixed reference point):
//!
//! ```text
//! r_i(t) = R_i + ν_i(t) (r_p(t) − R_i),      ν_i(t_0) = ν_i,0,  ν_i(t_f) = ν_i,f
//! ```
//!
//! with the end values of Table 8.8, so its ends lie on the lines of sight
//! through the phantom's ends. Every aircraft is the point mass of
//! [`Aircraft`] (Eq. 6.1); the ECAVs keep the whole [`FlightEnvelope`]
//! (with the rates of `T`, `n`, `μ`), the phantom its speed and thrust
//! bounds (Sec. 8.3). The cost is `J = Σ_i ∫ T_i² dt` over the ECAVs
//! (Eq. 6.3). The phantom's end speeds are soft ("around 150 and 140 m/s,
//! although they are not necessarily to be tightly controlled"): targets of
//! the decentralized phantom's fit, and windows of ± 5 m/s about them for
//! the centralized phantom (the width is ours; [`PhantomTrack::with_end_speeds`]).
//!
//! The dissertation leaves the mission time, the phantom's shape and `ν`'s
//! bounds out; the defaults here are stated where they are set
//! ([`PhantomTrack::new`], [`crate::scenarios::phantom`]).

use serde::{Deserialize, Serialize};

use crate::model::{Aircraft, Bound, FlightEnvelope, Model};
use crate::problem::{Cost, FinalTime, Problem, ProblemError};

/// One ECAV: its radar and its PCPs at the ends.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Ecav {
    /// The radar it deceives (the fixed reference point), east-north-up m.
    pub radar: [f64; 3],
    /// `ν(t_0)` and `ν(t_f)`: its fraction of the way from the radar to the
    /// phantom at the ends.
    pub pcp: [f64; 2],
}

/// A phantom-track problem (module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhantomTrack {
    aircraft: Aircraft,
    envelope: FlightEnvelope,
    ecavs: Vec<Ecav>,
    start: [f64; 3],
    end: [f64; 3],
    end_speeds: [f64; 2],
    end_speed_tolerance: f64,
    tf: f64,
    pcp_bounds: Bound,
}

impl PhantomTrack {
    /// The phantom from `start` to `end` in the fixed time `tf` (from
    /// `t_0 = 0`), deceiving the radars of `ecavs`, with the Sec. 8.3
    /// envelope, soft end speeds of 150 and 140 m/s and `0 < ν < 1` (each
    /// ECAV strictly between its radar and the phantom; the text gives no
    /// values).
    ///
    /// # Errors
    ///
    /// [`ProblemError`] naming the field: no ECAV, a point that is not
    /// finite, `tf ≤ 0`, an end PCP outside `ν`'s bounds, or a radar at a
    /// phantom end (its line of sight has no direction).
    pub fn new(
        ecavs: Vec<Ecav>,
        start: [f64; 3],
        end: [f64; 3],
        tf: f64,
    ) -> Result<Self, ProblemError> {
        let track = Self {
            aircraft: Aircraft::default(),
            envelope: FlightEnvelope::section_8_3(),
            ecavs,
            start,
            end,
            end_speeds: [150.0, 140.0],
            end_speed_tolerance: 5.0,
            tf,
            pcp_bounds: Bound {
                lower: 0.0,
                upper: 1.0,
            },
        };
        track.validate()?;
        Ok(track)
    }

    /// The same track with another flight envelope.
    pub fn with_envelope(mut self, envelope: FlightEnvelope) -> Self {
        self.envelope = envelope;
        self
    }

    /// The same track with other soft end speeds of the phantom and the
    /// half-width of their windows (m/s).
    ///
    /// # Errors
    ///
    /// [`ProblemError::Invalid`] naming `end_speeds` or `end_speed_tolerance`
    /// unless they are finite and non-negative.
    pub fn with_end_speeds(
        mut self,
        speeds: [f64; 2],
        tolerance: f64,
    ) -> Result<Self, ProblemError> {
        if speeds.iter().any(|v| !v.is_finite() || *v < 0.0) {
            return Err(invalid("end_speeds", "must be finite and non-negative"));
        }
        if !(tolerance.is_finite() && tolerance >= 0.0) {
            return Err(invalid(
                "end_speed_tolerance",
                "must be finite and non-negative",
            ));
        }
        self.end_speeds = speeds;
        self.end_speed_tolerance = tolerance;
        Ok(self)
    }

    /// The same track with other bounds on every ECAV's `ν`.
    ///
    /// # Errors
    ///
    /// [`ProblemError`] naming `pcp_bounds` or `ecavs[i].pcp` when an end
    /// PCP falls outside them.
    pub fn with_pcp_bounds(mut self, bounds: Bound) -> Result<Self, ProblemError> {
        self.pcp_bounds = bounds;
        self.validate()?;
        Ok(self)
    }

    fn validate(&self) -> Result<(), ProblemError> {
        if self.ecavs.is_empty() {
            return Err(invalid("ecavs", "a phantom track needs at least one ECAV"));
        }
        let finite = |field: &str, p: &[f64]| {
            if p.iter().all(|v| v.is_finite()) {
                Ok(())
            } else {
                Err(invalid(field, "must be finite"))
            }
        };
        finite("start", &self.start)?;
        finite("end", &self.end)?;
        if !(self.tf.is_finite() && self.tf > 0.0) {
            return Err(invalid("tf", format!("must be positive, got {}", self.tf)));
        }
        let b = self.pcp_bounds;
        if b.lower.is_nan() || b.upper.is_nan() || b.lower >= b.upper {
            return Err(ProblemError::EmptyBound {
                field: "pcp_bounds".into(),
                lower: b.lower,
                upper: b.upper,
            });
        }
        for (i, e) in self.ecavs.iter().enumerate() {
            finite(&format!("ecavs[{i}].radar"), &e.radar)?;
            for (j, &v) in e.pcp.iter().enumerate() {
                if !(v > b.lower && v < b.upper) {
                    return Err(invalid(
                        format!("ecavs[{i}].pcp[{j}]"),
                        format!("{v} lies outside the PCP bounds ({}, {})", b.lower, b.upper),
                    ));
                }
            }
            for (name, p) in [("start", self.start), ("end", self.end)] {
                if distance(&e.radar, &p) == 0.0 {
                    return Err(invalid(
                        format!("ecavs[{i}].radar"),
                        format!("lies at the phantom's {name}: its line of sight has no direction"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The aircraft model (every ECAV's and the phantom's).
    pub fn aircraft(&self) -> &Aircraft {
        &self.aircraft
    }

    /// The ECAVs' flight envelope.
    pub fn envelope(&self) -> &FlightEnvelope {
        &self.envelope
    }

    /// The ECAVs.
    pub fn ecavs(&self) -> &[Ecav] {
        &self.ecavs
    }

    /// The phantom's start and end positions.
    pub fn phantom_ends(&self) -> [[f64; 3]; 2] {
        [self.start, self.end]
    }

    /// The phantom's soft end speeds (m/s).
    pub fn end_speeds(&self) -> [f64; 2] {
        self.end_speeds
    }

    /// The windows about the end speeds (m/s).
    pub fn end_speed_windows(&self) -> [Bound; 2] {
        self.end_speeds.map(|v| Bound {
            lower: (v - self.end_speed_tolerance).max(0.0),
            upper: v + self.end_speed_tolerance,
        })
    }

    /// The mission time `t_f` (from `t_0 = 0`).
    pub fn tf(&self) -> f64 {
        self.tf
    }

    /// The bounds on every ECAV's `ν`.
    pub fn pcp_bounds(&self) -> Bound {
        self.pcp_bounds
    }

    /// ECAV `i`'s start and end positions, on the lines of sight through
    /// the phantom's ends.
    ///
    /// # Panics
    ///
    /// If `i` is not an ECAV's index (a programmer error).
    pub fn ecav_ends(&self, i: usize) -> [[f64; 3]; 2] {
        let e = &self.ecavs[i];
        let at =
            |nu: f64, p: &[f64; 3]| std::array::from_fn(|c| e.radar[c] + nu * (p[c] - e.radar[c]));
        [at(e.pcp[0], &self.start), at(e.pcp[1], &self.end)]
    }

    /// ECAV `i`'s own problem: the aircraft from its start to its end in
    /// `t_f` within the envelope (with the control rates), `J = ∫ T² dt`.
    ///
    /// # Panics
    ///
    /// If `i` is not an ECAV's index (a programmer error).
    pub fn ecav_problem(&self, i: usize) -> Problem<Aircraft> {
        let [a, b] = self.ecav_ends(i);
        Problem::builder(self.aircraft)
            .final_time(FinalTime::Fixed(self.tf))
            .cost(thrust_squared())
            .initial_position(a.to_vec())
            .final_position(b.to_vec())
            .state_bounds(self.envelope.state_bounds())
            .control_bounds(self.envelope.control_bounds())
            .control_rate_bounds(self.envelope.control_rate_bounds())
            .build()
            .expect("a validated phantom track makes valid ECAV problems")
    }

    /// The phantom as an aircraft of its own: its ends with their speed
    /// windows, and only the speed and thrust bounds of Sec. 8.3 ("the same
    /// bounds as those of the ECAVs"); no cost (it is not part of `J`).
    pub fn phantom_problem(&self) -> Problem<Aircraft> {
        let mut states = vec![Bound::FREE; self.aircraft.dims().n_x];
        states[3] = self.envelope.speed;
        let mut controls = vec![Bound::FREE; self.aircraft.dims().n_u];
        controls[0] = self.envelope.thrust;
        let [v0, vf] = self.end_speed_windows();
        Problem::builder(self.aircraft)
            .final_time(FinalTime::Fixed(self.tf))
            .cost(Cost::control_effort(vec![0.0; 3]))
            .initial_position(self.start.to_vec())
            .final_position(self.end.to_vec())
            .initial_speed(v0)
            .final_speed(vf)
            .state_bounds(states)
            .control_bounds(controls)
            .build()
            .expect("a validated phantom track makes a valid phantom problem")
    }
}

/// `∫ T² dt` (the control effort `∫ ½ Σ w_j u_j² dt` with `w = (2, 0, 0)`).
fn thrust_squared() -> Cost {
    Cost::control_effort(vec![2.0, 0.0, 0.0])
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

fn invalid(field: impl Into<String>, reason: impl Into<String>) -> ProblemError {
    ProblemError::Invalid {
        field: field.into(),
        reason: reason.into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenarios::phantom;

    #[test]
    fn ecav_ends_lie_on_the_lines_of_sight() {
        // PHANTOM_LVLH.md 1.8: the derived end positions of the four ECAVs
        let want = [
            (
                [-4396.580, -4249.970, 2523.000],
                [-1583.750, -3767.560, 2550.265],
            ),
            (
                [-3354.700, -178.550, 1830.000],
                [-1309.000, 637.344, 1757.564],
            ),
            (
                [-8321.794, -5652.121, 1821.300],
                [-6206.500, -5186.896, 2101.974],
            ),
            (
                [-2025.640, -6214.260, 2180.000],
                [613.750, -6053.320, 2177.455],
            ),
        ];
        let track = phantom(&[1, 2, 3, 4]).unwrap();
        for (i, (a, b)) in want.iter().enumerate() {
            let [s, e] = track.ecav_ends(i);
            for c in 0..3 {
                assert!((s[c] - a[c]).abs() < 1e-3, "ECAV {} start", i + 1);
                assert!((e[c] - b[c]).abs() < 1e-3, "ECAV {} end", i + 1);
            }
        }
    }

    #[test]
    fn bad_input_names_the_field() {
        let ecav = Ecav {
            radar: [0.0; 3],
            pcp: [0.5, 0.5],
        };
        let (a, b) = ([1.0, 0.0, 0.0], [2.0, 0.0, 0.0]);
        let field = |r: Result<PhantomTrack, ProblemError>| match r {
            Err(ProblemError::Invalid { field, .. }) => field,
            Err(ProblemError::EmptyBound { field, .. }) => field,
            other => panic!("{other:?}"),
        };
        assert_eq!(field(PhantomTrack::new(vec![], a, b, 10.0)), "ecavs");
        assert_eq!(field(PhantomTrack::new(vec![ecav], a, b, 0.0)), "tf");
        let out = Ecav {
            pcp: [0.5, 1.2],
            ..ecav
        };
        assert_eq!(
            field(PhantomTrack::new(vec![out], a, b, 10.0)),
            "ecavs[0].pcp[1]"
        );
        let on_end = Ecav { radar: b, ..ecav };
        assert_eq!(
            field(PhantomTrack::new(vec![ecav, on_end], a, b, 10.0)),
            "ecavs[1].radar"
        );
        let track = PhantomTrack::new(vec![ecav], a, b, 10.0).unwrap();
        let tight = Bound {
            lower: 0.6,
            upper: 0.9,
        };
        assert_eq!(
            field(track.clone().with_pcp_bounds(tight)),
            "ecavs[0].pcp[0]"
        );
        assert_eq!(
            field(track.clone().with_end_speeds([f64::NAN, 1.0], 5.0)),
            "end_speeds"
        );
        assert_eq!(
            field(track.with_end_speeds([150.0, 140.0], -1.0)),
            "end_speed_tolerance"
        );
    }
}
