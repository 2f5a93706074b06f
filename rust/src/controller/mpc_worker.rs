//! The MPC solver thread owned by the controller (asynchronous execution, docs/async_mpc.md).
//!
//! Protocol: one [`Mutex`] guards a mailbox with one problem slot and one result slot; nobody
//! solves while holding it, so the tick never holds it for longer than a copy of one problem
//! (a few kB) or a swap of two result buffers.
//! - The tick hands a problem over by copying it into the problem slot (a problem still
//!   waiting there, not yet started, is replaced: the newest state wins) and wakes the worker.
//! - The worker copies the waiting problem into its own [`Mpc`], releases the lock, solves,
//!   then swaps its result buffer with the result slot (overwriting a result the tick has not
//!   taken yet) and wakes a waiting tick.
//! - The tick takes the newest result by swapping buffers ([`MpcWorker::try_take`], never
//!   blocks) or waits for the result of one given problem ([`MpcWorker::wait_for`], the
//!   deterministic latency mode).
//!
//! Failures never cross the thread as panics: an `Err` of `Mpc::solve` and a panic inside it
//! (caught) both come back as a failed [`Solution`] ("WorkerError", "WorkerPanic"). Dropping the
//! worker sets the shutdown flag, wakes the thread and joins it. No heap allocation after
//! construction on either side, except clarabel's own per-solve allocation on the worker.

use std::mem;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::Duration;

use crate::error::{Error, Result};
use crate::mpc::{Mpc, MpcInput};

use super::plan::Solution;

/// Copies every field of `src` into `dst` without allocating (both sized for the same N).
/// The destructuring makes a new `MpcInput` field a compile error here, not a silent omission.
pub fn copy_input(dst: &mut MpcInput, src: &MpcInput) {
    let MpcInput {
        x0,
        x_ref,
        foot_lever,
        contact,
        plane,
        hazard,
        slope,
        disturbance,
    } = src;
    dst.x0 = *x0;
    dst.x_ref.clone_from(x_ref);
    dst.foot_lever.clone_from(foot_lever);
    dst.contact.clone_from(contact);
    dst.plane = *plane;
    dst.hazard = *hazard;
    dst.slope = *slope;
    dst.disturbance = *disturbance;
}

/// The slots shared by the tick and the worker.
struct Mailbox {
    problem: MpcInput,
    problem_tick: u64,
    problem_seq: u64,
    /// A problem is in the slot and the worker has not started it.
    problem_waiting: bool,
    /// The worker is solving (outside the lock) the problem `solving_seq`.
    busy: bool,
    solving_seq: u64,
    result: Solution,
    /// The result slot holds a finished solution the tick has not taken.
    result_ready: bool,
    /// Results overwritten by a newer one before the tick took them.
    overwritten: u64,
    shutdown: bool,
    /// The next problem starts without the memory of earlier solves (after a reset).
    forget: bool,
    /// Test hook: extra time the worker sleeps before each solve.
    stall: Duration,
}

struct Shared {
    mailbox: Mutex<Mailbox>,
    /// Signalled when a problem arrives or shutdown is requested.
    wake_worker: Condvar,
    /// Signalled when a result is ready or the worker exits.
    wake_tick: Condvar,
    /// Set by the thread itself as its very last action (also after a panic).
    exited: AtomicBool,
}

impl Shared {
    /// The mailbox; a poisoned lock (a panic while copying) still holds consistent slots.
    fn lock(&self) -> MutexGuard<'_, Mailbox> {
        self.mailbox.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// What [`MpcWorker::wait_for`] found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WaitOutcome {
    /// The result of the awaited problem is in the buffer.
    Ready,
    /// The worker thread has exited: no result will come.
    WorkerGone,
    /// The awaited problem is not in flight (never handed over, or cancelled).
    Unknown,
}

/// Handle of the solver thread; dropping it stops and joins the thread.
pub struct MpcWorker {
    shared: Arc<Shared>,
    handle: Option<JoinHandle<()>>,
}

/// Sets `exited` and wakes a waiting tick when the thread ends, however it ends.
struct ExitGuard(Arc<Shared>);

impl Drop for ExitGuard {
    fn drop(&mut self) {
        self.0.exited.store(true, Ordering::Release);
        let _mb = self.0.lock();
        self.0.wake_tick.notify_all();
    }
}

impl MpcWorker {
    /// Starts the thread, which takes ownership of `mpc`.
    pub fn spawn(mpc: Mpc) -> Result<Self> {
        let n = mpc.config().horizon;
        let shared = Arc::new(Shared {
            mailbox: Mutex::new(Mailbox {
                problem: MpcInput::new(n),
                problem_tick: 0,
                problem_seq: 0,
                problem_waiting: false,
                busy: false,
                solving_seq: 0,
                result: Solution::new(n),
                result_ready: false,
                overwritten: 0,
                shutdown: false,
                forget: false,
                stall: Duration::ZERO,
            }),
            wake_worker: Condvar::new(),
            wake_tick: Condvar::new(),
            exited: AtomicBool::new(false),
        });
        let thread_shared = Arc::clone(&shared);
        let handle = std::thread::Builder::new()
            .name("mpc-worker".into())
            .spawn(move || run(mpc, thread_shared))
            .map_err(|_| Error::InvalidConfig {
                field: "mpc.execution",
                reason: "'async' could not start the MPC solver thread",
            })?;
        Ok(Self {
            shared,
            handle: Some(handle),
        })
    }

