//! `--backend auto|cpu|gpu` and `--adapter NAME`: the command line's side of
//! [`crate::engine`], which applies the `auto` rule and owns the threads.

use crate::engine::{self, EngineBuilder, Runtime};
use crate::error::Result;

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

impl From<Backend> for engine::Backend {
    fn from(b: Backend) -> Self {
        match b {
            Backend::Auto => engine::Backend::Auto,
            Backend::Cpu => engine::Backend::Cpu,
            Backend::Gpu => engine::Backend::Gpu,
        }
    }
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

/// The engine `args` ask for and the pool of `threads` (`None`: one per core) that every
/// stage of the run uses.
pub fn runtime(args: &BackendArgs, threads: Option<usize>) -> Result<Runtime> {
    if let Some(n) = threads {
        crate::limits::check_threads("--threads", n)?;
    }
    EngineBuilder::new()
        .backend(args.backend.into())
        .adapter(args.adapter.clone())
        .threads(threads)
        .build()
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
        let rt = runtime(&args, Some(1)).unwrap();
        assert_eq!(rt.engine().info().engine, "cpu");
        assert_eq!(rt.threads().count(), 1);
    }
}
