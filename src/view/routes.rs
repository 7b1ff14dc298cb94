//! Which call answers which request.

use super::{assets, results, setup, Reply, Request, View};
use std::sync::Arc;

pub fn route(view: &Arc<View>, req: &Request) -> Reply {
    let answer = match (req.method.as_str(), req.path.as_str()) {
        ("GET", "/") => Ok(assets::page(&view.token)),
        ("GET", "/app.js") => Ok(Reply::Bytes(
            assets::SCRIPT.into(),
            "text/javascript; charset=utf-8",
        )),
        ("GET", "/app.css") => Ok(Reply::Bytes(
            assets::STYLE.into(),
            "text/css; charset=utf-8",
        )),
        ("GET", "/api/project") => setup::project(view).map(Reply::Json).map_err(Reply::from),
        ("GET", "/api/frame") => setup::frame(view, req),
        ("POST", "/api/grid") => setup::grid(view, req),
        ("POST", "/api/try") => setup::try_pair(view, req),
        ("POST", "/api/advise") => setup::advise(view, req),
        ("POST", "/api/save") => setup::save(view, req),
        ("POST", "/api/run") => setup::run(view),
        ("GET", "/api/job") => job(view, req),
        ("GET", "/api/series") => results::describe(view),
        ("GET", "/api/render") => results::render(view, req),
        ("GET", "/api/value") => results::value(view, req),
        ("GET", "/api/profile") => results::profile(view, req),
        ("POST", "/api/export") => results::export(view, req),
        ("GET", "/api/file") => results::file(view, req),
        (method, path) => Err(Reply::Fail(404, format!("{method} {path}: no such call"))),
    };
    answer.unwrap_or_else(|e| e)
}

fn job(view: &View, req: &Request) -> Result<Reply, Reply> {
    let id: u64 = req.number("id")?;
    view.jobs
        .status(id)
        .map(Reply::Json)
        .ok_or_else(|| Reply::Fail(404, format!("job {id}: no such job")))
}
