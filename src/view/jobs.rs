//! Long work (advice, a trial pair, the batch) on worker threads; the page polls a job for its
//! progress and its result, so that no request waits for a computation.

use crate::error::{Error, Result};
use serde_json::{json, Value};
use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

/// How far a job is: (done, total), read while it runs.
pub type Progress = Box<dyn Fn() -> (usize, usize) + Send + Sync>;

enum State {
    Running,
    Done(Value),
    Failed(String),
}

struct Job {
    kind: &'static str,
    state: Mutex<State>,
    progress: Option<Progress>,
}

/// The jobs of this server, by id.
#[derive(Default)]
pub struct Jobs {
    next: AtomicU64,
    jobs: Mutex<HashMap<u64, Arc<Job>>>,
}

impl Jobs {
    /// Starts `work` as a job of `kind` and returns its id; a second job of a kind that is
    /// still running is refused (two batches would write the same files).
    pub fn start(
        &self,
        kind: &'static str,
        progress: Option<Progress>,
        work: impl FnOnce() -> Result<Value> + Send + 'static,
    ) -> Result<u64> {
        let mut jobs = self.jobs.lock().unwrap_or_else(|p| p.into_inner());
        let busy = jobs.values().any(|j| {
            j.kind == kind
                && matches!(
                    *j.state.lock().unwrap_or_else(|p| p.into_inner()),
                    State::Running
                )
        });
        if busy {
            return Err(Error::Settings(format!(
                "a {kind} job is still running; wait for it to finish"
            )));
        }
        let id = self.next.fetch_add(1, Ordering::Relaxed) + 1;
        let job = Arc::new(Job {
            kind,
            state: Mutex::new(State::Running),
            progress,
        });
        jobs.insert(id, job.clone());
        std::thread::spawn(move || {
            let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(work));
            let state = match outcome {
                Ok(Ok(value)) => State::Done(value),
                Ok(Err(e)) => State::Failed(e.to_string()),
                Err(_) => State::Failed(format!("the {kind} job stopped on an internal error")),
            };
            *job.state.lock().unwrap_or_else(|p| p.into_inner()) = state;
        });
        Ok(id)
    }

    /// `{"kind", "state": "running" | "done" | "failed", "done", "total", "result" | "error"}`.
    pub fn status(&self, id: u64) -> Option<Value> {
        let job = self
            .jobs
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .get(&id)
            .cloned()?;
        let (done, total) = job.progress.as_ref().map_or((0, 0), |p| p());
        let mut v = json!({"id": id, "kind": job.kind, "done": done, "total": total});
        match &*job.state.lock().unwrap_or_else(|p| p.into_inner()) {
            State::Running => v["state"] = json!("running"),
            State::Done(result) => {
                v["state"] = json!("done");
                v["result"] = result.clone();
            }
            State::Failed(e) => {
                v["state"] = json!("failed");
                v["error"] = json!(e);
            }
        }
        Some(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wait(jobs: &Jobs, id: u64) -> Value {
        for _ in 0..500 {
            let s = jobs.status(id).unwrap();
            if s["state"] != "running" {
                return s;
            }
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        panic!("job {id} did not finish");
    }

    #[test]
    fn jobs_report_results_errors_and_refuse_a_second_of_a_kind() {
        let jobs = Jobs::default();
        let (tx, rx) = std::sync::mpsc::channel::<()>();
        let slow = jobs
            .start("run", Some(Box::new(|| (2, 5))), move || {
                rx.recv().ok();
                Ok(json!(42))
            })
            .unwrap();
        assert_eq!(jobs.status(slow).unwrap()["done"], 2);
        let e = jobs.start("run", None, || Ok(json!(0))).unwrap_err();
        assert!(e.to_string().contains("still running"), "{e}");
        let other = jobs
            .start("try", None, || Err(Error::Settings("no frames".into())))
            .unwrap();
        assert_eq!(wait(&jobs, other)["error"], "invalid setting: no frames");
        tx.send(()).unwrap();
        let s = wait(&jobs, slow);
        assert_eq!(
            (s["state"].as_str(), s["result"].as_i64()),
            (Some("done"), Some(42))
        );
        assert!(jobs.status(99).is_none());
    }
}
