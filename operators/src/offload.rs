//! One job at a time on a helper thread, collected where the caller says: a slow estimate
//! that the control path needs only later (the sequencer's rectangle fit, used one window
//! after its outline) runs while the command goes out and the next slice is rendered.
//!
//! Results stay deterministic: the caller collects a job at a fixed point of its input
//! (blocking until it is done), never when it happens to be ready. Where no thread can be
//! started, the job runs inline at `submit`, with the same result.

use std::any::Any;
use std::sync::mpsc::{Receiver, Sender, channel};
use std::thread::JoinHandle;

type Outcome<O> = Result<O, Box<dyn Any + Send>>;

/// The helper thread: jobs in, outcomes out.
struct Worker<I, O> {
    jobs: Option<Sender<I>>,
    outcomes: Receiver<Outcome<O>>,
    handle: Option<JoinHandle<()>>,
}

enum Pending<O> {
    None,
    /// Ran at `submit` (no thread).
    Done(O),
    /// On the thread.
    Running,
}

pub struct Offload<I, O> {
    job: fn(I) -> O,
    worker: Option<Worker<I, O>>,
    /// Whether starting the thread failed (then every job runs inline).
    inline: bool,
    pending: Pending<O>,
}

impl<I: Send + 'static, O: Send + 'static> Offload<I, O> {
    pub fn new(job: fn(I) -> O) -> Self {
        Offload {
            job,
            worker: None,
            inline: false,
            pending: Pending::None,
        }
    }

    /// Starts `input`'s job; a job not yet collected is waited for and dropped first.
    pub fn submit(&mut self, input: I) {
        self.cancel();
        if self.worker.is_none() && !self.inline {
            self.worker = self.start();
            self.inline = self.worker.is_none();
        }
        let sent = match &self.worker {
            Some(Worker {
                jobs: Some(jobs), ..
            }) => jobs.send(input).map_err(|e| e.0),
            _ => Err(input),
        };
        self.pending = match sent {
            Ok(()) => Pending::Running,
            Err(input) => Pending::Done((self.job)(input)),
        };
    }

    /// The result of the job submitted last, waiting for it; None when none is pending. A
    /// panic in the job is raised here, in the caller's thread (the engine reports it as
    /// the node's error).
    pub fn collect(&mut self) -> Option<O> {
        match std::mem::replace(&mut self.pending, Pending::None) {
            Pending::None => None,
            Pending::Done(out) => Some(out),
            Pending::Running => {
                let outcome = self.worker.as_ref().map(|w| w.outcomes.recv());
                match outcome {
                    Some(Ok(Ok(out))) => Some(out),
                    Some(Ok(Err(panic))) => std::panic::resume_unwind(panic),
                    // The thread is gone without an answer: it cannot be, as it catches
                    // every panic; say so rather than hang or invent a result.
                    _ => panic!("offload: the helper thread stopped"),
                }
            }
        }
    }

    /// Drops the pending job's result (after it is done).
    pub fn cancel(&mut self) {
        let _ = self.collect();
    }

    fn start(&self) -> Option<Worker<I, O>> {
        let (jobs, inbox) = channel::<I>();
        let (outbox, outcomes) = channel::<Outcome<O>>();
        let job = self.job;
        let handle = std::thread::Builder::new()
            .name("offload".into())
            .spawn(move || {
                for input in inbox {
                    let outcome =
                        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| job(input)));
                    if outbox.send(outcome).is_err() {
                        break;
                    }
                }
            })
            .ok()?;
        Some(Worker {
            jobs: Some(jobs),
            outcomes,
            handle: Some(handle),
        })
    }
}

impl<I, O> Drop for Worker<I, O> {
    fn drop(&mut self) {
        // Closing the job channel ends the thread's loop.
        self.jobs = None;
        if let Some(handle) = self.handle.take() {
            let _ = handle.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(x: u64) -> u64 {
        x * x
    }

    fn fails(x: u64) -> u64 {
        if x == 3 {
            panic!("three is refused");
        }
        x
    }

    #[test]
    fn results_come_back_in_submission_order_and_a_newer_job_replaces_an_uncollected_one() {
        let mut o = Offload::new(square);
        assert_eq!(o.collect(), None, "nothing submitted");
        o.submit(3);
        assert_eq!(o.collect(), Some(9));
        assert_eq!(o.collect(), None, "collected once");
        o.submit(4);
        o.submit(5);
        assert_eq!(o.collect(), Some(25), "4's result was dropped");
        for x in 0..100 {
            o.submit(x);
            assert_eq!(o.collect(), Some(x * x));
        }
        o.submit(6);
        o.cancel();
        assert_eq!(o.collect(), None);
    }

    #[test]
    fn the_job_runs_on_another_thread() {
        fn thread_name(_: ()) -> Option<String> {
            std::thread::current().name().map(str::to_owned)
        }
        let mut o = Offload::new(thread_name);
        o.submit(());
        assert_eq!(o.collect(), Some(Some("offload".to_owned())));
    }

    #[test]
    fn a_panic_in_the_job_reaches_the_caller_with_its_message() {
        let mut o = Offload::new(fails);
        o.submit(2);
        assert_eq!(o.collect(), Some(2));
        o.submit(3);
        let panic = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| o.collect()))
            .expect_err("the job panicked");
        assert_eq!(panic.downcast_ref::<&str>(), Some(&"three is refused"));
        // The thread survives its job's panic.
        o.submit(4);
        assert_eq!(o.collect(), Some(4));
    }
}
