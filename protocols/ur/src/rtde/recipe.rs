//! Recipes: the ordered variables of a data package, fixed by a setup request.

use super::wire::{Value, WireError, WireType};
use std::fmt;

#[derive(Clone, Debug, PartialEq)]
pub struct Recipe {
    /// 1..=255 in protocol version 2; version 1 has no ids (0 here).
    pub id: u8,
    pub names: Vec<String>,
    pub types: Vec<WireType>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum RecipeError {
    /// The body's length is not the recipe's.
    Size {
        recipe: u8,
        expected: usize,
        got: usize,
    },
    /// A value does not have the type of its variable.
    Type {
        name: String,
        expected: WireType,
        got: WireType,
    },
    /// Values for a different number of variables.
    Count { expected: usize, got: usize },
}

impl fmt::Display for RecipeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RecipeError::Size {
                recipe,
                expected,
                got,
            } => write!(
                f,
                "data package for recipe {recipe}: expected {expected} bytes of values, got {got}"
            ),
            RecipeError::Type {
                name,
                expected,
                got,
            } => write!(
                f,
                "{name}: expected {}, got {}",
                expected.name(),
                got.name()
            ),
            RecipeError::Count { expected, got } => {
                write!(f, "expected {expected} values, got {got}")
            }
        }
    }
}

impl std::error::Error for RecipeError {}

impl Recipe {
    /// Bytes of one data package's values.
    pub fn body_size(&self) -> usize {
        self.types.iter().map(|t| t.size()).sum()
    }

    /// The values in recipe order as a data package body (without the recipe id).
    pub fn encode(&self, values: &[Value]) -> Result<Vec<u8>, RecipeError> {
        if values.len() != self.types.len() {
            return Err(RecipeError::Count {
                expected: self.types.len(),
                got: values.len(),
            });
        }
        let mut out = Vec::with_capacity(self.body_size());
        for ((value, t), name) in values.iter().zip(&self.types).zip(&self.names) {
            if value.wire_type() != *t {
                return Err(RecipeError::Type {
                    name: name.clone(),
                    expected: *t,
                    got: value.wire_type(),
                });
            }
            value.encode(&mut out);
        }
        Ok(out)
    }

    /// A data package body (without the recipe id) as values in recipe order.
    pub fn decode(&self, body: &[u8]) -> Result<Vec<Value>, RecipeError> {
        let size_error = || RecipeError::Size {
            recipe: self.id,
            expected: self.body_size(),
            got: body.len(),
        };
        if body.len() != self.body_size() {
            return Err(size_error());
        }
        let mut at = 0;
        let mut values = Vec::with_capacity(self.types.len());
        for t in &self.types {
            let v = Value::decode(*t, &body[at..]).map_err(|_: WireError| size_error())?;
            at += t.size();
            values.push(v);
        }
        Ok(values)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn recipe() -> Recipe {
        Recipe {
            id: 5,
            names: vec![
                "input_int_register_0".into(),
                "input_double_register_0".into(),
            ],
            types: vec![WireType::Int32, WireType::Double],
        }
    }

    #[test]
    fn encodes_and_decodes_values_in_recipe_order() {
        let r = recipe();
        let body = r
            .encode(&[Value::Int32(10), Value::Double(-0.5)])
            .expect("matching values");
        assert_eq!(body, [0, 0, 0, 10, 0xbf, 0xe0, 0, 0, 0, 0, 0, 0]);
        assert_eq!(
            r.decode(&body),
            Ok(vec![Value::Int32(10), Value::Double(-0.5)])
        );
    }

    #[test]
    fn wrong_sizes_types_and_counts_are_errors() {
        let r = recipe();
        assert_eq!(
            r.decode(&[0; 11]).unwrap_err().to_string(),
            "data package for recipe 5: expected 12 bytes of values, got 11"
        );
        assert_eq!(
            r.encode(&[Value::Double(1.0), Value::Double(1.0)])
                .unwrap_err()
                .to_string(),
            "input_int_register_0: expected INT32, got DOUBLE"
        );
        assert_eq!(
            r.encode(&[Value::Int32(1)]),
            Err(RecipeError::Count {
                expected: 2,
                got: 1
            })
        );
    }
}
