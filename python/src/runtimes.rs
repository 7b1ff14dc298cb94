//! One engine and pool per backend choice and Python thread, kept between calls: choosing the
//! engine in `auto` mode probes the GPU adapters (about 0.1 s), too slow to repeat for every
//! pair of a notebook loop. Per thread, so that two Python threads never share a pool and
//! correlate side by side.

use std::cell::RefCell;
use std::collections::HashMap;
use std::sync::Arc;
use tecpiv::cli::backend::{runtime, BackendArgs};
use tecpiv::engine::Runtime;

type Key = (String, Option<String>, Option<usize>);

thread_local! {
    static RUNTIMES: RefCell<HashMap<Key, Arc<Runtime>>> = RefCell::new(HashMap::new());
}

/// The runtime `tecpiv piv` would build for `backend` and `threads`, made once per thread.
pub fn cached(backend: &BackendArgs, threads: Option<usize>) -> tecpiv::Result<Arc<Runtime>> {
    let key = (
        format!("{:?}", backend.backend),
        backend.adapter.clone(),
        threads,
    );
    if let Some(rt) = RUNTIMES.with(|r| r.borrow().get(&key).cloned()) {
        return Ok(rt);
    }
    let rt = Arc::new(runtime(backend, threads)?);
    RUNTIMES.with(|r| r.borrow_mut().insert(key, rt.clone()));
    Ok(rt)
}
