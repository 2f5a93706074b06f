//! When an MPC solution becomes the one the tick applies (docs/async_mpc.md): inline or on the
//! solver thread, at once, after a fixed latency, or as soon as it is finished.
//!
//! | mode             | solve                  | solution of tick k applies from            |
//! |------------------|------------------------|--------------------------------------------|
//! | Sync, None / 0   | inline in tick k       | tick k                                     |
//! | Sync, d          | inline in tick k       | tick k + d                                 |
//! | Async, d         | solver thread          | tick k + d, which waits for it if needed   |
//! | Async, None      | solver thread          | the first tick after it is finished        |
//!
//! Until then the previous solution keeps being applied, advanced by the elapsed time
//! ([`super::plan::select_forces`]). A failed solve never replaces a usable solution. With a
//! latency, solutions wait in a ring of preallocated buffers (one per tick of latency). In the
//! deterministic mode (Async, d) at most one problem is at the worker: handing over the next
//! one first collects the previous result, so no problem is ever dropped and the applied
//! forces do not depend on thread timing.

use std::collections::VecDeque;
use std::time::Instant;

use crate::error::{Error, Result};
use crate::mpc::{Mpc, MpcInput};

use super::config::MpcExecution;
use super::mpc_worker::{copy_input, MpcWorker, WaitOutcome};
use super::plan::Solution;
use super::status::ControllerStatus;

enum Engine {
    Inline(Box<Mpc>),
    Worker(MpcWorker),
}

/// A solution waiting for its tick.
struct Pending {
    ready_tick: u64,
    solution: Solution,
}

/// Owns the MPC (inline or on its thread) and the solution currently applied.
pub struct MpcExecutor {
    engine: Engine,
    /// Horizon N.
    n: usize,
    latency: Option<u32>,
    /// The newest usable solution that is due (status NotSolved before the first).
    current: Solution,
    /// Receive buffer.
    scratch: Solution,
    queue: VecDeque<Pending>,
    pool: Vec<Solution>,
    /// Deterministic mode: the problem at the worker (hand-over number, tick it is due).
    outstanding: Option<(u64, u64)>,
    next_seq: u64,
    /// Results of hand-overs before this number (before a reset) are ignored.
    first_seq: u64,
}

impl MpcExecutor {
    /// Takes ownership of `mpc`; `Async` starts the solver thread.
    pub fn new(mpc: Mpc, execution: MpcExecution, latency: Option<u32>) -> Result<Self> {
        let n = mpc.config().horizon;
        // With a latency of d ticks at most d + 1 solutions are pending at once (one per tick).
        let slots = match (execution, latency) {
            (_, Some(d)) if d > 0 => d as usize + 1,
            _ => 0,
        };
        let engine = match execution {
            MpcExecution::Sync => Engine::Inline(Box::new(mpc)),
            MpcExecution::Async => Engine::Worker(MpcWorker::spawn(mpc)?),
        };
        Ok(Self {
            engine,
            n,
            latency,
            current: Solution::new(n),
            scratch: Solution::new(n),
            queue: VecDeque::with_capacity(slots),
            pool: (0..slots).map(|_| Solution::new(n)).collect(),
            outstanding: None,
            next_seq: 0,
            first_seq: 0,
        })
    }

    /// The solution the tick applies (not usable before the first one is due).
    pub fn current(&self) -> &Solution {
        &self.current
    }

    /// Forgets every solution and problem in flight (a result still being computed is
    /// discarded when it arrives).
    pub fn reset(&mut self) {
        while let Some(p) = self.queue.pop_front() {
            self.pool.push(p.solution);
        }
        self.current.status = crate::mpc::MpcStatus::NotSolved;
        self.outstanding = None;
        self.first_seq = self.next_seq;
        match &mut self.engine {
            Engine::Worker(w) => w.cancel(),
            Engine::Inline(mpc) => mpc.forget_active_sets(),
        }
    }

    /// Solves (`Sync`) or hands over (`Async`) the problem built from the state of `tick`.
    /// Errors: an invalid problem (checked here in every mode, so that the tick reports it).
    pub fn submit(
        &mut self,
        problem: &MpcInput,
        tick: u64,
        status: &mut ControllerStatus,
    ) -> Result<()> {
        let seq = self.next_seq;
        self.next_seq += 1;
        status.mpc_problems += 1;
        let delay = u64::from(self.latency.unwrap_or(0));
        match &mut self.engine {
            Engine::Inline(mpc) => {
                copy_input(mpc.input_mut(), problem);
                let out = mpc.solve()?;
                self.scratch.fill_from(out, &problem.contact, tick, seq);
                record(status, &self.scratch);
                if delay == 0 {
                    self.adopt_scratch();
                } else {
                    self.enqueue(tick + delay, status);
                }
            }
            Engine::Worker(_) => self.hand_over(problem, tick, seq, status)?,
        }
        Ok(())
    }

