//! A URScript program from a script port, run statement by statement: a statement starts
//! when the one before it is over (a move has stopped, a speedl's t or a sleep has passed).

use flowgrasp_ur_protocol::urscript::{self, Motion, ScriptError};

/// What a started statement waits for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wait {
    /// Nothing: the next statement starts at once.
    None,
    /// Controller time, microseconds.
    Until(u64),
    /// The arm has come to rest.
    Stopped,
}

/// What the program asks of the controller at a tick.
#[derive(Debug, PartialEq)]
pub enum Step {
    Wait,
    Start { line: usize, motion: Motion },
    Finished,
}

#[derive(Clone, Debug)]
pub struct ScriptRun {
    pub name: String,
    steps: Vec<(usize, Motion)>,
    next: usize,
    waiting: Wait,
}

impl ScriptRun {
    /// Parses and checks every statement before anything runs: a malformed program never
    /// moves the arm.
    pub fn compile(source: &str) -> Result<ScriptRun, ScriptError> {
        let program = urscript::parse(source)?;
        let steps = program
            .statements
            .iter()
            .map(|s| urscript::command(s).map(|m| (s.line, m)))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(ScriptRun {
            name: program.name.unwrap_or_else(|| "<unnamed>".into()),
            steps,
            next: 0,
            waiting: Wait::None,
        })
    }

    /// The same program from its first statement.
    pub fn restarted(&self) -> ScriptRun {
        ScriptRun {
            next: 0,
            waiting: Wait::None,
            ..self.clone()
        }
    }

    pub fn step(&mut self, now_us: u64, arm_moving: bool) -> Step {
        let over = match self.waiting {
            Wait::None => true,
            Wait::Until(t) => now_us >= t,
            Wait::Stopped => !arm_moving,
        };
        if !over {
            return Step::Wait;
        }
        match self.steps.get(self.next) {
            Some((line, motion)) => {
                self.next += 1;
                Step::Start {
                    line: *line,
                    motion: motion.clone(),
                }
            }
            None => Step::Finished,
        }
    }

    /// Paused: the statement under way starts again on resume.
    pub fn interrupt(&mut self) {
        if self.waiting != Wait::None && self.next > 0 {
            self.next -= 1;
        }
        self.waiting = Wait::None;
    }

    /// The statement just started waits for `wait`.
    pub fn started(&mut self, wait: Wait) {
        self.waiting = wait;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statements_run_in_order_each_after_its_wait() {
        let mut run =
            ScriptRun::compile("def f():\n  sleep(0.01)\n  stopl(1)\nend\n").expect("valid");
        assert_eq!(run.name, "f");
        let Step::Start { line, motion } = run.step(0, false) else {
            panic!("first statement");
        };
        assert_eq!((line, motion), (2, Motion::Sleep { t: 0.01 }));
        run.started(Wait::Until(10_000));
        assert_eq!(run.step(8_000, false), Step::Wait);
        assert!(matches!(
            run.step(10_000, false),
            Step::Start { line: 3, .. }
        ));
        run.started(Wait::Stopped);
        assert_eq!(run.step(12_000, true), Step::Wait);
        assert_eq!(run.step(14_000, false), Step::Finished);
    }

    #[test]
    fn a_bad_statement_anywhere_rejects_the_whole_program() {
        let e = ScriptRun::compile("def f():\n  stopl(1)\n  fly()\nend\n").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("line 3:1: unknown function 'fly'"),
            "{e}"
        );
    }
}
