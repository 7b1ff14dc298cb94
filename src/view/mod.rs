//! `tecpiv view`: a page on 127.0.0.1 to set a series up (frames, masks, followed region,
//! grid, advice, a trial pair, save, run) and to look at its results (the figures of
//! `tecpiv render`, profiles, values under the cursor, export).
//!
//! Every number the page shows comes from the library calls the commands make: the project is
//! checked by [`Project::parse`], figures are drawn by [`crate::cli::render::render_figure`],
//! the batch is [`crate::cli::run::run`]. The page itself only draws overlays and sends
//! coordinates. Only loopback is bound, every request must carry the random token of the
//! printed address, and files are read and written inside the project's folder only.

mod assets;
mod edits;
mod jobs;
mod paths;
mod results;
mod routes;
mod server;
mod setup;

pub use server::{Reply, Request};

use crate::cli::backend::BackendArgs;
use crate::engine::Runtime;
use crate::error::{Error, Result};
use crate::output::Series;
use crate::project::Project;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::SystemTime;

/// How the page's work is computed: the engine options of `tecpiv run`.
#[derive(Clone, Debug)]
pub struct Compute {
    pub backend: BackendArgs,
    pub threads: Option<usize>,
}

/// What the server knows between requests.
pub struct View {
    /// The project file, absolute.
    pub project_path: PathBuf,
    /// Its folder, canonical: nothing outside it is read by name or written.
    pub root: PathBuf,
    token: String,
    compute: Compute,
    /// Made on first use (a GPU adapter takes a moment) and shared by advice and trials.
    runtime: Mutex<Option<Arc<Runtime>>>,
    jobs: jobs::Jobs,
    /// The series file last read, with its modification time.
    series: Mutex<Option<(SystemTime, Arc<Series>)>>,
}

impl View {
    /// Checks the project file and prepares the server's state; `token` guards every request.
    pub fn new(project: &Path, compute: Compute, token: String) -> Result<View> {
        let project_path = std::fs::canonicalize(project).map_err(|e| Error::io(project, e))?;
        Project::load(&project_path)?;
        let root = project_path
            .parent()
            .ok_or_else(|| Error::Settings(format!("{}: no parent folder", project.display())))?
            .to_path_buf();
        Ok(View {
            project_path,
            root,
            token,
            compute,
            runtime: Mutex::new(None),
            jobs: jobs::Jobs::default(),
            series: Mutex::new(None),
        })
    }

    /// The project as saved on disk now.
    fn project(&self) -> Result<Project> {
        Project::load(&self.project_path)
    }

    fn runtime(&self) -> Result<Arc<Runtime>> {
        let mut slot = self.runtime.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(rt) = slot.as_ref() {
            return Ok(rt.clone());
        }
        let rt = Arc::new(crate::cli::backend::runtime(
            &self.compute.backend,
            self.compute.threads,
        )?);
        *slot = Some(rt.clone());
        Ok(rt)
    }
}

/// A token of 128 random bits in hex, from the operating system's generator.
pub fn random_token() -> Result<String> {
    use std::io::Read;
    let mut bytes = [0u8; 16];
    let path = Path::new("/dev/urandom");
    std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut bytes))
        .map_err(|e| Error::io(path, e))?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

/// Binds 127.0.0.1:`port` (0: any free port) and serves `view` until the process ends; `ready`
/// gets the page's address, token included, once the socket listens.
pub fn serve(view: View, port: u16, ready: impl FnOnce(&str)) -> Result<()> {
    let server = tiny_http::Server::http(("127.0.0.1", port)).map_err(|e| {
        Error::Settings(format!(
            "tecpiv view: cannot listen on 127.0.0.1:{port}: {e}"
        ))
    })?;
    let port = server
        .server_addr()
        .to_ip()
        .map(|a| a.port())
        .unwrap_or(port);
    ready(&format!("http://127.0.0.1:{port}/?token={}", view.token));
    server::run(server, Arc::new(view));
    Ok(())
}
