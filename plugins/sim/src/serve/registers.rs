//! The controller's general purpose registers and the other client-writable inputs, which
//! RTDE input recipes write and output recipes read back.

use flowgrasp_ur_protocol::rtde::Value;

const COUNT: usize = 48;

#[derive(Clone, Debug, PartialEq)]
pub struct Registers {
    pub input_int: [i32; COUNT],
    pub input_double: [f64; COUNT],
    pub output_int: [i32; COUNT],
    pub output_double: [f64; COUNT],
    /// Bit registers 0..127 (0..63 through the 32-bit words, 64..127 one by one).
    pub input_bits: u128,
    pub output_bits: u128,
    pub speed_slider_fraction: f64,
    pub speed_slider_mask: u32,
}

impl Default for Registers {
    fn default() -> Self {
        Registers {
            input_int: [0; COUNT],
            input_double: [0.0; COUNT],
            output_int: [0; COUNT],
            output_double: [0.0; COUNT],
            input_bits: 0,
            output_bits: 0,
            speed_slider_fraction: 1.0,
            speed_slider_mask: 0,
        }
    }
}

/// `prefix` + index below `end`.
fn index(name: &str, prefix: &str, end: usize) -> Option<usize> {
    name.strip_prefix(prefix)?
        .parse::<usize>()
        .ok()
        .filter(|i| *i < end)
}

fn word(bits: u128, shift: u32) -> Value {
    Value::Uint32((bits >> shift) as u32)
}

fn set_word(bits: &mut u128, shift: u32, v: u32) {
    *bits = (*bits & !((u32::MAX as u128) << shift)) | ((v as u128) << shift);
}

impl Registers {
    /// Writes an input variable; `false` if `name`/`value` is not a writable register
    /// (the other standard inputs, e.g. digital outputs, are accepted and not modelled).
    pub fn write(&mut self, name: &str, value: &Value) -> bool {
        match (name, value) {
            ("speed_slider_fraction", Value::Double(v)) => {
                if self.speed_slider_mask & 1 == 1 {
                    self.speed_slider_fraction = v.clamp(0.0, 1.0);
                }
            }
            ("speed_slider_mask", Value::Uint32(v)) => self.speed_slider_mask = *v,
            ("input_bit_registers0_to_31", Value::Uint32(v)) => {
                set_word(&mut self.input_bits, 0, *v)
            }
            ("input_bit_registers32_to_63", Value::Uint32(v)) => {
                set_word(&mut self.input_bits, 32, *v)
            }
            (_, Value::Int32(v)) if index(name, "input_int_register_", COUNT).is_some() => {
                self.input_int[index(name, "input_int_register_", COUNT).unwrap_or(0)] = *v;
            }
            (_, Value::Double(v)) if index(name, "input_double_register_", COUNT).is_some() => {
                self.input_double[index(name, "input_double_register_", COUNT).unwrap_or(0)] = *v;
            }
            (_, Value::Bool(b))
                if index(name, "input_bit_register_", 128).is_some_and(|i| i >= 64) =>
            {
                let i = index(name, "input_bit_register_", 128).unwrap_or(64);
                self.input_bits = (self.input_bits & !(1 << i)) | ((*b as u128) << i);
            }
            _ => return false,
        }
        true
    }

    /// A register read back as an output variable.
    pub fn read(&self, name: &str) -> Option<Value> {
        for (side, ints, doubles, bits) in [
            (
                "input",
                &self.input_int,
                &self.input_double,
                self.input_bits,
            ),
            (
                "output",
                &self.output_int,
                &self.output_double,
                self.output_bits,
            ),
        ] {
            let Some(rest) = name.strip_prefix(side) else {
                continue;
            };
            if let Some(i) = index(rest, "_int_register_", COUNT) {
                return Some(Value::Int32(ints[i]));
            }
            if let Some(i) = index(rest, "_double_register_", COUNT) {
                return Some(Value::Double(doubles[i]));
            }
            if let Some(i) = index(rest, "_bit_register_", 128).filter(|i| *i >= 64) {
                return Some(Value::Bool(bits >> i & 1 == 1));
            }
            match rest {
                "_bit_registers0_to_31" => return Some(word(bits, 0)),
                "_bit_registers32_to_63" => return Some(word(bits, 32)),
                _ => {}
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inputs_written_are_read_back() {
        let mut r = Registers::default();
        assert!(r.write("input_int_register_0", &Value::Int32(10)));
        assert!(r.write("input_double_register_47", &Value::Double(0.25)));
        assert!(r.write("input_bit_register_64", &Value::Bool(true)));
        assert!(r.write("input_bit_registers0_to_31", &Value::Uint32(5)));
        assert!(!r.write("input_int_register_48", &Value::Int32(1)));
        assert!(!r.write("input_int_register_0", &Value::Double(1.0)));
        assert_eq!(r.read("input_int_register_0"), Some(Value::Int32(10)));
        assert_eq!(
            r.read("input_double_register_47"),
            Some(Value::Double(0.25))
        );
        assert_eq!(r.read("input_bit_register_64"), Some(Value::Bool(true)));
        assert_eq!(r.read("input_bit_registers0_to_31"), Some(Value::Uint32(5)));
        // Bit 64 is past the 32..63 word.
        assert_eq!(
            r.read("input_bit_registers32_to_63"),
            Some(Value::Uint32(0))
        );
        assert!(r.write("input_bit_registers32_to_63", &Value::Uint32(1 << 31)));
        assert_eq!(
            r.read("input_bit_registers32_to_63"),
            Some(Value::Uint32(1 << 31))
        );
        assert_eq!(r.read("input_bit_register_64"), Some(Value::Bool(true)));
        r.output_int[1] = 2;
        assert_eq!(r.read("output_int_register_1"), Some(Value::Int32(2)));
        assert_eq!(r.read("output_double_register_0"), Some(Value::Double(0.0)));
        // The speed slider moves only when its mask is set.
        assert!(r.write("speed_slider_fraction", &Value::Double(0.5)));
        assert_eq!(r.speed_slider_fraction, 1.0);
        r.write("speed_slider_mask", &Value::Uint32(1));
        r.write("speed_slider_fraction", &Value::Double(0.5));
        assert_eq!(r.speed_slider_fraction, 0.5);
    }
}
