//! Problems in the schema of `Problem.to_dict()`: the form a problem is
//! written to files (`vmc solve problem.toml`, sweep files) and pickled in.
//!
//! The top level is parsed field by field, so that every error names the field
//! it is about (`initial.heading`, `state_bounds[2]`, `obstacles[1]`); the
//! values then go through the core's `ProblemBuilder`, whose validation names
//! the field the same way.
//!
//! ```text
//! model            {"model": "unicycle" | "double_integrator" | "boat", ...parameters}
//! t0               number (default 0)
//! final_time       {"fixed": tf} | {"free": {"guess": g, "lower": lo, "upper": hi}}
//! cost             {"mayer": [...], "lagrange": [...]} (default minimum time)
//! initial, final   {"position": [...], "velocity": [...], "heading": rad, "drift": [...] (final only)}
//! state_bounds     one {"lower": lo, "upper": hi} (or [lo, hi]) per state, a missing end free
//! control_bounds   the same per control
//! obstacles        {"obstacles": [{"shape": "circle", ...}], "vehicle_radius": r} or a list
//! moving_obstacles [{"times": [...], "points": [[x, y]], "radius": r}]
//! ```
//!
//! How the obstacles are written in the NLP is a solve option
//! (`options={"obstacle_form": "signed_distance"}`), not part of the problem.

use serde::Deserialize;
use serde::de::DeserializeOwned;
use serde_json::{Map, Value};
use vmc_core::geometry::{MovingDisc, MovingDiscSpec, Obstacle, ObstacleSpec, Obstacles};
use vmc_core::model::{AnyModel, Bound as ValueBound, Model};
use vmc_core::problem::{Cost, FinalTime, Problem, ProblemBuilder};

use crate::error::{geometry_within, invalid_at, py_err, solver_error};
use crate::ocp::AnyProblem;
use pyo3::PyResult;

const FIELDS: [&str; 10] = [
    "model",
    "t0",
    "final_time",
    "cost",
    "initial",
    "final",
    "state_bounds",
    "control_bounds",
    "obstacles",
    "moving_obstacles",
];

/// `value` as a `T`, the error prefixed by `field`.
fn parse<T: DeserializeOwned>(field: &str, value: &Value) -> PyResult<T> {
    T::deserialize(value).map_err(|e| invalid_at(field, e))
}

#[derive(Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
enum FinalTimeDict {
    Fixed(f64),
    Free {
        guess: f64,
        #[serde(default)]
        lower: Option<f64>,
        #[serde(default)]
        upper: Option<f64>,
    },
}

#[derive(Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct EndpointDict {
    #[serde(default)]
    position: Option<Vec<f64>>,
    #[serde(default)]
    drift: Option<Vec<f64>>,
    #[serde(default)]
    velocity: Option<Vec<f64>>,
    #[serde(default)]
    heading: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BoundDict {
    #[serde(default)]
    lower: Option<f64>,
    #[serde(default)]
    upper: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ObstaclesDict {
    obstacles: Vec<Value>,
    #[serde(default)]
    vehicle_radius: f64,
}

fn bounds(field: &str, value: &Value) -> PyResult<Vec<ValueBound>> {
    let items: Vec<Value> = parse(field, value)?;
    items
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let name = format!("{field}[{i}]");
            let (lo, hi) = match v {
                Value::Array(_) => parse::<(Option<f64>, Option<f64>)>(&name, v)?,
                _ => {
                    let b: BoundDict = parse(&name, v)?;
                    (b.lower, b.upper)
                }
            };
            let (lo, hi) = (lo.unwrap_or(f64::NEG_INFINITY), hi.unwrap_or(f64::INFINITY));
            py_err(ValueBound::new(&name, lo, hi))
        })
        .collect()
}

fn obstacles(value: &Value) -> PyResult<Obstacles> {
    let dict = match value {
        Value::Array(items) => ObstaclesDict {
            obstacles: items.clone(),
            vehicle_radius: 0.0,
        },
        _ => parse("obstacles", value)?,
    };
    let mut list = Vec::with_capacity(dict.obstacles.len());
    for (i, v) in dict.obstacles.iter().enumerate() {
        let field = format!("obstacles[{i}]");
        let spec: ObstacleSpec = parse(&field, v)?;
        list.push(Obstacle::new(spec).map_err(|e| geometry_within(&field, &e))?);
    }
    Obstacles::new(list, dict.vehicle_radius).map_err(|e| geometry_within("obstacles", &e))
}

