//! Off-tick computation for leaves: a tick must never block, so a leaf that needs a long
//! computation (a belief update over a large grid, a grasp planner) hands it to a
//! [`Worker`] thread and stays `Running` until the result arrives.
//!
//! Jobs and results cross bounded crossbeam channels (no allocation per job). A leaf that
//! is halted [`cancel`](Worker::cancel)s: the job in flight still finishes on the worker,
//! but its result is dropped, so a stale answer never reaches a later run.

use crossbeam_channel::{Receiver, Sender, TryRecvError, bounded};

/// A background thread running one job at a time for one leaf.
pub struct Worker<I, O> {
    jobs: Sender<(u64, I)>,
    results: Receiver<(u64, O)>,
    /// Generation of the job in flight, if any; results of other generations are stale.
    in_flight: Option<u64>,
    generation: u64,
}

/// Why a job was not accepted.
#[derive(Debug, PartialEq, Eq, thiserror::Error)]
pub enum WorkerError {
    #[error("the worker is still busy with the previous job")]
    Busy,
    #[error("the worker thread has stopped (its job panicked)")]
    Stopped,
}

impl<I: Send + 'static, O: Send + 'static> Worker<I, O> {
    /// Starts a thread named `name` that runs `job` on each submitted input.
    pub fn spawn(
        name: &str,
        mut job: impl FnMut(I) -> O + Send + 'static,
    ) -> std::io::Result<Self> {
        let (jobs, job_rx) = bounded::<(u64, I)>(1);
        let (result_tx, results) = bounded::<(u64, O)>(1);
        std::thread::Builder::new()
            .name(name.to_string())
            .spawn(move || {
                // Ends when the Worker (and so the job sender) is dropped.
                for (generation, input) in job_rx {
                    if result_tx.send((generation, job(input))).is_err() {
                        break;
                    }
                }
            })?;
        Ok(Worker {
            jobs,
            results,
            in_flight: None,
            generation: 0,
        })
    }

    /// Starts a job; refused while one is in flight.
    pub fn submit(&mut self, input: I) -> Result<(), WorkerError> {
        self.drain_stale();
        if self.in_flight.is_some() {
            return Err(WorkerError::Busy);
        }
        self.generation += 1;
        self.jobs
            .try_send((self.generation, input))
            .map_err(|e| match e {
                crossbeam_channel::TrySendError::Full(_) => WorkerError::Busy,
                crossbeam_channel::TrySendError::Disconnected(_) => WorkerError::Stopped,
            })?;
        self.in_flight = Some(self.generation);
        Ok(())
    }

    /// The result of the job in flight, once it is done; never blocks.
    pub fn poll(&mut self) -> Result<Option<O>, WorkerError> {
        let Some(want) = self.in_flight else {
            return Ok(None);
        };
        loop {
            match self.results.try_recv() {
                Ok((generation, out)) if generation == want => {
                    self.in_flight = None;
                    return Ok(Some(out));
                }
                Ok(_) => continue,
                Err(TryRecvError::Empty) => return Ok(None),
                Err(TryRecvError::Disconnected) => return Err(WorkerError::Stopped),
            }
        }
    }

    /// Forgets the job in flight: its result will be dropped when it arrives.
    pub fn cancel(&mut self) {
        self.in_flight = None;
    }

    pub fn is_busy(&self) -> bool {
        self.in_flight.is_some()
    }

    /// Drops results of cancelled jobs, and waits for nothing.
    fn drain_stale(&mut self) {
        while self.in_flight.is_none() {
            match self.results.try_recv() {
                Ok(_) => continue,
                Err(_) => break,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crossbeam_channel::unbounded;

    #[test]
    fn a_job_runs_off_the_calling_thread_and_its_result_arrives_later() {
        // The job waits for a go signal, so the test controls when it finishes.
        let (go_tx, go_rx) = unbounded::<()>();
        let mut w = Worker::spawn("test-worker", move |x: u32| {
            go_rx.recv().ok();
            (x * 2, std::thread::current().name().map(str::to_string))
        })
        .unwrap();
        w.submit(21).unwrap();
        assert_eq!(
            w.poll().unwrap(),
            None,
            "not done yet, and poll did not block"
        );
        assert_eq!(w.submit(1), Err(WorkerError::Busy));
        go_tx.send(()).unwrap();
        let out = loop {
            if let Some(o) = w.poll().unwrap() {
                break o;
            }
            std::thread::yield_now();
        };
        assert_eq!(out, (42, Some("test-worker".to_string())));
        assert!(!w.is_busy());
    }

    #[test]
    fn a_cancelled_jobs_result_never_reaches_a_later_job() {
        let (go_tx, go_rx) = unbounded::<()>();
        let mut w = Worker::spawn("w", move |x: u32| {
            go_rx.recv().ok();
            x
        })
        .unwrap();
        w.submit(1).unwrap();
        w.cancel();
        go_tx.send(()).unwrap(); // job 1 finishes after its cancel
        w.submit(2).unwrap_or_else(|_| {
            // Job 1 may still occupy the one-slot queue: wait until it has run.
            while w.submit(2).is_err() {
                std::thread::yield_now();
            }
        });
        go_tx.send(()).unwrap();
        let out = loop {
            if let Some(o) = w.poll().unwrap() {
                break o;
            }
            std::thread::yield_now();
        };
        assert_eq!(out, 2);
    }

    #[test]
    fn a_panicking_job_is_reported_as_a_stopped_worker() {
        let mut w = Worker::spawn("w", |_: u32| -> u32 { panic!("job failed") }).unwrap();
        w.submit(1).unwrap();
        let err = loop {
            match w.poll() {
                Ok(None) => std::thread::yield_now(),
                Ok(Some(_)) => panic!("no result expected"),
                Err(e) => break e,
            }
        };
        assert_eq!(err, WorkerError::Stopped);
    }
}
