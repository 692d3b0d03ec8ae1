//! The precise clock of a process's real-time nodes, and the grid their ticks fall on: a
//! clocked node (the plant) waits here for its ticks, and the process's main thread wakes it at
//! its deadline, to the microsecond (the kernel's futex timeout). Tokio's own timer rounds every wait up to the next millisecond:
//! enough for the timeouts, not for a 1 kHz loop's ticks.

use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::future::Future;
use std::pin::Pin;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering as Atomic};
use std::sync::{Condvar, Mutex, OnceLock};
use std::task::{Context, Poll, Waker};
use std::time::{Duration, Instant};

/// A node waiting for a deadline.
struct Entry {
    at: Instant,
    /// Ties broken by the order of asking.
    order: u64,
    waker: Waker,
}

impl PartialEq for Entry {
    fn eq(&self, other: &Self) -> bool {
        (self.at, self.order) == (other.at, other.order)
    }
}
impl Eq for Entry {}
impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Entry {
    /// The earliest first out of a max-heap.
    fn cmp(&self, other: &Self) -> Ordering {
        (other.at, other.order).cmp(&(self.at, self.order))
    }
}

/// The deadlines of a process's nodes, earliest first.
pub struct Clock {
    waiting: Mutex<BinaryHeap<Entry>>,
    changed: Condvar,
    order: AtomicU64,
}

/// This process's clock.
pub fn clock() -> &'static Clock {
    static CLOCK: OnceLock<Clock> = OnceLock::new();
    CLOCK.get_or_init(|| Clock {
        waiting: Mutex::new(BinaryHeap::new()),
        changed: Condvar::new(),
        order: AtomicU64::new(0),
    })
}

/// The longest the driving thread sleeps without looking whether the nodes are done.
const LOOK: Duration = Duration::from_millis(20);

impl Clock {
    fn wake_at(&self, at: Instant, waker: Waker) {
        let order = self.order.fetch_add(1, Atomic::Relaxed);
        let mut waiting = self.waiting.lock().unwrap_or_else(|e| e.into_inner());
        let earliest = waiting.peek().is_none_or(|e| at < e.at);
        waiting.push(Entry { at, order, waker });
        drop(waiting);
        if earliest {
            self.changed.notify_one();
        }
    }

    /// Wakes every node whose deadline has come, until `done` is set: the process's main
    /// thread runs this while the nodes run on the pool.
    pub fn drive(&self, done: &AtomicBool) {
        let mut due = Vec::new();
        let mut waiting = self.waiting.lock().unwrap_or_else(|e| e.into_inner());
        while !done.load(Atomic::Acquire) {
            let now = Instant::now();
            while waiting.peek().is_some_and(|e| e.at <= now) {
                due.extend(waiting.pop().map(|e| e.waker));
            }
            if !due.is_empty() {
                drop(waiting);
                due.drain(..).for_each(Waker::wake);
                waiting = self.waiting.lock().unwrap_or_else(|e| e.into_inner());
                continue;
            }
            let sleep = waiting.peek().map_or(LOOK, |e| e.at.saturating_duration_since(now).min(LOOK));
            waiting = self.changed.wait_timeout(waiting, sleep).unwrap_or_else(|e| e.into_inner()).0;
        }
    }

    /// Tells the driving thread to look whether the nodes are done.
    pub fn stop(&self) {
        self.changed.notify_all();
    }
}

/// The first tick at or after `now` of a grid of `period` that started with this process's
/// first real-time node: the nodes of one process tick on one grid.
pub fn next_tick(now: Instant, period: Duration) -> Instant {
    static GRID: OnceLock<Instant> = OnceLock::new();
    let epoch = *GRID.get_or_init(|| now);
    let periods = (now.saturating_duration_since(epoch).as_secs_f64() / period.as_secs_f64()).ceil();
    epoch + period.mul_f64(periods)
}

/// Ready at `at`. It asks the clock once: a node's task keeps its waker.
struct Deadline {
    at: Instant,
    asked: bool,
}

impl Future for Deadline {
    type Output = ();
    fn poll(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<()> {
        if Instant::now() >= self.at {
            return Poll::Ready(());
        }
        if !self.asked {
            self.asked = true;
            clock().wake_at(self.at, cx.waker().clone());
        }
        Poll::Pending
    }
}

/// `future`'s output, or None if `at` comes first.
pub async fn by<F: Future>(at: Instant, future: F) -> Option<F::Output> {
    let mut future = std::pin::pin!(future);
    let mut deadline = Deadline { at, asked: false };
    std::future::poll_fn(|cx| {
        if let Poll::Ready(v) = future.as_mut().poll(cx) {
            return Poll::Ready(Some(v));
        }
        match Pin::new(&mut deadline).poll(cx) {
            Poll::Ready(()) => Poll::Ready(None),
            Poll::Pending => Poll::Pending,
        }
    })
    .await
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    #[test]
    fn a_deadline_wakes_its_task_on_time_and_a_ready_future_wins() {
        let runtime = tokio::runtime::Builder::new_multi_thread().worker_threads(1).build().unwrap();
        let done = Arc::new(AtomicBool::new(false));
        let task = {
            let done = done.clone();
            runtime.spawn(async move {
                let start = Instant::now();
                let late = by(start + Duration::from_millis(30), std::future::pending::<()>()).await;
                let waited = start.elapsed();
                let ready = by(Instant::now() + Duration::from_secs(60), async { 7 }).await;
                done.store(true, Atomic::Release);
                clock().stop();
                (late, waited, ready)
            })
        };
        clock().drive(&done);
        let (late, waited, ready) = runtime.block_on(task).unwrap();
        assert_eq!(late, None);
        assert!(waited >= Duration::from_millis(30), "{waited:?}");
        assert_eq!(ready, Some(7));
    }
}
