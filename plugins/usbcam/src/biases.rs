//! The `biases` parameter: `name=value` pairs, comma-separated, set on the camera's
//! default configuration by the driver's own field names (they differ per camera: see
//! docs/robots.md, "USB event cameras"). Applied through the configuration's serde form,
//! so one rule serves every model and a name the camera lacks is refused by name.

/// Parses `pr=10, diff_on=-5` (booleans as 0/1).
pub fn parse(text: &str) -> Result<Vec<(String, i64)>, String> {
    text.split(',')
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .map(|pair| {
            let (name, value) = pair
                .split_once('=')
                .ok_or_else(|| format!("'{pair}' is not name=value"))?;
            let value = value
                .trim()
                .parse::<i64>()
                .map_err(|_| format!("'{pair}': the value is not an integer"))?;
            Ok((name.trim().to_owned(), value))
        })
        .collect()
}

/// The configuration with `biases` set, or which bias does not fit the camera.
#[cfg(feature = "usb")]
pub fn apply(
    configuration: &neuromorphic_drivers::Configuration,
    biases: &[(String, i64)],
) -> Result<neuromorphic_drivers::Configuration, String> {
    use serde_json::Value;
    let model = configuration.type_name();
    let mut json = serde_json::to_value(configuration).map_err(|e| e.to_string())?;
    let fields = json["configuration"]["biases"]
        .as_object_mut()
        .ok_or_else(|| format!("the {model} configuration has no biases"))?;
    let names: Vec<String> = fields.keys().cloned().collect();
    for (name, value) in biases {
        let slot = fields.get_mut(name).ok_or_else(|| {
            format!(
                "unknown bias '{name}' for {model} (its biases: {})",
                names.join(", ")
            )
        })?;
        *slot = match slot {
            Value::Bool(_) => Value::Bool(*value != 0),
            _ => Value::from(*value),
        };
    }
    serde_json::from_value(json.clone()).map_err(|_| {
        let shown: Vec<String> = biases.iter().map(|(n, v)| format!("{n}={v}")).collect();
        format!("biases {} out of range for {model}", shown.join(", "))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairs_parse_and_bad_ones_say_why() {
        assert_eq!(
            parse(" pr=10, diff_on=-5 ,"),
            Ok(vec![("pr".into(), 10), ("diff_on".into(), -5)])
        );
        assert_eq!(parse(""), Ok(vec![]));
        assert_eq!(parse("pr"), Err("'pr' is not name=value".into()));
        assert_eq!(
            parse("pr=x"),
            Err("'pr=x': the value is not an integer".into())
        );
    }

    #[cfg(feature = "usb")]
    #[test]
    fn biases_set_by_name_on_each_cameras_configuration() {
        use neuromorphic_drivers::device::Device as _;
        use neuromorphic_drivers::{Configuration, inivation_davis346, prophesee_evk4};
        let evk4 = Configuration::PropheseeEvk4(
            prophesee_evk4::Device::PROPERTIES
                .default_configuration
                .clone(),
        );
        let set = apply(&evk4, &parse("diff_on=12, pr=-3").expect("pairs")).expect("fits");
        let Configuration::PropheseeEvk4(c) = set else {
            panic!("still an EVK4 configuration")
        };
        assert_eq!((c.biases.diff_on, c.biases.pr), (12, -3));
        let default = prophesee_evk4::Device::PROPERTIES
            .default_configuration
            .clone();
        assert_eq!(c.biases.fo, default.biases.fo);
        assert_eq!(c.x_mask, default.x_mask);
        let davis = Configuration::InivationDavis346(
            inivation_davis346::Device::PROPERTIES
                .default_configuration
                .clone(),
        );
        assert_eq!(
            apply(&davis, &parse("diff_on=12").expect("pairs")).err(),
            Some("unknown bias 'diff_on' for iniVation DAVIS 346 (its biases: localbufbn, padfollbn, diffbn, onbn, offbn, pixinvbn, prbp, prsfbp, refrbp, readoutbufbp, apsrosfbn, adccompbp, colsellowbn, dacbufbp, lcoltimeoutbn, aepdbn, aepuxbp, aepuybp, ifrefrbn, ifthrbn, biasbuffer)".into())
        );
        assert_eq!(
            apply(&davis, &parse("onbn=-1").expect("pairs")).err(),
            Some("biases onbn=-1 out of range for iniVation DAVIS 346".into())
        );
    }
}
