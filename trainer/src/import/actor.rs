//! The seed's actor pickle: `[weights, biases]`, two dicts of float32 arrays, weights `h1`
//! (38 x 1000), `h2`, `h3`, `out` stored inputs x outputs, biases `b1`, `b2`, `b3`, `out`
//! (seed `scripts/algo/cpo.py` `Actor.get_weights`, l.292-293; the released
//! `logs/trained_models_rl_nav/*/weights/weights_actor*.p`).

use super::numpy::{ArrayError, array};
use super::pickle::Value;
use crate::params::MlpParams;
use std::collections::BTreeMap;

/// Weight and bias names, first hidden layer first (seed `cpo.py` l.37-40).
pub const LAYERS: [(&str, &str); 4] = [("h1", "b1"), ("h2", "b2"), ("h3", "b3"), ("out", "out")];

/// Why a pickle is not the seed's actor.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum ActorError {
    /// Not a two-element list of dicts.
    NotAnActor(String),
    /// A weight or bias is missing.
    Missing {
        /// `weights` or `biases`.
        dict: &'static str,
        /// The key.
        key: &'static str,
    },
    /// An array is not a NumPy array we read.
    Array {
        /// The key.
        key: &'static str,
        /// Why.
        error: ArrayError,
    },
    /// Shapes do not chain: `h1` must be inputs x n1, `b1` n1 long, `h2` n1 x n2, ...
    Shape {
        /// The key.
        key: &'static str,
        /// What was expected.
        expected: String,
        /// The shape found.
        found: Vec<usize>,
    },
}

impl std::fmt::Display for ActorError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ActorError::NotAnActor(what) => {
                write!(f, "not the seed's actor pickle ([weights, biases]): {what}")
            }
            ActorError::Missing { dict, key } => write!(f, "the {dict} dict has no `{key}`"),
            ActorError::Array { key, error } => write!(f, "`{key}`: {error}"),
            ActorError::Shape { key, expected, found } => {
                write!(f, "`{key}` has shape {found:?}, expected {expected}")
            }
        }
    }
}

impl std::error::Error for ActorError {}

/// The network an actor pickle holds, in our row-major (outputs x inputs) layout.
pub fn actor_params(value: &Value) -> Result<MlpParams, ActorError> {
    let Value::List(parts) = value else { return Err(ActorError::NotAnActor("not a list".into())) };
    let [Value::Dict(weights), Value::Dict(biases)] = parts.as_slice() else {
        return Err(ActorError::NotAnActor(format!("a list of {} items, not two dicts", parts.len())));
    };
    let get = |dict: &'static str, map: &BTreeMap<String, Value>, key: &'static str| {
        let value = map.get(key).ok_or(ActorError::Missing { dict, key })?;
        array(value).map_err(|error| ActorError::Array { key, error })
    };
    let mut layers = Vec::new();
    let mut inputs = None;
    for (w_key, b_key) in LAYERS {
        let w = get("weights", weights, w_key)?;
        let b = get("biases", biases, b_key)?;
        let [rows, cols] = w.shape[..] else {
            return Err(ActorError::Shape { key: w_key, expected: "two dimensions".into(), found: w.shape });
        };
        if inputs.is_some_and(|n| n != rows) {
            return Err(ActorError::Shape {
                key: w_key,
                expected: format!("{} rows", inputs.unwrap_or(0)),
                found: w.shape,
            });
        }
        if b.shape != [cols] {
            return Err(ActorError::Shape { key: b_key, expected: format!("[{cols}]"), found: b.shape });
        }
        layers.push(super::numpy::dense_from_stored(&w, b.values));
        inputs = Some(cols);
    }
    Ok(MlpParams { layers })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::import::numpy::tests::pickled_array;
    use crate::import::pickle::read;

    /// A protocol-0 `[weights, biases]` pickle of a 3-2-2-2-1 network whose entries count up
    /// from `start` in the stored (inputs x outputs) order.
    fn actor_pickle(shapes: &[(&str, Vec<usize>)], biases: &[(&str, usize)]) -> Vec<u8> {
        let mut next = 0.0f32;
        let mut array_of = |shape: &[usize]| {
            let n: usize = shape.iter().product();
            let data: Vec<u8> = (0..n)
                .flat_map(|_| {
                    next += 1.0;
                    next.to_le_bytes()
                })
                .collect();
            pickled_array(shape, &data, "f4", "<")
        };
        let mut text = String::from("(l(d");
        for (key, shape) in shapes {
            text += &format!("S'{key}'\n{}s", array_of(shape));
        }
        text += "a(d";
        for (key, n) in biases {
            text += &format!("S'{key}'\n{}s", array_of(&[*n]));
        }
        text += "a.";
        text.into_bytes()
    }

    fn small() -> Vec<u8> {
        actor_pickle(
            &[("h1", vec![3, 2]), ("h2", vec![2, 2]), ("h3", vec![2, 2]), ("out", vec![2, 1])],
            &[("b1", 2), ("b2", 2), ("b3", 2), ("out", 1)],
        )
    }

    #[test]
    fn stored_inputs_by_outputs_become_outputs_by_inputs() {
        let params = actor_params(&read(&small()).unwrap()).unwrap();
        assert_eq!(params.sizes(), vec![3, 2, 2, 2, 1]);
        // h1 was written [[1, 2], [3, 4], [5, 6]] (3 inputs x 2 outputs): output 0 reads 1, 3, 5.
        assert_eq!(params.layers[0].weights, vec![1.0, 3.0, 5.0, 2.0, 4.0, 6.0]);
        // out was written after h3 (values 15, 16) and its bias after b3.
        assert_eq!(params.layers[3].weights, vec![15.0, 16.0]);
        assert_eq!(params.layers[0].bias, vec![17.0, 18.0]);
        assert_eq!(params.layers[3].bias, vec![23.0]);
    }

    #[test]
    fn missing_keys_and_broken_chains_are_named() {
        let no_h3 = actor_pickle(
            &[("h1", vec![3, 2]), ("h2", vec![2, 2]), ("out", vec![2, 1])],
            &[("b1", 2), ("b2", 2), ("b3", 2), ("out", 1)],
        );
        assert_eq!(
            actor_params(&read(&no_h3).unwrap()),
            Err(ActorError::Missing { dict: "weights", key: "h3" })
        );
        let broken = actor_pickle(
            &[("h1", vec![3, 2]), ("h2", vec![3, 2]), ("h3", vec![2, 2]), ("out", vec![2, 1])],
            &[("b1", 2), ("b2", 2), ("b3", 2), ("out", 1)],
        );
        assert!(matches!(actor_params(&read(&broken).unwrap()), Err(ActorError::Shape { key: "h2", .. })));
        assert!(matches!(actor_params(&Value::List(vec![])), Err(ActorError::NotAnActor(_))));
    }
}