    /// `submit` for the solver thread.
    fn hand_over(
        &mut self,
        problem: &MpcInput,
        tick: u64,
        seq: u64,
        status: &mut ControllerStatus,
    ) -> Result<()> {
        problem.validate(self.n)?;
        if self.latency.is_some() {
            // Deterministic: collect the previous problem's result before the next one.
            if let Some((prev, ready)) = self.outstanding.take() {
                self.wait(prev, status)?;
                self.enqueue(ready, status);
            }
        }
        let Engine::Worker(w) = &self.engine else {
            return Ok(());
        };
        let replaced = w.submit(problem, tick, seq);
        match self.latency {
            None if replaced => status.mpc_dropped_problems += 1,
            None => {}
            Some(d) => self.outstanding = Some((seq, tick + u64::from(d))),
        }
        Ok(())
    }

    /// Makes the solutions due at `tick` current. Real time: takes the newest finished one.
    /// Deterministic: waits for the solution due now if the worker has not finished it.
    pub fn collect(&mut self, tick: u64, status: &mut ControllerStatus) -> Result<()> {
        status.mpc_wait_time_s = 0.0;
        if let Engine::Worker(w) = &self.engine {
            if self.latency.is_none() {
                if w.has_exited() {
                    return Err(worker_gone());
                }
                let (got, overwritten) = w.try_take(&mut self.scratch);
                status.mpc_dropped_problems += overwritten;
                if got && self.scratch.seq >= self.first_seq {
                    record(status, &self.scratch);
                    self.adopt_scratch();
                }
                return Ok(());
            }
            if let Some((seq, ready)) = self.outstanding {
                if ready <= tick {
                    self.outstanding = None;
                    self.wait(seq, status)?;
                    self.enqueue(ready, status);
                }
            }
        }
        while self.queue.front().is_some_and(|p| p.ready_tick <= tick) {
            let Some(mut p) = self.queue.pop_front() else {
                break;
            };
            if p.solution.usable() {
                std::mem::swap(&mut self.current, &mut p.solution);
            }
            self.pool.push(p.solution);
        }
        Ok(())
    }

    /// Deterministic mode: blocks until the result of `seq` is in `scratch`, and records it.
    fn wait(&mut self, seq: u64, status: &mut ControllerStatus) -> Result<()> {
        let Engine::Worker(w) = &self.engine else {
            return Ok(());
        };
        let t0 = Instant::now();
        let outcome = w.wait_for(seq, &mut self.scratch);
        status.mpc_wait_time_s += t0.elapsed().as_secs_f64();
        match outcome {
            WaitOutcome::Ready => {
                record(status, &self.scratch);
                Ok(())
            }
            // The thread died outside the solve (a panic in a copy): no solution will come.
            WaitOutcome::WorkerGone | WaitOutcome::Unknown => Err(worker_gone()),
        }
    }

    /// Queues `scratch` to become current at `ready_tick`.
    fn enqueue(&mut self, ready_tick: u64, status: &mut ControllerStatus) {
        let mut buf = match self.pool.pop() {
            Some(b) => b,
            None => {
                // Cannot happen with d + 1 slots and one problem per tick; drop the oldest.
                let Some(oldest) = self.queue.pop_front() else {
                    return;
                };
                status.mpc_dropped_problems += 1;
                oldest.solution
            }
        };
        buf.copy_from(&self.scratch);
        self.queue.push_back(Pending {
            ready_tick,
            solution: buf,
        });
    }

    /// `scratch` becomes current if usable (a failed solve keeps the previous solution).
    fn adopt_scratch(&mut self) {
        if self.scratch.usable() {
            std::mem::swap(&mut self.current, &mut self.scratch);
        }
    }

    /// Test hook: the solver thread sleeps `stall` before every solve.
    #[cfg(test)]
    pub fn set_worker_stall(&self, stall: std::time::Duration) {
        if let Engine::Worker(w) = &self.engine {
            w.set_stall(stall);
        }
    }

    /// Test hook: the solver thread's exit flag (None in `Sync`).
    #[cfg(test)]
    pub fn exit_probe(&self) -> Option<super::mpc_worker::ExitProbe> {
        match &self.engine {
            Engine::Worker(w) => Some(w.exit_probe()),
            Engine::Inline(_) => None,
        }
    }
}

/// The solver thread has ended outside a solve (a panic while copying): nothing will come.
fn worker_gone() -> Error {
    Error::Solver {
        stage: "async MPC",
        detail: "the MPC solver thread stopped; rebuild the controller".into(),
    }
}

/// Counts a solution received (solved inline, or taken from the solver thread).
fn record(status: &mut ControllerStatus, s: &Solution) {
    status.mpc_solves += 1;
    status.last_solve_time_s = s.solve_time_s;
    status.last_iterations = s.iterations;
    status.last_mpc_status = s.status;
    status.mpc_x_pred0 = s.x_pred0;
    if s.relaxed {
        status.qp_relaxed_count += 1;
    }
    if !s.usable() {
        status.mpc_failures += 1;
    }
    if s.from_active_set {
        status.mpc_active_set_solves += 1;
    }
}