    /// Hands `input` (built at `tick`, hand-over number `seq`) to the worker. Returns true when
    /// it replaced a problem the worker had not started. Never waits for a solve.
    pub fn submit(&self, input: &MpcInput, tick: u64, seq: u64) -> bool {
        let mut mb = self.shared.lock();
        let replaced = mb.problem_waiting;
        copy_input(&mut mb.problem, input);
        mb.problem_tick = tick;
        mb.problem_seq = seq;
        mb.problem_waiting = true;
        drop(mb);
        self.shared.wake_worker.notify_one();
        replaced
    }

    /// Swaps the newest finished result into `into` if there is one (never blocks). Also
    /// returns the count of results overwritten before they were taken, since the last call.
    pub fn try_take(&self, into: &mut Solution) -> (bool, u64) {
        let mut mb = self.shared.lock();
        let overwritten = mem::take(&mut mb.overwritten);
        if !mb.result_ready {
            return (false, overwritten);
        }
        mem::swap(&mut mb.result, into);
        mb.result_ready = false;
        (true, overwritten)
    }

    /// Blocks until the result of problem `seq` is swapped into `into`; results of other
    /// problems arriving meanwhile (from before a reset) are discarded.
    pub fn wait_for(&self, seq: u64, into: &mut Solution) -> WaitOutcome {
        let mut mb = self.shared.lock();
        loop {
            if mb.result_ready {
                mem::swap(&mut mb.result, into);
                mb.result_ready = false;
                if into.seq == seq {
                    return WaitOutcome::Ready;
                }
            }
            let in_flight =
                (mb.problem_waiting && mb.problem_seq == seq) || (mb.busy && mb.solving_seq == seq);
            if !in_flight {
                return WaitOutcome::Unknown;
            }
            if self.shared.exited.load(Ordering::Acquire) {
                return WaitOutcome::WorkerGone;
            }
            mb = self
                .shared
                .wake_tick
                .wait(mb)
                .unwrap_or_else(|p| p.into_inner());
        }
    }

    /// Forgets a waiting problem and an untaken result (after a reset).
    pub fn cancel(&self) {
        let mut mb = self.shared.lock();
        mb.problem_waiting = false;
        mb.result_ready = false;
        mb.overwritten = 0;
        mb.forget = true;
    }

    /// True once the thread has ended.
    pub fn has_exited(&self) -> bool {
        self.shared.exited.load(Ordering::Acquire)
    }

    /// Test hook: the worker sleeps `stall` before every solve (a slow solver).
    #[cfg(test)]
    pub(crate) fn set_stall(&self, stall: Duration) {
        self.shared.lock().stall = stall;
    }

    /// Test hook: reads the flag the thread sets as it ends, also after the worker is dropped.
    #[cfg(test)]
    pub(crate) fn exit_probe(&self) -> ExitProbe {
        ExitProbe(Arc::clone(&self.shared))
    }
}

/// Test hook: see [`MpcWorker::exit_probe`].
#[cfg(test)]
pub(crate) struct ExitProbe(Arc<Shared>);

#[cfg(test)]
impl ExitProbe {
    pub(crate) fn thread_exited(&self) -> bool {
        self.0.exited.load(Ordering::Acquire)
    }
}

impl Drop for MpcWorker {
    fn drop(&mut self) {
        self.shared.lock().shutdown = true;
        self.shared.wake_worker.notify_all();
        if let Some(h) = self.handle.take() {
            // A panic escaping `run` is already reported as the worker being gone.
            let _ = h.join();
        }
    }
}

/// The thread: wait for a problem, solve it outside the lock, publish the result.
fn run(mut mpc: Mpc, shared: Arc<Shared>) {
    let _guard = ExitGuard(Arc::clone(&shared));
    let n = mpc.config().horizon;
    let mut local = Solution::new(n);
    let mut has_plan = false;
    loop {
        let (tick, seq, stall) = {
            let mut mb = shared.lock();
            while !mb.problem_waiting && !mb.shutdown {
                mb = shared
                    .wake_worker
                    .wait(mb)
                    .unwrap_or_else(|p| p.into_inner());
            }
            if mb.shutdown {
                return;
            }
            copy_input(mpc.input_mut(), &mb.problem);
            if mb.forget {
                mpc.forget_active_sets();
                mb.forget = false;
            }
            mb.problem_waiting = false;
            mb.busy = true;
            mb.solving_seq = mb.problem_seq;
            (mb.problem_tick, mb.problem_seq, mb.stall)
        };
        if !stall.is_zero() && !stall_until_shutdown(&shared, stall) {
            return;
        }
        let solved = catch_unwind(AssertUnwindSafe(|| mpc.solve().map(|_| ())));
        match solved {
            Ok(Ok(())) => {
                local.fill_from(mpc.output(), &mpc.input().contact, tick, seq);
                has_plan |= local.usable();
            }
            Ok(Err(_)) => local.fill_failed("WorkerError", has_plan, tick, seq),
            Err(_) => local.fill_failed("WorkerPanic", has_plan, tick, seq),
        }
        let mut mb = shared.lock();
        if mb.result_ready {
            mb.overwritten += 1;
        }
        mem::swap(&mut mb.result, &mut local);
        mb.result_ready = true;
        mb.busy = false;
        drop(mb);
        shared.wake_tick.notify_all();
    }
}