fn endpoint<M: Model>(
    mut b: ProblemBuilder<M>,
    name: &str,
    value: &Value,
) -> PyResult<ProblemBuilder<M>> {
    let e: EndpointDict = parse(name, value)?;
    let initial = name == "initial";
    match (&e.position, &e.drift, initial) {
        (Some(p), None, true) => b = b.initial_position(p.clone()),
        (Some(p), None, false) => b = b.final_position(p.clone()),
        (Some(p), Some(w), false) => b = b.final_moving_target(p.clone(), w.clone()),
        (_, Some(_), true) => {
            return Err(invalid_at(
                "initial.drift",
                "a moving target is only allowed at the final time",
            ));
        }
        (None, Some(_), false) => {
            return Err(invalid_at(
                "final.drift",
                "a moving target needs a position",
            ));
        }
        (None, None, _) => {}
    }
    if let Some(v) = &e.velocity {
        b = if initial {
            b.initial_velocity(v.clone())
        } else {
            b.final_velocity(v.clone())
        };
    }
    if let Some(theta) = e.heading {
        b = if initial {
            b.initial_heading(theta)
        } else {
            b.final_heading(theta)
        };
    }
    Ok(b)
}

fn build<M: Model>(model: M, fields: &Map<String, Value>) -> PyResult<Problem<M>> {
    let mut b = Problem::builder(model);
    if let Some(v) = fields.get("t0") {
        b = b.t0(parse("t0", v)?);
    }
    if let Some(v) = fields.get("final_time") {
        b = b.final_time(match parse::<FinalTimeDict>("final_time", v)? {
            FinalTimeDict::Fixed(tf) => FinalTime::Fixed(tf),
            FinalTimeDict::Free {
                guess,
                lower,
                upper,
            } => FinalTime::Free {
                guess,
                lower: lower.unwrap_or(f64::NEG_INFINITY),
                upper: upper.unwrap_or(f64::INFINITY),
            },
        });
    }
    if let Some(v) = fields.get("cost") {
        b = b.cost(parse::<Cost>("cost", v)?);
    }
    for name in ["initial", "final"] {
        if let Some(v) = fields.get(name) {
            b = endpoint(b, name, v)?;
        }
    }
    if let Some(v) = fields.get("state_bounds") {
        b = b.state_bounds(bounds("state_bounds", v)?);
    }
    if let Some(v) = fields.get("control_bounds") {
        b = b.control_bounds(bounds("control_bounds", v)?);
    }
    if let Some(v) = fields.get("obstacles") {
        b = b.obstacles(obstacles(v)?);
    }
    if let Some(v) = fields.get("moving_obstacles") {
        let items: Vec<Value> = parse("moving_obstacles", v)?;
        let discs = items
            .iter()
            .enumerate()
            .map(|(i, d)| {
                // Parsed as its spec and validated here, so that the geometry
                // error keeps its field instead of becoming serde's text.
                let field = format!("moving_obstacles[{i}]");
                MovingDisc::try_from(parse::<MovingDiscSpec>(&field, d)?)
                    .map_err(|e| geometry_within(&field, &e))
            })
            .collect::<PyResult<Vec<_>>>()?;
        b = b.moving_obstacles(discs);
    }
    py_err(b.build())
}

/// The problem of a `Problem.to_dict()`-schema JSON text.
pub fn problem_from_dict_json(json: &str) -> PyResult<AnyProblem> {
    let value: Value = serde_json::from_str(json).map_err(|e| invalid_at("problem", e))?;
    let Value::Object(fields) = value else {
        return Err(invalid_at("problem", "expected a table (dict) of fields"));
    };
    if let Some(unknown) = fields.keys().find(|k| !FIELDS.contains(&k.as_str())) {
        return Err(invalid_at(
            unknown.as_str(),
            format!("unknown field, expected one of {}", FIELDS.join(", ")),
        ));
    }
    let model = fields
        .get("model")
        .ok_or_else(|| invalid_at("model", "missing (e.g. {\"model\": \"unicycle\"})"))?;
    Ok(match parse::<AnyModel>("model", model)? {
        AnyModel::DoubleIntegrator(m) => AnyProblem::DoubleIntegrator(build(m, &fields)?),
        AnyModel::Unicycle(m) => AnyProblem::Unicycle(build(m, &fields)?),
        AnyModel::Boat(m) => AnyProblem::Boat(build(m, &fields)?),
    })
}

/// The `Problem.to_dict()` form of a problem: the core's serialization with the
/// model tagged by its name (`{"model": "unicycle", ...}`), so that it reads back.
pub fn problem_to_dict_json(problem: &AnyProblem) -> PyResult<String> {
    let (value, model) = match problem {
        AnyProblem::DoubleIntegrator(p) => (
            serde_json::to_value(p),
            serde_json::to_value(AnyModel::DoubleIntegrator(*p.model())),
        ),
        AnyProblem::Unicycle(p) => (
            serde_json::to_value(p),
            serde_json::to_value(AnyModel::Unicycle(*p.model())),
        ),
        AnyProblem::Boat(p) => (
            serde_json::to_value(p),
            serde_json::to_value(AnyModel::Boat(*p.model())),
        ),
    };
    let mut value = value.map_err(solver_error)?;
    if let Value::Object(fields) = &mut value {
        fields.insert("model".into(), model.map_err(solver_error)?);
    }
    serde_json::to_string(&value).map_err(solver_error)
}
