//! `flowgrasp operators` and `flowgrasp describe`.

use super::Failure;
use flowgrasp_engine::Registry;
use flowgrasp_engine::spec::{Delivery, Exchange, OperatorSpec, ParamDefault};

fn role(spec: &OperatorSpec) -> &'static str {
    if spec.is_source() {
        "source"
    } else if spec.is_device() {
        "device"
    } else if spec.is_sink() {
        "sink"
    } else {
        "operator"
    }
}

pub fn list(registry: &Registry) -> Result<(), Failure> {
    let width = registry.iter().map(|s| s.name.len()).max().unwrap_or(0);
    for spec in registry.iter() {
        println!("{:width$}  {:8}  {}", spec.name, role(spec), spec.doc);
    }
    Ok(())
}

pub fn describe(name: &str, registry: &Registry) -> Result<(), Failure> {
    let Some(spec) = registry.get(name) else {
        let hint = registry
            .nearest(name)
            .map(|n| format!(" (did you mean '{n}'?)"))
            .unwrap_or_default();
        return Err(Failure::usage(format!(
            "error: unknown operator '{name}'{hint}"
        )));
    };
    print!("{}", description(spec));
    Ok(())
}

/// The text of `flowgrasp describe`.
pub fn description(spec: &OperatorSpec) -> String {
    let mut text = format!("{} ({}): {}\n", spec.name, role(spec), spec.doc);
    for (title, ports) in [("inputs", &spec.inputs), ("outputs", &spec.outputs)] {
        if ports.is_empty() {
            continue;
        }
        text.push_str(&format!("\n{title}:\n"));
        for port in ports.iter() {
            let optional = if port.optional { " (optional)" } else { "" };
            text.push_str(&format!(
                "  {:14} {:12} {}{optional}\n",
                port.name,
                port.kind.name(),
                port.doc
            ));
        }
    }
    if !spec.params.is_empty() {
        text.push_str("\nparameters:\n");
        for p in &spec.params {
            let default = match &p.default {
                ParamDefault::Required => "required".to_owned(),
                ParamDefault::Unset => "unset".to_owned(),
                other => format!(
                    "default {}",
                    other.to_json().map(|v| v.to_string()).unwrap_or_default()
                ),
            };
            let range = match (p.min, p.max) {
                (None, None) => String::new(),
                (min, max) => format!(
                    ", range [{}, {}]",
                    min.map_or("..".into(), |v| v.to_string()),
                    max.map_or("..".into(), |v| v.to_string())
                ),
            };
            text.push_str(&format!(
                "  {:14} {:12} {}{range}: {}\n",
                p.name,
                p.ty.name(),
                default,
                p.doc
            ));
        }
    }
    let exchange = match spec.exchange {
        Exchange::Pipeline => "pipeline (each worker processes its own batches)",
        Exchange::Single => "single (all data on worker 0)",
        Exchange::Broadcast => "broadcast (every worker sees every batch)",
    };
    let delivery = match spec.delivery {
        Delivery::Arrival => "as batches arrive",
        Delivery::Ordered => "in timestamp order",
    };
    if !spec.is_source() {
        text.push_str(&format!(
            "\nexchange: {exchange}; input delivered {delivery}\n"
        ));
    }
    text
}