/// The test hook's slow solver: waits `stall`, or less if shutdown is requested meanwhile.
/// Returns false on shutdown.
fn stall_until_shutdown(shared: &Shared, stall: Duration) -> bool {
    let deadline = std::time::Instant::now() + stall;
    let mut mb = shared.lock();
    while !mb.shutdown {
        let now = std::time::Instant::now();
        if now >= deadline {
            return true;
        }
        mb = match shared.wake_worker.wait_timeout(mb, deadline - now) {
            Ok((guard, _)) => guard,
            Err(p) => p.into_inner().0,
        };
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mpc::MpcConfig;

    fn standing_problem(n: usize) -> MpcInput {
        let mut input = MpcInput::new(n);
        input.x0[5] = 0.3;
        input.x_ref.fill(input.x0);
        let levers = [(1.0, -1.0), (1.0, 1.0), (-1.0, -1.0), (-1.0, 1.0)]
            .map(|(sx, sy)| nalgebra::Vector3::new(0.19 * sx, 0.13 * sy, -0.3));
        input.foot_lever.fill(levers);
        input
    }

    #[test]
    fn a_handed_over_problem_comes_back_solved_with_its_tick_and_number() {
        let mpc = Mpc::new(MpcConfig::default()).unwrap();
        let w = MpcWorker::spawn(mpc).unwrap();
        let n = MpcConfig::default().horizon;
        assert!(!w.submit(&standing_problem(n), 42, 7));
        let mut sol = Solution::new(n);
        assert_eq!(w.wait_for(7, &mut sol), WaitOutcome::Ready);
        assert!(sol.usable(), "{:?}", sol.status);
        assert_eq!((sol.built_tick, sol.seq), (42, 7));
        let fz: f64 = sol.force_plan[0].iter().map(|f| f.z).sum();
        assert!(
            (fz - MpcConfig::default().mass * crate::mpc::GRAVITY).abs() < 5.0,
            "{fz}"
        );
    }

    #[test]
    fn an_invalid_problem_comes_back_as_a_failed_solution_not_a_panic() {
        let w = MpcWorker::spawn(Mpc::new(MpcConfig::default()).unwrap()).unwrap();
        let n = MpcConfig::default().horizon;
        let mut bad = standing_problem(n);
        bad.x0[0] = f64::NAN;
        w.submit(&bad, 3, 1);
        let mut sol = Solution::new(n);
        assert_eq!(w.wait_for(1, &mut sol), WaitOutcome::Ready);
        assert!(matches!(
            sol.status,
            crate::mpc::MpcStatus::Failed {
                solver: "WorkerError",
                ..
            }
        ));
        // The worker is still alive and solves the next problem.
        w.submit(&standing_problem(n), 4, 2);
        assert_eq!(w.wait_for(2, &mut sol), WaitOutcome::Ready);
        assert!(sol.usable());
    }

    #[test]
    fn a_newer_problem_replaces_one_not_yet_started() {
        let w = MpcWorker::spawn(Mpc::new(MpcConfig::default()).unwrap()).unwrap();
        let n = MpcConfig::default().horizon;
        w.set_stall(Duration::from_millis(100));
        let p = standing_problem(n);
        w.submit(&p, 0, 1);
        // Let the worker start problem 1 (it then stalls), then queue 2 and replace it by 3.
        let t0 = std::time::Instant::now();
        while !w.shared.lock().busy {
            assert!(
                t0.elapsed() < Duration::from_secs(5),
                "worker never started"
            );
            std::thread::yield_now();
        }
        assert!(!w.submit(&p, 1, 2));
        assert!(w.submit(&p, 2, 3));
        let mut sol = Solution::new(n);
        assert_eq!(w.wait_for(3, &mut sol), WaitOutcome::Ready);
        assert_eq!(sol.built_tick, 2);
        assert_eq!(w.wait_for(2, &mut sol), WaitOutcome::Unknown);
    }

    #[test]
    fn dropping_the_worker_stops_and_joins_its_thread_even_mid_solve() {
        let w = MpcWorker::spawn(Mpc::new(MpcConfig::default()).unwrap()).unwrap();
        let n = MpcConfig::default().horizon;
        w.set_stall(Duration::from_secs(60));
        w.submit(&standing_problem(n), 0, 1);
        while !w.shared.lock().busy {
            std::thread::yield_now();
        }
        let flag = w.exit_probe();
        assert!(!w.has_exited());
        let t0 = std::time::Instant::now();
        drop(w);
        // The drop woke the stalled thread and waited for it to end.
        assert!(flag.thread_exited());
        assert!(t0.elapsed() < Duration::from_secs(30));
    }
}
