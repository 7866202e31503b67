//! Supervisory commands: `[prefix]VERB [arguments]`, one line ending in CR. Verbs are
//! case-insensitive on the wire and printed in upper case.

use crate::motors::Motors;
use std::fmt;

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Verb {
    /// Initialise: find the motors' limits, then open the fingers and the spread.
    Hi,
    /// Close until the motors stop (a finger stops on what it touches).
    Close,
    /// Open to the open target.
    Open,
    /// Move to an encoder position, or to the default position `DP` without one.
    Move(Option<i32>),
    /// Step closed (`IC`) or open (`IO`) by so many counts, or by the default step `DS`.
    StepClose(Option<i32>),
    StepOpen(Option<i32>),
    /// Terminate: stop the motors and release their torque.
    Terminate,
    /// `FSET prop value [prop value]...`: set motor properties.
    Set(Vec<(String, i32)>),
    /// `FGET prop [prop]...`: read motor properties (`P` is the position).
    Get(Vec<String>),
    /// Reset the hand's firmware (global: takes no prefix).
    Reset,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Command {
    pub motors: Motors,
    pub verb: Verb,
}

impl Command {
    pub fn new(motors: Motors, verb: Verb) -> Command {
        Command { motors, verb }
    }

    /// Parses one command line (without its CR), or says what is wrong with it.
    pub fn parse(line: &str) -> Result<Command, String> {
        let line = line.trim();
        let (motors, rest) = Motors::split_prefix(line);
        let prefixed = rest.len() < line.len();
        let mut words = rest.split_whitespace();
        let Some(verb) = words.next() else {
            return Err(format!("no command after the motor prefix in '{line}'"));
        };
        let verb = verb.to_ascii_uppercase();
        let args: Vec<&str> = words.collect();
        let number = |s: &str| -> Result<i32, String> {
            s.parse::<i32>()
                .map_err(|_| format!("'{s}' is not an integer (in '{line}')"))
        };
        let optional = |args: &[&str]| -> Result<Option<i32>, String> {
            match args {
                [] => Ok(None),
                [v] => number(v).map(Some),
                _ => Err(format!("{verb} takes at most one number (in '{line}')")),
            }
        };
        let none = |args: &[&str]| -> Result<(), String> {
            if args.is_empty() {
                Ok(())
            } else {
                Err(format!("{verb} takes no arguments (in '{line}')"))
            }
        };
        let verb = match verb.as_str() {
            "HI" => none(&args).map(|_| Verb::Hi)?,
            "C" => none(&args).map(|_| Verb::Close)?,
            "O" => none(&args).map(|_| Verb::Open)?,
            "T" => none(&args).map(|_| Verb::Terminate)?,
            "M" => Verb::Move(optional(&args)?),
            "IC" => Verb::StepClose(optional(&args)?),
            "IO" => Verb::StepOpen(optional(&args)?),
            "FGET" => {
                if args.is_empty() {
                    return Err(format!("FGET needs a property name (in '{line}')"));
                }
                Verb::Get(args.iter().map(|a| a.to_ascii_uppercase()).collect())
            }
            "FSET" => {
                if args.is_empty() || args.len() % 2 != 0 {
                    return Err(format!("FSET needs property-value pairs (in '{line}')"));
                }
                let pairs = args
                    .chunks(2)
                    .map(|p| Ok((p[0].to_ascii_uppercase(), number(p[1])?)))
                    .collect::<Result<Vec<_>, String>>()?;
                Verb::Set(pairs)
            }
            "RESET" => {
                if prefixed {
                    return Err(format!("RESET takes no motor prefix (in '{line}')"));
                }
                none(&args).map(|_| Verb::Reset)?
            }
            other => return Err(format!("unknown command '{other}'")),
        };
        Ok(Command { motors, verb })
    }

    /// The bytes to send: the line and its CR.
    pub fn encode(&self) -> Vec<u8> {
        format!("{self}\r").into_bytes()
    }
}

/// The command line as sent (without the CR).
impl fmt::Display for Command {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.motors)?;
        let with = |f: &mut fmt::Formatter<'_>, verb: &str, n: &Option<i32>| match n {
            Some(n) => write!(f, "{verb} {n}"),
            None => f.write_str(verb),
        };
        match &self.verb {
            Verb::Hi => f.write_str("HI"),
            Verb::Close => f.write_str("C"),
            Verb::Open => f.write_str("O"),
            Verb::Terminate => f.write_str("T"),
            Verb::Move(n) => with(f, "M", n),
            Verb::StepClose(n) => with(f, "IC", n),
            Verb::StepOpen(n) => with(f, "IO", n),
            Verb::Get(props) => write!(f, "FGET {}", props.join(" ")),
            Verb::Set(pairs) => {
                f.write_str("FSET")?;
                for (p, v) in pairs {
                    write!(f, " {p} {v}")?;
                }
                Ok(())
            }
            Verb::Reset => f.write_str("RESET"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn round_trip(line: &str) -> String {
        Command::parse(line).expect(line).to_string()
    }

    #[test]
    fn commands_parse_and_print_as_sent() {
        assert_eq!(round_trip("GM 9000"), "GM 9000");
        assert_eq!(round_trip("gm  9000 "), "GM 9000");
        assert_eq!(round_trip("SC"), "SC");
        assert_eq!(round_trip("HI"), "HI");
        assert_eq!(round_trip("1FGET P"), "1FGET P");
        assert_eq!(round_trip("FGET p dp"), "FGET P DP");
        assert_eq!(round_trip("GFSET DP 4000 DS 500"), "GFSET DP 4000 DS 500");
        assert_eq!(round_trip("2IC"), "2IC");
        assert_eq!(round_trip("SIO 300"), "SIO 300");
        assert_eq!(round_trip("RESET"), "RESET");
        assert_eq!(
            Command::parse("GM 9000").expect("valid"),
            Command::new(Motors::FINGERS, Verb::Move(Some(9000)))
        );
        assert_eq!(
            Command::new(Motors::FINGERS, Verb::Close).encode(),
            b"GC\r".to_vec()
        );
    }

    #[test]
    fn bad_lines_say_what_is_wrong() {
        let err = |line: &str| Command::parse(line).expect_err(line);
        assert_eq!(err("GX"), "unknown command 'X'");
        assert_eq!(err("GM nine"), "'nine' is not an integer (in 'GM nine')");
        assert_eq!(err("GM 1 2"), "M takes at most one number (in 'GM 1 2')");
        assert_eq!(err("GC 5"), "C takes no arguments (in 'GC 5')");
        assert_eq!(err("FGET"), "FGET needs a property name (in 'FGET')");
        assert_eq!(
            err("FSET DP"),
            "FSET needs property-value pairs (in 'FSET DP')"
        );
        assert_eq!(err("GRESET"), "RESET takes no motor prefix (in 'GRESET')");
        assert_eq!(err("12"), "no command after the motor prefix in '12'");
    }
}
