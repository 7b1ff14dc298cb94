//! Choosing the correlation engine and owning the threads every stage runs on.
//!
//! An [`EngineBuilder`] (the planner, as RustFFT's `FftPlanner` is for transforms) applies the
//! `auto` rule once and returns a [`Runtime`]: the engine and one rayon pool. Everything of a
//! pair — decoding, enhancement, correlation, deformation, validation, smoothing — runs inside
//! that pool ([`Runtime::install`]), so a thread count means what it says for the whole run
//! and no stage falls back to rayon's global pool.
//!
//! The rule: `Auto` uses a hardware GPU when one is found and the CPU engine otherwise (a
//! software adapter such as lavapipe is slower than the CPU engine); `Gpu` takes any adapter,
//! software included, and fails clearly when there is none; `Cpu` never touches the GPU. A
//! named adapter is an explicit choice: `Auto` then uses it even if it is a software one.

use crate::correlate::cpu::CpuEngine;
use crate::correlate::Engine;
use crate::error::{Error, Result};
use std::sync::Arc;

mod quiet;

/// Which engine correlates.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Backend {
    /// A hardware GPU when present, else the CPU engine.
    #[default]
    Auto,
    /// The rayon + rustfft engine.
    Cpu,
    /// Any GPU adapter (hardware or software); an error when there is none.
    Gpu,
}

/// A rayon pool shared by every stage of a run; cloning shares it.
#[derive(Clone, Debug)]
pub struct Threads {
    pool: Arc<rayon::ThreadPool>,
}

impl Threads {
    /// A pool of `count` threads (`None`: one per core).
    pub fn new(count: Option<usize>) -> Result<Self> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(count.unwrap_or(0))
            .thread_name(|i| format!("tecpiv-{i}"))
            .build()
            .map_err(|e| {
                let n = count.map_or("one per core".to_string(), |n| n.to_string());
                Error::Settings(format!("cannot start the worker threads ({n}): {e}"))
            })?;
        Ok(Threads {
            pool: Arc::new(pool),
        })
    }

    pub fn count(&self) -> usize {
        self.pool.current_num_threads()
    }

    /// Runs `f` in the pool: every rayon call inside it uses these threads. Called from a
    /// thread of the pool, it runs `f` in place.
    pub fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        self.pool.install(f)
    }
}

/// Runs `f` in `threads` when given, else where the caller is.
pub fn run_in<R: Send>(threads: Option<&Threads>, f: impl FnOnce() -> R + Send) -> R {
    match threads {
        Some(t) => t.install(f),
        None => f(),
    }
}

/// Builds the engine of a run and its pool.
#[derive(Clone, Debug, Default)]
pub struct EngineBuilder {
    backend: Backend,
    adapter: Option<String>,
    threads: Option<usize>,
}

/// The engine of a run, the threads every stage runs on, and why this engine was chosen.
pub struct Runtime {
    engine: Box<dyn Engine>,
    threads: Threads,
    reason: String,
}

impl EngineBuilder {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn backend(mut self, backend: Backend) -> Self {
        self.backend = backend;
        self
    }

    /// Use the GPU adapter whose name contains `name` (case-insensitive).
    pub fn adapter(mut self, name: Option<String>) -> Self {
        self.adapter = name;
        self
    }

    /// Threads for every CPU stage (`None`: one per core).
    pub fn threads(mut self, count: Option<usize>) -> Self {
        self.threads = count;
        self
    }

    /// The engine and pool the builder describes (see the module documentation for the rule).
    pub fn build(&self) -> Result<Runtime> {
        if self.backend == Backend::Cpu && self.adapter.is_some() {
            return Err(Error::Settings(
                "--adapter selects a GPU adapter; it cannot be used with --backend cpu".into(),
            ));
        }
        let threads = Threads::new(self.threads)?;
        let cpu = |reason: String| Runtime {
            engine: Box::new(CpuEngine::in_pool(threads.clone())),
            threads: threads.clone(),
            reason,
        };
        let gpu = |engine: Box<dyn Engine>, reason: &str| Runtime {
            engine,
            threads: threads.clone(),
            reason: reason.into(),
        };
        Ok(match self.backend {
            Backend::Cpu => cpu("--backend cpu".into()),
            Backend::Gpu => gpu(self.gpu_engine(false)?, "--backend gpu"),
            Backend::Auto => match self.gpu_engine(true) {
                Ok(engine) => gpu(engine, "auto: a hardware GPU was found"),
                // A named adapter that cannot be used is an error, not a silent fallback.
                Err(e) if self.adapter.is_some() => return Err(e),
                Err(e) => cpu(format!("auto: using the CPU engine ({e})")),
            },
        })
    }

    #[cfg(feature = "gpu")]
    fn gpu_engine(&self, hardware_only: bool) -> Result<Box<dyn Engine>> {
        use crate::gpu::{AdapterRequest, GpuEngine};
        let request = match &self.adapter {
            Some(name) => AdapterRequest::named(name.clone()),
            None if hardware_only => AdapterRequest::hardware(),
            None => AdapterRequest::any(),
        };
        Ok(Box::new(quiet::without_stderr(|| {
            GpuEngine::new(&request)
        })?))
    }

    #[cfg(not(feature = "gpu"))]
    fn gpu_engine(&self, _hardware_only: bool) -> Result<Box<dyn Engine>> {
        Err(Error::Gpu(
            "this build of tecpiv has no GPU support (built without the \"gpu\" feature)".into(),
        ))
    }
}

impl Runtime {
    pub fn engine(&self) -> &dyn Engine {
        self.engine.as_ref()
    }

    pub fn threads(&self) -> &Threads {
        &self.threads
    }

    /// Why this engine was chosen (worth printing in `auto` mode).
    pub fn reason(&self) -> &str {
        &self.reason
    }

    /// Runs `f` with the engine, inside the pool.
    pub fn install<R: Send>(&self, f: impl FnOnce(&dyn Engine) -> R + Send) -> R {
        let engine = self.engine.as_ref();
        self.threads.install(|| f(engine))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_backend_is_the_cpu_engine_on_the_pool_asked_for() {
        let rt = EngineBuilder::new()
            .backend(Backend::Cpu)
            .threads(Some(3))
            .build()
            .unwrap();
        assert_eq!(rt.engine().info().engine, "cpu");
        assert!(rt.engine().info().adapter.contains("3 threads"));
        assert_eq!(rt.threads().count(), 3);
        assert_eq!(rt.install(|_| rayon::current_num_threads()), 3);
        let bad = EngineBuilder::new()
            .backend(Backend::Cpu)
            .adapter(Some("x".into()))
            .build();
        assert!(bad.is_err());
    }

    #[test]
    fn unknown_adapter_name_is_an_error_naming_it() {
        for backend in [Backend::Auto, Backend::Gpu] {
            let e = EngineBuilder::new()
                .backend(backend)
                .adapter(Some("no-such-adapter-xyz".into()))
                .build()
                .err()
                .expect("no such adapter");
            assert!(
                e.to_string().contains("no-such-adapter-xyz") || e.to_string().contains("GPU"),
                "{e}"
            );
        }
    }
}
