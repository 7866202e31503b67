//! What a call asks the controller to do, with URScript's argument order and defaults
//! (URScript manual: movej a=1.4 v=1.05, movel a=1.2 v=0.25, servoj t=0.002
//! lookahead_time=0.1 gain=300; `t` and `r` 0 when not given).

use super::parser::{Call, Expr, ScriptError, Statement};

/// A movej/movel target: joint positions, or a pose `p[x, y, z, rx, ry, rz]`.
#[derive(Clone, Debug, PartialEq)]
pub enum Target {
    Joints([f64; 6]),
    Pose([f64; 6]),
}

#[derive(Clone, Debug, PartialEq)]
pub enum Motion {
    MoveJ {
        target: Target,
        a: f64,
        v: f64,
        t: f64,
        r: f64,
    },
    MoveL {
        target: Target,
        a: f64,
        v: f64,
        t: f64,
        r: f64,
    },
    SpeedL {
        xd: [f64; 6],
        a: f64,
        t: f64,
    },
    SpeedJ {
        qd: [f64; 6],
        a: f64,
        t: f64,
    },
    ServoJ {
        q: [f64; 6],
        a: f64,
        v: f64,
        t: f64,
        lookahead_time: f64,
        gain: f64,
    },
    StopL {
        a: f64,
    },
    StopJ {
        a: f64,
    },
    Sleep {
        t: f64,
    },
    Sync,
    TextMsg(String),
}

/// Binds a call's arguments to the parameter list `params` (name, default; `None` =
/// required), positional first, then by name.
fn bind(
    call: &Call,
    params: &[(&str, Option<Expr>)],
    at: &Statement,
) -> Result<Vec<Expr>, ScriptError> {
    let err = |message: String| ScriptError {
        line: at.line,
        column: 1,
        message,
    };
    let mut slots: Vec<Option<Expr>> = vec![None; params.len()];
    let mut positional = true;
    for (i, (name, value)) in call.args.iter().enumerate() {
        let index = match name {
            None if !positional => {
                return Err(err(format!(
                    "{}: positional argument after a named one",
                    call.name
                )));
            }
            None => i,
            Some(n) => {
                positional = false;
                params
                    .iter()
                    .position(|(p, _)| p == n)
                    .ok_or_else(|| err(format!("{}: no parameter '{n}'", call.name)))?
            }
        };
        let slot = slots.get_mut(index).ok_or_else(|| {
            err(format!(
                "{}: takes at most {} arguments",
                call.name,
                params.len()
            ))
        })?;
        if slot.is_some() {
            return Err(err(format!(
                "{}: '{}' given twice",
                call.name, params[index].0
            )));
        }
        *slot = Some(value.clone());
    }
    slots
        .into_iter()
        .zip(params)
        .map(|(slot, (name, default))| {
            slot.or_else(|| default.clone())
                .ok_or_else(|| err(format!("{}: missing argument '{name}'", call.name)))
        })
        .collect()
}

fn number(e: &Expr, what: &str, at: &Statement) -> Result<f64, ScriptError> {
    match e {
        Expr::Number(v) if v.is_finite() => Ok(*v),
        _ => Err(ScriptError {
            line: at.line,
            column: 1,
            message: format!("{what} must be a finite number"),
        }),
    }
}

fn six(items: &[Expr], what: &str, at: &Statement) -> Result<[f64; 6], ScriptError> {
    if items.len() != 6 {
        return Err(ScriptError {
            line: at.line,
            column: 1,
            message: format!("{what} needs 6 numbers, got {}", items.len()),
        });
    }
    let mut out = [0.0; 6];
    for (o, e) in out.iter_mut().zip(items) {
        *o = number(e, what, at)?;
    }
    Ok(out)
}

fn vector(e: &Expr, what: &str, at: &Statement) -> Result<[f64; 6], ScriptError> {
    match e {
        Expr::List(items) | Expr::Pose(items) => six(items, what, at),
        _ => Err(ScriptError {
            line: at.line,
            column: 1,
            message: format!("{what} must be a list of 6 numbers"),
        }),
    }
}

fn target(e: &Expr, what: &str, at: &Statement) -> Result<Target, ScriptError> {
    match e {
        Expr::Pose(items) => Ok(Target::Pose(six(items, what, at)?)),
        Expr::List(items) => Ok(Target::Joints(six(items, what, at)?)),
        _ => Err(ScriptError {
            line: at.line,
            column: 1,
            message: format!("{what} must be joint positions [...] or a pose p[...]"),
        }),
    }
}

