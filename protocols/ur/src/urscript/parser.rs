//! Lines and programs of calls, parsed into statements; errors say line and column.

use std::fmt;

#[derive(Clone, Debug, PartialEq)]
pub enum Expr {
    Number(f64),
    Bool(bool),
    Str(String),
    List(Vec<Expr>),
    Pose(Vec<Expr>),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Call {
    pub name: String,
    /// Arguments in order, with their name when given as `name=value`.
    pub args: Vec<(Option<String>, Expr)>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Statement {
    /// 1-based line in the received text.
    pub line: usize,
    pub call: Call,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Program {
    /// The `def` name, `None` for plain lines.
    pub name: Option<String>,
    pub statements: Vec<Statement>,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ScriptError {
    pub line: usize,
    pub column: usize,
    pub message: String,
}

impl fmt::Display for ScriptError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}:{}: {}", self.line, self.column, self.message)
    }
}

impl std::error::Error for ScriptError {}

/// Parses a received snippet: plain lines, or one `def name():` ... `end` program.
pub fn parse(source: &str) -> Result<Program, ScriptError> {
    let mut name = None;
    let mut statements = Vec::new();
    let mut state = Outside::Plain;
    for (i, raw) in source.lines().enumerate() {
        let line = i + 1;
        let text = strip_comment(raw);
        let trimmed = text.trim();
        let column = text.len() - text.trim_start().len() + 1;
        if trimmed.is_empty() {
            continue;
        }
        let err = |message: String| ScriptError {
            line,
            column,
            message,
        };
        match state {
            Outside::Ended => return Err(err(format!("'{trimmed}' after the program's end"))),
            _ if trimmed.starts_with("def ") => {
                if state == Outside::InDef || !statements.is_empty() {
                    return Err(err("only one program per snippet".into()));
                }
                let header = trimmed["def ".len()..].trim();
                let Some(n) = header.strip_suffix("():").map(str::trim) else {
                    return Err(err(format!("expected 'def NAME():', got '{trimmed}'")));
                };
                if !is_identifier(n) {
                    return Err(err(format!("'{n}' is not a program name")));
                }
                name = Some(n.to_owned());
                state = Outside::InDef;
            }
            Outside::InDef if trimmed == "end" => state = Outside::Ended,
            _ => {
                let call = Parser::new(trimmed, line, column).call()?;
                statements.push(Statement { line, call });
            }
        }
    }
    if state == Outside::InDef {
        let line = source.lines().count().max(1);
        return Err(ScriptError {
            line,
            column: 1,
            message: "program without 'end'".into(),
        });
    }
    Ok(Program { name, statements })
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Outside {
    Plain,
    InDef,
    Ended,
}

fn strip_comment(line: &str) -> &str {
    // A '#' inside a string is not a comment.
    let mut in_string = false;
    for (i, c) in line.char_indices() {
        match c {
            '"' => in_string = !in_string,
            '#' if !in_string => return &line[..i],
            _ => {}
        }
    }
    line
}

fn is_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

struct Parser<'a> {
    text: &'a [u8],
    at: usize,
    line: usize,
    column0: usize,
}

impl<'a> Parser<'a> {
    fn new(text: &'a str, line: usize, column0: usize) -> Self {
        Parser {
            text: text.as_bytes(),
            at: 0,
            line,
            column0,
        }
    }

    fn error(&self, message: impl Into<String>) -> ScriptError {
        ScriptError {
            line: self.line,
            column: self.column0 + self.at,
            message: message.into(),
        }
    }

    fn skip_spaces(&mut self) {
        while self
            .text
            .get(self.at)
            .is_some_and(|c| c.is_ascii_whitespace())
        {
            self.at += 1;
        }
    }

    fn peek(&mut self) -> Option<u8> {
        self.skip_spaces();
        self.text.get(self.at).copied()
    }

    fn expect(&mut self, c: u8) -> Result<(), ScriptError> {
        if self.peek() == Some(c) {
            self.at += 1;
            Ok(())
        } else {
            Err(self.error(format!("expected '{}'", c as char)))
        }
    }

