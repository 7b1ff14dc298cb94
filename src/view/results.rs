//! The results view's calls: the series' steps and quantities, the figure of a step as
//! `tecpiv render` draws it, values under the cursor, profiles and export, all through the
//! commands' own argument parsers and functions.

use super::{paths, Reply, Request, View};
use crate::batch::Store;
use crate::cli::render::{
    render_figure, run_animate, run_profile, AnimateArgs, ProfileArgs, RenderArgs,
};
use crate::error::{Error, Result};
use crate::output::Series;
use crate::project::Project;
use serde_json::json;
use std::path::{Path, PathBuf};
use std::sync::Arc;

type Answer = std::result::Result<Reply, Reply>;

/// Parses `words` (a command line without the program) with the command's own clap arguments.
pub fn parse_args<A: clap::Args>(words: &[String]) -> Result<A> {
    #[derive(clap::Parser)]
    struct Line<A: clap::Args> {
        #[command(flatten)]
        args: A,
    }
    <Line<A> as clap::Parser>::try_parse_from(
        std::iter::once("tecpiv".to_string()).chain(words.iter().cloned()),
    )
    .map(|l| l.args)
    .map_err(|e| Error::Settings(format!("tecpiv {}: {e}", words.join(" "))))
}

fn series_path(project: &Project) -> PathBuf {
    Store::new(project).series_path()
}

/// The series file, read again only when it changed.
fn series(view: &View, project: &Project) -> Result<Arc<Series>> {
    let path = series_path(project);
    let modified = std::fs::metadata(&path)
        .and_then(|m| m.modified())
        .map_err(|e| Error::io(&path, e))?;
    let mut slot = view.series.lock().unwrap_or_else(|p| p.into_inner());
    if let Some((_, s)) = slot.as_ref().filter(|(t, _)| *t == modified) {
        return Ok(s.clone());
    }
    let mut s = crate::output::read_frames(&path)?;
    crate::render::name_pairs(&mut s);
    let s = Arc::new(s);
    *slot = Some((modified, s.clone()));
    Ok(s)
}

/// A quantity name as the page may send it: letters, digits and `_` (it names a file).
fn quantity_name(req: &Request) -> std::result::Result<String, Reply> {
    let q = req.param("show")?;
    if q.is_empty() || !q.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
        return Err(Reply::bad(format!("show={q}: not a quantity name")));
    }
    Ok(q.to_string())
}

/// The frame of the project whose name the series records for step `k` (`which` 0: frame A,
/// 1: frame B).
fn step_image(project: &Project, s: &Series, k: usize, which: usize) -> Result<PathBuf> {
    let recorded = s
        .pair_files
        .get(k)
        .map(|f| f[which].clone())
        .ok_or_else(|| Error::Settings(format!("series step {k}: no frames recorded")))?;
    let name = Path::new(&recorded).file_name().map(|n| n.to_os_string());
    project
        .frames
        .iter()
        .find(|f| f.file_name().map(|n| n.to_os_string()) == name)
        .cloned()
        .ok_or_else(|| {
            Error::Settings(format!(
                "series step {k}: frame {recorded} is not among the project's frames"
            ))
        })
}

/// `GET /api/series`: steps, their captions, frames, and the quantities a figure can show.
pub fn describe(view: &View) -> Answer {
    let project = view.project()?;
    let s = series(view, &project)?;
    let first = s
        .fields
        .first()
        .ok_or_else(|| Reply::bad("the series file holds no steps"))?;
    let mut quantities = crate::render::sample::available(first);
    for d in crate::derivatives::NAMES {
        if !quantities.iter().any(|q| q == d) {
            quantities.push(d.to_string());
        }
    }
    let mut named = (*s).clone();
    let captions = crate::render::name_pairs(&mut named);
    Ok(Reply::Json(json!({
        "steps": s.fields.len(),
        "captions": captions,
        "pair_files": s.pair_files,
        "quantities": quantities,
        "image": [first.grid.image_width, first.grid.image_height],
    })))
}

/// The words of `tecpiv render` for step `k` of the page's request, written to `out`.
fn render_words(
    project: &Project,
    s: &Series,
    req: &Request,
    out: &Path,
) -> std::result::Result<Vec<String>, Reply> {
    let k: usize = req.number("frame")?;
    let show = quantity_name(req)?;
    let which = match req.query.get("over").map(String::as_str) {
        Some("b") => 1,
        Some("a") | None => 0,
        Some(o) => return Err(Reply::bad(format!("over={o}: a or b"))),
    };
    let vectors_of = req
        .query
        .get("vectors_of")
        .map_or("increment", String::as_str);
    let image = step_image(project, s, k, which)?;
    Ok([
        "--frame".into(),
        k.to_string(),
        "--show".into(),
        show,
        "--vectors-of".into(),
        vectors_of.to_string(),
        "--image".into(),
        image.display().to_string(),
        "-o".into(),
        out.display().to_string(),
        series_path(project).display().to_string(),
    ]
    .into())
}

/// The folder of the page's figures inside the project's output directory.
fn scratch(view: &View, project: &Project, name: &str) -> Result<PathBuf> {
    let dir = paths::writable_inside(&view.root, &project.output.directory.join("view"))?;
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    Ok(dir.join(name))
}

/// A path inside the project folder as the page names it back in `/api/file`.
fn relative(view: &View, path: &Path) -> String {
    path.strip_prefix(&view.root)
        .unwrap_or(path)
        .display()
        .to_string()
}

