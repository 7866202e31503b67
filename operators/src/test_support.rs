//! Helpers for the unit tests of operator constructors.

use flowgrasp_engine::{BuildContext, OperatorSpec};

/// A build context whose params are the spec's defaults, overridden by `overrides`.
pub fn context_with_defaults(spec: &OperatorSpec, overrides: serde_json::Value) -> BuildContext {
    let mut params = serde_json::Map::new();
    for p in &spec.params {
        if let Some(value) = p.default.to_json() {
            params.insert(p.name.to_owned(), value);
        }
    }
    if let Some(extra) = overrides.as_object() {
        for (k, v) in extra {
            params.insert(k.clone(), v.clone());
        }
    }
    BuildContext::for_test(spec.name, serde_json::Value::Object(params))
}