    fn identifier(&mut self) -> Option<String> {
        self.skip_spaces();
        let start = self.at;
        while self
            .text
            .get(self.at)
            .is_some_and(|c| c.is_ascii_alphanumeric() || *c == b'_')
        {
            self.at += 1;
        }
        let id = std::str::from_utf8(&self.text[start..self.at]).ok()?;
        if is_identifier(id) {
            Some(id.to_owned())
        } else {
            self.at = start;
            None
        }
    }

    fn call(mut self) -> Result<Call, ScriptError> {
        let name = self
            .identifier()
            .ok_or_else(|| self.error("expected a function call"))?;
        self.expect(b'(')?;
        let mut args = Vec::new();
        if self.peek() == Some(b')') {
            self.at += 1;
        } else {
            loop {
                let save = self.at;
                let named = match self.identifier() {
                    Some(id) if self.peek() == Some(b'=') => {
                        self.at += 1;
                        Some(id)
                    }
                    _ => {
                        self.at = save;
                        None
                    }
                };
                let value = self.expr()?;
                args.push((named, value));
                match self.peek() {
                    Some(b',') => self.at += 1,
                    Some(b')') => {
                        self.at += 1;
                        break;
                    }
                    _ => return Err(self.error("expected ',' or ')'")),
                }
            }
        }
        if self.peek().is_some() {
            return Err(self.error("unexpected text after the call"));
        }
        Ok(Call { name, args })
    }

    /// expr := term (('+' | '-') term)*
    fn expr(&mut self) -> Result<Expr, ScriptError> {
        let mut value = self.term()?;
        while let Some(op @ (b'+' | b'-')) = self.peek() {
            self.at += 1;
            let rhs = self.term()?;
            value = self.arith(value, op, rhs)?;
        }
        Ok(value)
    }

    /// term := unary (('*' | '/') unary)*
    fn term(&mut self) -> Result<Expr, ScriptError> {
        let mut value = self.unary()?;
        while let Some(op @ (b'*' | b'/')) = self.peek() {
            self.at += 1;
            let rhs = self.unary()?;
            value = self.arith(value, op, rhs)?;
        }
        Ok(value)
    }

    fn arith(&self, a: Expr, op: u8, b: Expr) -> Result<Expr, ScriptError> {
        let (Expr::Number(a), Expr::Number(b)) = (a, b) else {
            return Err(self.error(format!("'{}' needs two numbers", op as char)));
        };
        Ok(Expr::Number(match op {
            b'+' => a + b,
            b'-' => a - b,
            b'*' => a * b,
            _ => a / b,
        }))
    }

    fn unary(&mut self) -> Result<Expr, ScriptError> {
        match self.peek() {
            Some(b'-') => {
                self.at += 1;
                match self.unary()? {
                    Expr::Number(v) => Ok(Expr::Number(-v)),
                    _ => Err(self.error("'-' needs a number")),
                }
            }
            Some(b'+') => {
                self.at += 1;
                self.unary()
            }
            Some(b'(') => {
                self.at += 1;
                let v = self.expr()?;
                self.expect(b')')?;
                Ok(v)
            }
            Some(b'[') => Ok(Expr::List(self.list()?)),
            Some(b'"') => self.string(),
            Some(c) if c.is_ascii_digit() || c == b'.' => self.number(),
            Some(_) => {
                let start = self.at;
                match self.identifier().as_deref() {
                    Some("p") if self.peek() == Some(b'[') => Ok(Expr::Pose(self.list()?)),
                    Some("pi") => Ok(Expr::Number(std::f64::consts::PI)),
                    Some("True") => Ok(Expr::Bool(true)),
                    Some("False") => Ok(Expr::Bool(false)),
                    Some(other) => {
                        self.at = start;
                        Err(self.error(format!("unknown name '{other}'")))
                    }
                    None => Err(self.error("expected a value")),
                }
            }
            None => Err(self.error("expected a value")),
        }
    }