/// `GET /api/render?frame=K&show=Q[&vectors_of=V][&over=a|b]`: the figure `tecpiv render
/// SERIES --frame K --show Q --vectors-of V --image FRAME` writes, and where its plot lies.
pub fn render(view: &View, req: &Request) -> Answer {
    let project = view.project()?;
    let s = series(view, &project)?;
    let stem = format!(
        "render_{}_{}_{}_{}.png",
        req.param("frame")?,
        quantity_name(req)?,
        req.query
            .get("vectors_of")
            .map_or("increment", String::as_str),
        req.query.get("over").map_or("a", String::as_str)
    );
    if !stem
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || "_.".contains(c))
    {
        return Err(Reply::bad(format!("{stem}: unexpected characters")));
    }
    let out = scratch(view, &project, &stem)?;
    let words = render_words(&project, &s, req, &out)?;
    let fig = render_figure(&parse_args::<RenderArgs>(&words)?)?;
    let p = fig.plot;
    Ok(Reply::Json(json!({
        "file": relative(view, &out),
        "command": format!("tecpiv render {}", words.join(" ")),
        "width": fig.canvas.width(), "height": fig.canvas.height(),
        "plot": {"x": p.x, "y": p.y, "w": p.w, "h": p.h},
        "limits": [fig.map.lo, fig.map.hi],
        "quantity": fig.quantity.name, "units": fig.quantity.units,
    })))
}

/// `GET /api/value?frame=K&show=Q&x=X&y=Y`: the quantity at image pixel (X, Y), interpolated
/// as the figure's colours are, with the increment there.
pub fn value(view: &View, req: &Request) -> Answer {
    let project = view.project()?;
    let s = series(view, &project)?;
    let k: usize = req.number("frame")?;
    let (x, y): (f64, f64) = (req.number("x")?, req.number("y")?);
    let mut field = s.fields.get(k).cloned().ok_or_else(|| {
        Reply::bad(format!(
            "frame {k}: the series has {} steps",
            s.fields.len()
        ))
    })?;
    let show = quantity_name(req)?;
    crate::cli::render::ensure_derivatives(&mut field, std::slice::from_ref(&show), None)?;
    let at = |name: &str| -> Result<(Option<f64>, String)> {
        let q = crate::render::sample::quantity(&field, name)?;
        let value = crate::render::sample::Sampler::new(&field.grid, &q.values).at(x, y);
        Ok((value, q.units))
    };
    let ((value, units), (u, _), (v, _)) = (at(&show)?, at("u")?, at("v")?);
    Ok(Reply::Json(json!({
        "x": x, "y": y, "show": show, "value": value, "units": units,
        "u": u, "v": v, "length_unit": field.length_unit(),
    })))
}

/// `GET /api/profile?frame=K&show=Q1,Q2&from=X,Y&to=X,Y`: `tecpiv profile`'s plot and CSV.
pub fn profile(view: &View, req: &Request) -> Answer {
    let project = view.project()?;
    let png = scratch(view, &project, "profile.png")?;
    let csv = png.with_extension("csv");
    let words: Vec<String> = vec![
        series_path(&project).display().to_string(),
        "--frame".into(),
        req.param("frame")?.into(),
        "--show".into(),
        req.param("show")?.into(),
        "--from".into(),
        req.param("from")?.into(),
        "--to".into(),
        req.param("to")?.into(),
        "-o".into(),
        png.display().to_string(),
        "--csv".into(),
        csv.display().to_string(),
    ];
    run_profile(&parse_args::<ProfileArgs>(&words)?)?;
    let text = std::fs::read_to_string(&csv).map_err(|e| Error::io(&csv, e))?;
    Ok(Reply::Json(json!({
        "png": relative(view, &png), "csv": relative(view, &csv), "text": text,
        "command": format!("tecpiv profile {}", words.join(" ")),
    })))
}

/// `POST /api/export?frame=K&show=Q[&vectors_of=V][&over=a|b]`: the figure of step K and
/// the animation of the whole series into the output's `figures/`, as `tecpiv render` and
/// `tecpiv animate` write them.
pub fn export(view: &View, req: &Request) -> Answer {
    let project = view.project()?;
    let s = series(view, &project)?;
    let show = quantity_name(req)?;
    let k: usize = req.number("frame")?;
    let dir = paths::writable_inside(&view.root, &project.output.directory.join("figures"))?;
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let figure = dir.join(format!("frame_{k}_{show}.png"));
    render_figure(&parse_args::<RenderArgs>(&render_words(
        &project, &s, req, &figure,
    )?)?)?;
    let animation = dir.join(format!("{show}.png"));
    let which = usize::from(req.query.get("over").is_some_and(|o| o == "b"));
    let mut words = vec![
        series_path(&project).display().to_string(),
        "--show".into(),
        show,
        "--vectors-of".into(),
        req.query
            .get("vectors_of")
            .map_or("increment", String::as_str)
            .to_string(),
        "-o".into(),
        animation.display().to_string(),
    ];
    for step in 0..s.fields.len() {
        words.push("--image".into());
        words.push(step_image(&project, &s, step, which)?.display().to_string());
    }
    run_animate(&parse_args::<AnimateArgs>(&words)?)?;
    Ok(Reply::Json(json!({
        "files": [relative(view, &figure), relative(view, &animation)],
    })))
}

/// `GET /api/file?path=P`: a file inside the project folder (figures, profiles, results).
pub fn file(view: &View, req: &Request) -> Answer {
    let path = paths::existing_inside(&view.root, req.param("path")?)?;
    let kind = match path.extension().and_then(|e| e.to_str()) {
        Some("png" | "apng") => "image/png",
        Some("csv") => "text/csv; charset=utf-8",
        Some("toml" | "txt" | "json") => "text/plain; charset=utf-8",
        _ => "application/octet-stream",
    };
    let bytes = std::fs::read(&path).map_err(|e| Error::io(&path, e))?;
    Ok(Reply::Bytes(bytes, kind))
}
