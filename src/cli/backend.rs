//! `--backend auto|cpu|gpu` and `--adapter NAME`: which engine correlates.
//!
//! `auto` uses a hardware GPU when one is found and the CPU engine otherwise (a software
//! adapter such as lavapipe is slower than the CPU engine); `gpu` takes any adapter, software
//! included, and fails with a clear error when there is none; `cpu` never touches the GPU.
//! Naming an adapter is an explicit choice: `auto` then uses it even if it is a software one.

use crate::correlate::cpu::CpuEngine;
use crate::correlate::Engine;
use crate::error::{Error, Result};

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Backend {
    /// A hardware GPU when present, else the CPU engine.
    #[default]
    Auto,
    /// The rayon + rustfft engine.
    Cpu,
    /// Any GPU adapter (hardware or software); an error when there is none.
    Gpu,
}

#[derive(Clone, Debug, Default, PartialEq, Eq, clap::Args)]
pub struct BackendArgs {
    /// Correlation engine.
    #[arg(long, value_enum, default_value_t = Backend::Auto)]
    pub backend: Backend,
    /// Use the GPU adapter whose name contains NAME (case-insensitive), e.g. "llvmpipe".
    #[arg(long, value_name = "NAME")]
    pub adapter: Option<String>,
}

/// The chosen engine and why it was chosen (worth printing in `auto` mode).
pub struct EngineChoice {
    pub engine: Box<dyn Engine>,
    pub reason: String,
}

/// The engine `args` ask for, with the CPU engine on `cpu_threads` threads (`None`: all cores).
pub fn choose_engine(args: &BackendArgs, cpu_threads: Option<usize>) -> Result<EngineChoice> {
    if let Some(n) = cpu_threads {
        crate::limits::check_threads("--threads", n)?;
    }
    let cpu = || -> Box<dyn Engine> {
        Box::new(match cpu_threads {
            Some(n) => CpuEngine::with_threads(n),
            None => CpuEngine::new(),
        })
    };
    match args.backend {
        Backend::Cpu => {
            if args.adapter.is_some() {
                return Err(Error::Settings(
                    "--adapter selects a GPU adapter; it cannot be used with --backend cpu".into(),
                ));
            }
            Ok(EngineChoice {
                engine: cpu(),
                reason: "--backend cpu".into(),
            })
        }
        Backend::Gpu => {
            let engine = gpu_engine(args, false)?;
            Ok(EngineChoice {
                engine,
                reason: "--backend gpu".into(),
            })
        }
        Backend::Auto => match gpu_engine(args, true) {
            Ok(engine) => Ok(EngineChoice {
                engine,
                reason: "auto: a hardware GPU was found".into(),
            }),
            // A named adapter that cannot be used is an error, not a silent fallback.
            Err(e) if args.adapter.is_some() => Err(e),
            Err(e) => Ok(EngineChoice {
                engine: cpu(),
                reason: format!("auto: using the CPU engine ({e})"),
            }),
        },
    }
}

/// The engine `args` ask for (CPU engine on all cores).
pub fn make_engine(args: &BackendArgs) -> Result<Box<dyn Engine>> {
    Ok(choose_engine(args, None)?.engine)
}

#[cfg(feature = "gpu")]
fn gpu_engine(args: &BackendArgs, hardware_only: bool) -> Result<Box<dyn Engine>> {
    use crate::gpu::{AdapterRequest, GpuEngine};
    let request = match &args.adapter {
        Some(name) => AdapterRequest::named(name.clone()),
        None if hardware_only => AdapterRequest::hardware(),
        None => AdapterRequest::any(),
    };
    Ok(Box::new(super::quiet::without_stderr(|| {
        GpuEngine::new(&request)
    })?))
}

#[cfg(not(feature = "gpu"))]
fn gpu_engine(_args: &BackendArgs, _hardware_only: bool) -> Result<Box<dyn Engine>> {
    Err(Error::Gpu(
        "this build of tecpiv has no GPU support (built without the \"gpu\" feature)".into(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        backend: BackendArgs,
    }

    #[test]
    fn parses_backend_and_adapter() {
        let c = Cli::parse_from(["x"]);
        assert_eq!(c.backend.backend, Backend::Auto);
        assert_eq!(c.backend.adapter, None);
        let c = Cli::parse_from(["x", "--backend", "gpu", "--adapter", "llvmpipe"]);
        assert_eq!(c.backend.backend, Backend::Gpu);
        assert_eq!(c.backend.adapter.as_deref(), Some("llvmpipe"));
        assert!(Cli::try_parse_from(["x", "--backend", "tpu"]).is_err());
    }

    #[test]
    fn cpu_backend_is_the_cpu_engine() {
        let args = BackendArgs {
            backend: Backend::Cpu,
            adapter: None,
        };
        let choice = choose_engine(&args, Some(1)).unwrap();
        assert_eq!(choice.engine.info().engine, "cpu");
        let bad = BackendArgs {
            backend: Backend::Cpu,
            adapter: Some("x".into()),
        };
        assert!(choose_engine(&bad, None).is_err());
    }

    #[test]
    fn unknown_adapter_name_is_an_error_naming_it() {
        for backend in [Backend::Auto, Backend::Gpu] {
            let args = BackendArgs {
                backend,
                adapter: Some("no-such-adapter-xyz".into()),
            };
            let e = choose_engine(&args, None).err().expect("no such adapter");
            assert!(
                e.to_string().contains("no-such-adapter-xyz") || e.to_string().contains("GPU"),
                "{e}"
            );
        }
    }
}