    fn list(&mut self) -> Result<Vec<Expr>, ScriptError> {
        self.expect(b'[')?;
        let mut items = Vec::new();
        if self.peek() == Some(b']') {
            self.at += 1;
            return Ok(items);
        }
        loop {
            items.push(self.expr()?);
            match self.peek() {
                Some(b',') => self.at += 1,
                Some(b']') => {
                    self.at += 1;
                    return Ok(items);
                }
                _ => return Err(self.error("expected ',' or ']'")),
            }
        }
    }

    fn string(&mut self) -> Result<Expr, ScriptError> {
        self.at += 1;
        let start = self.at;
        while self.text.get(self.at).is_some_and(|c| *c != b'"') {
            self.at += 1;
        }
        if self.at >= self.text.len() {
            return Err(self.error("unterminated string"));
        }
        let s = String::from_utf8_lossy(&self.text[start..self.at]).into_owned();
        self.at += 1;
        Ok(Expr::Str(s))
    }

    fn number(&mut self) -> Result<Expr, ScriptError> {
        let start = self.at;
        while self
            .text
            .get(self.at)
            .is_some_and(|c| c.is_ascii_digit() || *c == b'.' || *c == b'e' || *c == b'E')
        {
            // An exponent may carry a sign.
            if matches!(self.text[self.at], b'e' | b'E')
                && matches!(self.text.get(self.at + 1), Some(b'-' | b'+'))
            {
                self.at += 1;
            }
            self.at += 1;
        }
        let text = std::str::from_utf8(&self.text[start..self.at]).unwrap_or("");
        text.parse::<f64>().map(Expr::Number).map_err(|_| {
            self.at = start;
            self.error(format!("'{text}' is not a number"))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_a_program_with_positional_and_named_arguments() {
        let src = "def move():\n  movel(p[0.5, -0.1, 0.3, 0, 3.14159, 0], a=1.2, v=0.25) # go\n  sleep(0.5)\n  speedl([0,0,-0.1,0,0,0], 0.5, 2*0.5)\nend\n";
        let p = parse(src).expect("valid");
        assert_eq!(p.name.as_deref(), Some("move"));
        assert_eq!(p.statements.len(), 3);
        let movel = &p.statements[0];
        assert_eq!((movel.line, movel.call.name.as_str()), (2, "movel"));
        assert_eq!(movel.call.args[1], (Some("a".into()), Expr::Number(1.2)));
        let Expr::Pose(items) = &movel.call.args[0].1 else {
            panic!("a pose: {:?}", movel.call.args[0]);
        };
        assert_eq!(items[1], Expr::Number(-0.1));
        assert_eq!(p.statements[2].call.args[2], (None, Expr::Number(1.0)));
    }

    #[test]
    fn plain_lines_are_a_program_without_name() {
        let p = parse("stopl(2)\nmovej([0,-1.57,1.57,-1.57,-1.57,0], 1.4, 1.05)\n").expect("valid");
        assert_eq!(p.name, None);
        assert_eq!(p.statements.len(), 2);
        assert_eq!(
            p.statements[1].call.args[0].1,
            Expr::List(vec![
                Expr::Number(0.0),
                Expr::Number(-1.57),
                Expr::Number(1.57),
                Expr::Number(-1.57),
                Expr::Number(-1.57),
                Expr::Number(0.0),
            ])
        );
    }

    #[test]
    fn errors_say_line_and_column() {
        let e = parse("def f():\n  movel(p[0.5, 0.1, 0.3, 0, 3.14, 0], a=1.2\nend\n").unwrap_err();
        assert_eq!(e.to_string(), "line 2:44: expected ',' or ')'");
        assert_eq!(
            parse("def f():\n  stopl(1)\n").unwrap_err().to_string(),
            "line 2:1: program without 'end'"
        );
        assert_eq!(
            parse("movej(q)\n").unwrap_err().to_string(),
            "line 1:7: unknown name 'q'"
        );
        assert_eq!(
            parse("def f():\nend\nstopl(1)\n").unwrap_err().to_string(),
            "line 3:1: 'stopl(1)' after the program's end"
        );
        assert_eq!(
            parse("x = 1\n").unwrap_err().to_string(),
            "line 1:3: expected '('"
        );
    }
}