/// The motion a statement asks for; unknown functions and bad arguments are errors.
pub fn command(statement: &Statement) -> Result<Motion, ScriptError> {
    let call = &statement.call;
    let n = |v: f64| Some(Expr::Number(v));
    let at = statement;
    let name = call.name.as_str();
    Ok(match name {
        "movej" | "movel" => {
            let (a, v) = if name == "movej" {
                (1.4, 1.05)
            } else {
                (1.2, 0.25)
            };
            let p = bind(
                call,
                &[
                    ("q", None),
                    ("a", n(a)),
                    ("v", n(v)),
                    ("t", n(0.0)),
                    ("r", n(0.0)),
                ],
                at,
            )?;
            let what = if name == "movej" {
                "movej q"
            } else {
                "movel pose"
            };
            let target = target(&p[0], what, at)?;
            let (a, v, t, r) = (
                number(&p[1], "a", at)?,
                number(&p[2], "v", at)?,
                number(&p[3], "t", at)?,
                number(&p[4], "r", at)?,
            );
            if name == "movej" {
                Motion::MoveJ { target, a, v, t, r }
            } else {
                Motion::MoveL { target, a, v, t, r }
            }
        }
        "speedl" | "speedj" => {
            let p = bind(
                call,
                &[("xd", None), ("a", None), ("t", n(0.0)), ("aRot", n(0.0))],
                at,
            )?;
            let xd = vector(&p[0], &format!("{name} speed"), at)?;
            let (a, t) = (number(&p[1], "a", at)?, number(&p[2], "t", at)?);
            if name == "speedl" {
                Motion::SpeedL { xd, a, t }
            } else {
                Motion::SpeedJ { qd: xd, a, t }
            }
        }
        "servoj" => {
            let p = bind(
                call,
                &[
                    ("q", None),
                    ("a", n(0.0)),
                    ("v", n(0.0)),
                    ("t", n(0.002)),
                    ("lookahead_time", n(0.1)),
                    ("gain", n(300.0)),
                ],
                at,
            )?;
            Motion::ServoJ {
                q: vector(&p[0], "servoj q", at)?,
                a: number(&p[1], "a", at)?,
                v: number(&p[2], "v", at)?,
                t: number(&p[3], "t", at)?,
                lookahead_time: number(&p[4], "lookahead_time", at)?,
                gain: number(&p[5], "gain", at)?,
            }
        }
        "stopl" | "stopj" => {
            let p = bind(call, &[("a", None), ("aRot", n(0.0))], at)?;
            let a = number(&p[0], "a", at)?;
            if name == "stopl" {
                Motion::StopL { a }
            } else {
                Motion::StopJ { a }
            }
        }
        "sleep" => Motion::Sleep {
            t: number(&bind(call, &[("t", None)], at)?[0], "t", at)?,
        },
        "sync" => {
            bind(call, &[], at)?;
            Motion::Sync
        }
        "textmsg" => {
            let p = bind(
                call,
                &[("s1", None), ("s2", Some(Expr::Str(String::new())))],
                at,
            )?;
            let text = |e: &Expr| match e {
                Expr::Str(s) => s.clone(),
                Expr::Number(v) => v.to_string(),
                other => format!("{other:?}"),
            };
            Motion::TextMsg(format!("{}{}", text(&p[0]), text(&p[1])))
        }
        other => {
            return Err(ScriptError {
                line: statement.line,
                column: 1,
                message: format!(
                    "unknown function '{other}' (served: movej, movel, speedl, speedj, servoj, stopl, stopj, sleep, sync, textmsg)"
                ),
            });
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::urscript::parse;

    fn first(src: &str) -> Result<Motion, ScriptError> {
        command(&parse(src).expect("parses").statements[0])
    }

    #[test]
    fn arguments_bind_by_position_and_name_with_defaults() {
        assert_eq!(
            first("movel(p[0.5,0,0.3,0,3.14,0], v=0.1)\n"),
            Ok(Motion::MoveL {
                target: Target::Pose([0.5, 0.0, 0.3, 0.0, 3.14, 0.0]),
                a: 1.2,
                v: 0.1,
                t: 0.0,
                r: 0.0
            })
        );
        assert_eq!(
            first("movej([0,0,0,0,0,0])\n"),
            Ok(Motion::MoveJ {
                target: Target::Joints([0.0; 6]),
                a: 1.4,
                v: 1.05,
                t: 0.0,
                r: 0.0
            })
        );
        assert_eq!(
            first("speedl([0,0.1,0,0,0,0], 1.0, t=2)\n"),
            Ok(Motion::SpeedL {
                xd: [0.0, 0.1, 0.0, 0.0, 0.0, 0.0],
                a: 1.0,
                t: 2.0
            })
        );
        assert_eq!(first("stopj(a=3)\n"), Ok(Motion::StopJ { a: 3.0 }));
        let Ok(Motion::ServoJ { t, gain, .. }) = first("servoj([0,0,0,0,0,0])\n") else {
            panic!("servoj");
        };
        assert_eq!((t, gain), (0.002, 300.0));
    }

    #[test]
    fn bad_calls_say_what_is_wrong() {
        let msg = |src: &str| first(src).unwrap_err().to_string();
        assert_eq!(
            msg("speedl([0,0,0], 1)\n"),
            "line 1:1: speedl speed needs 6 numbers, got 3"
        );
        assert_eq!(msg("stopl()\n"), "line 1:1: stopl: missing argument 'a'");
        assert_eq!(
            msg("movel(p[0,0,0,0,0,0], w=1)\n"),
            "line 1:1: movel: no parameter 'w'"
        );
        assert_eq!(
            msg("movej(p[0,0,0,0,0,0], a=1, 2)\n"),
            "line 1:1: movej: positional argument after a named one"
        );
        assert!(
            msg("set_digital_out(1, True)\n")
                .starts_with("line 1:1: unknown function 'set_digital_out'")
        );
    }

    #[test]
    fn recognises_the_ur_rtde_control_script() {
        let script = "# HEADER_BEGIN\ndef rtde_control():\n    global x = 0\nend\n";
        assert!(crate::urscript::is_rtde_control_script(script));
        assert!(!crate::urscript::is_rtde_control_script(
            "def other():\nend\n"
        ));
    }
}
