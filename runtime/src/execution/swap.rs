//! The compile worker: law text is compiled, bound and sized on a thread of
//! its own, never on the cycle thread, and retired laws are dropped there too.
//!
//! The worker talks through two bounded channels
//! ([`std::sync::mpsc::sync_channel`], whose buffers are allocated when made):
//! [`Job`]s in (compile requests from the caller, retired laws from the cycle
//! thread, which only ever `try_send`s), [`Outcome`]s out (which the cycle
//! thread only ever `try_recv`s). A failed compile comes back as rendered
//! diagnostic text for the off-cycle side to show.

use super::Loaded;
use crate::interfaces::{FrameLayout, LawName};
use crate::world_model::feed::{FeedLayout, FeedSpace};
use servolaw_compiler::pipeline::{compile, Options, Sources};
use servolaw_compiler::{Backend, Executable};
use servolaw_lang::ast::SpaceSpec;
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::thread::JoinHandle;

/// Jobs and outcomes each channel holds before senders must wait (or, on the
/// cycle thread, keep the item for the next cycle).
pub const QUEUE: usize = 8;

/// A law to compile for a planned cycle.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CompileRequest {
    /// The law's name (as Planning and Primitive call it).
    pub name: String,
    /// Its source text.
    pub text: String,
    /// The cycle it should take over.
    pub at_cycle: u64,
}

/// Work for the worker thread.
#[derive(Debug)]
pub enum Job {
    /// Compile and bind a law.
    Compile(CompileRequest),
    /// Drop a law that no cycle runs any more.
    Retire(Box<Loaded>),
    /// Finish the queued jobs and end the thread.
    Stop,
}

/// What became of a compile request.
#[derive(Debug)]
pub enum Outcome {
    /// Compiled and bound; ready to stage.
    Ready {
        /// The law.
        law: Box<Loaded>,
        /// Its planned cycle.
        at_cycle: u64,
    },
    /// Refused by the checker, the budget, the backend or the binding.
    Failed {
        /// The law's name as requested.
        name: String,
        /// Its planned cycle.
        at_cycle: u64,
        /// Rendered diagnostics or the binding error.
        message: String,
    },
}

/// What the worker needs to build laws for one servo level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BuildConfig {
    /// Planning's frame layout.
    pub frame: FrameLayout,
    /// World Modeling's buffer layout.
    pub feed: FeedLayout,
    /// The space the servo level's feedback is in.
    pub space: FeedSpace,
    /// The backend laws run on.
    pub backend: Backend,
}

/// Compiles `text` (named `name`), checks its space, prepares it on the
/// configured backend and binds it. Allocates; call it off the cycle thread.
pub fn build(cfg: &BuildConfig, name: &str, text: &str) -> Result<Loaded, String> {
    let law_name = LawName::new(name).map_err(|e| format!("law name `{name}`: {e}"))?;
    let sources = Sources::new(name, text, servolaw_stdlib::SOURCES);
    let mut options = Options::default();
    options.sizes.insert("n".to_string(), cfg.feed.n);
    let compiled = compile(&sources, &options)
        .map_err(|d| servolaw_lang::render::human(&sources.map, &d, false))?;
    let space = feed_space(&compiled.law.space);
    if space != Some(cfg.space) {
        return Err(format!(
            "law `{name}` servos in {:?} space; this servo level feeds {:?} space",
            compiled.law.space, cfg.space
        ));
    }
    let exec = Executable::new(&compiled.program, cfg.backend)
        .map_err(|e| format!("law `{name}`: backend failed: {e:?}"))?;
    Loaded::new(law_name, exec, cfg.frame, cfg.feed).map_err(|e| format!("law `{name}`: {e}"))
}

/// The feedback space a law text declares, if it checks (used to size the
/// servo level before its first law is compiled).
pub fn probe_space(text: &str, n: usize) -> Option<FeedSpace> {
    let sources = Sources::new("probe", text, servolaw_stdlib::SOURCES);
    let mut options = Options::default();
    options.sizes.insert("n".to_string(), n);
    let checked = servolaw_lang::check(&sources.map, sources.law, &sources.library, &options);
    feed_space(&checked.law?.space)
}

fn feed_space(s: &SpaceSpec) -> Option<FeedSpace> {
    match s {
        SpaceSpec::Motor => Some(FeedSpace::Motor),
        SpaceSpec::Joint => Some(FeedSpace::Joint),
        SpaceSpec::World { task_frame: false } => Some(FeedSpace::World),
        _ => None,
    }
}

/// The worker thread and its channels.
#[derive(Debug)]
pub struct Worker {
    jobs: SyncSender<Job>,
    results: Option<Receiver<Outcome>>,
    handle: Option<JoinHandle<()>>,
}

impl Worker {
    /// Starts the worker thread.
    pub fn spawn(cfg: BuildConfig) -> std::io::Result<Worker> {
        let (jobs, job_rx) = sync_channel::<Job>(QUEUE);
        let (out_tx, results) = sync_channel::<Outcome>(QUEUE);
        let handle = std::thread::Builder::new()
            .name("servolaw-compile".into())
            .spawn(move || run(cfg, job_rx, out_tx))?;
        Ok(Worker {
            jobs,
            results: Some(results),
            handle: Some(handle),
        })
    }

    /// Queues a compile request; waits while the queue is full (off-cycle).
    /// False if the worker has stopped.
    pub fn request(&self, req: CompileRequest) -> bool {
        self.jobs.send(Job::Compile(req)).is_ok()
    }

    /// A sender for retired laws (for [`super::Execution::new`]).
    pub fn reaper(&self) -> SyncSender<Job> {
        self.jobs.clone()
    }

    /// The next outcome, if one is ready. Never blocks.
    pub fn try_outcome(&self) -> Option<Outcome> {
        self.results.as_ref()?.try_recv().ok()
    }

    /// Waits for the next outcome (stepped mode; never on a real-time cycle).
    pub fn wait_outcome(&self) -> Option<Outcome> {
        self.results.as_ref()?.recv().ok()
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        // Dropping the receiver unblocks a worker waiting to deliver an
        // outcome (its send fails and it returns); otherwise it stops at `Stop`.
        // A send to a returned worker fails at once, so neither side waits forever.
        drop(self.results.take());
        let _ = self.jobs.send(Job::Stop);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// The worker loop: compile, drop, or stop.
fn run(cfg: BuildConfig, jobs: Receiver<Job>, out: SyncSender<Outcome>) {
    while let Ok(job) = jobs.recv() {
        match job {
            Job::Compile(req) => {
                let outcome = match build(&cfg, &req.name, &req.text) {
                    Ok(law) => Outcome::Ready {
                        law: Box::new(law),
                        at_cycle: req.at_cycle,
                    },
                    Err(message) => Outcome::Failed {
                        name: req.name,
                        at_cycle: req.at_cycle,
                        message,
                    },
                };
                if out.send(outcome).is_err() {
                    return;
                }
            }
            Job::Retire(law) => drop(law),
            Job::Stop => return,
        }
    }
}
