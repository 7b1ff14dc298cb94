//! `tecpiv view` from the outside: its security (token, project folder, loopback) over plain
//! HTTP, and the page in a headless chromium over WebDriver — polygons clicked on a real frame
//! saved as those image coordinates at two zoom levels, a series run from the page equal to
//! `tecpiv run`'s, and the figure shown at a slider position equal to `tecpiv render`'s.
//!
//! Set `TECPIV_VIEW_SCREENSHOTS=DIR` to keep screenshots of both views in DIR (docs/img has
//! them).

mod http;
mod webdriver;

use crate::bin;
use http::request;
use serde_json::json;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use tecpiv::project::{FollowRegion, Project};

const SAND: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/sand_series");

/// A project folder with the first `frames` sand frames in `frames/` and a commented project.
fn project_dir(frames: usize) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let root = std::fs::canonicalize(dir.path()).unwrap().join("sand");
    std::fs::create_dir_all(root.join("frames")).unwrap();
    for k in 0..frames {
        let name = format!("Fuerteventura_{k:06}.jpeg");
        std::fs::copy(Path::new(SAND).join(&name), root.join("frames").join(&name)).unwrap();
    }
    let project = root.join("tecpiv.toml");
    std::fs::write(&project, PROJECT).unwrap();
    (dir, project)
}

const PROJECT: &str = "# Sand ripples, a time lapse\n\
dt = 1.0 # s between frames\n\n\
[images]\nglob = \"frames/*.jpeg\"\n\n\
[piv]\nwindow = 64   # px\nstep = 32\n\n\
# a loose median test\n[[filters]]\nfilter = \"normalised_median\"\nthreshold = 3.0\n\n\
[output]\ndirectory = \"results\"\nformat = \"netcdf\"\nseries = true\ncumulative = true\n";

/// A running `tecpiv view`, stopped when dropped.
struct Server {
    child: Child,
    /// Its standard output, open while it runs (it prints more after the address).
    _stdout: BufReader<std::process::ChildStdout>,
    url: String,
    addr: String,
    token: String,
}

impl Server {
    fn start(project: &Path) -> Server {
        let mut child = Command::new(env!("CARGO_BIN_EXE_tecpiv"))
            .args([
                "view",
                project.to_str().unwrap(),
                "--backend",
                "cpu",
                "--threads",
                "2",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("start tecpiv view");
        let mut line = String::new();
        let mut stdout = BufReader::new(child.stdout.take().unwrap());
        stdout.read_line(&mut line).unwrap();
        let url = line
            .split_whitespace()
            .find(|w| w.starts_with("http://"))
            .unwrap_or_else(|| panic!("no address in '{line}'"))
            .to_string();
        let rest = url.strip_prefix("http://").unwrap();
        let addr = rest[..rest.find('/').unwrap()].to_string();
        let token = url.split("token=").nth(1).unwrap().to_string();
        Server {
            child,
            _stdout: stdout,
            url,
            addr,
            token,
        }
    }

    fn get(&self, target: &str) -> http::Response {
        request(&self.addr, "GET", target, b"").unwrap()
    }

    fn port(&self) -> u16 {
        self.addr.rsplit(':').next().unwrap().parse().unwrap()
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

#[test]
fn requests_need_the_token_stay_in_the_folder_and_reach_loopback_only() {
    let (_dir, project) = project_dir(2);
    let root = project.parent().unwrap();
    std::fs::write(
        root.parent().unwrap().join("secret.txt"),
        "not for the page",
    )
    .unwrap();
    let s = Server::start(&project);
    assert!(s.url.starts_with("http://127.0.0.1:"), "{}", s.url);
    assert!(s.token.len() >= 32, "{}", s.token);

    let t = &s.token;
    for target in [
        "/",
        "/api/project",
        "/api/file?path=tecpiv.toml",
        "/?token=",
        "/?token=0123",
    ] {
        let r = s.get(target);
        assert_eq!(r.status, 403, "{target}: {}", r.text());
    }
    let wrong: String = t.chars().rev().collect();
    assert_eq!(s.get(&format!("/api/project?token={wrong}")).status, 403);
    let page = s.get(&format!("/?token={t}"));
    assert_eq!(page.status, 200);
    assert!(page.text().contains(&format!("app.js?token={t}")));
    assert_eq!(
        s.get(&format!("/api/file?token={t}&path=tecpiv.toml"))
            .text(),
        PROJECT
    );

    for path in [
        "../secret.txt",
        "%2E%2E/secret.txt",
        "/etc/passwd",
        "frames/../../secret.txt",
    ] {
        let r = s.get(&format!("/api/file?token={t}&path={path}"));
        assert_eq!(r.status, 400, "{path}: {}", r.text());
        assert!(
            r.text().contains("outside the project folder"),
            "{path}: {}",
            r.text()
        );
    }
    std::os::unix::fs::symlink(
        root.parent().unwrap().join("secret.txt"),
        root.join("link.txt"),
    )
    .unwrap();
    assert_eq!(
        s.get(&format!("/api/file?token={t}&path=link.txt")).status,
        400
    );

    // A bad edit is refused with its reason and leaves the file as it was.
    let r = request(
        &s.addr,
        "POST",
        &format!("/api/save?token={t}"),
        br#"{"window": 0}"#,
    )
    .unwrap();
    assert_eq!(r.status, 400, "{}", r.text());
    assert!(
        r.json()["error"].as_str().unwrap().contains("window"),
        "{}",
        r.text()
    );
    let r = request(
        &s.addr,
        "POST",
        &format!("/api/save?token={t}"),
        b"{not json",
    )
    .unwrap();
    assert_eq!(r.status, 400);
    assert_eq!(std::fs::read_to_string(&project).unwrap(), PROJECT);

    // Bound to 127.0.0.1 alone: another loopback address and the machine's own address find
    // nothing there.
    let port = s.port();
    assert!(
        std::net::TcpStream::connect(("127.0.0.2", port)).is_err(),
        "answers on 127.0.0.2"
    );
    let own = std::net::UdpSocket::bind("0.0.0.0:0")
        .and_then(|u| u.connect("192.0.2.1:9").map(|_| u))
        .and_then(|u| u.local_addr())
        .map(|a| a.ip())
        .ok()
        .filter(|ip| !ip.is_loopback() && !ip.is_unspecified());
    if let Some(ip) = own {
        assert!(
            std::net::TcpStream::connect((ip, port)).is_err(),
            "answers on {ip}"
        );
    }
}

/// The overlay's top-left corner in the viewport.
fn overlay_origin(b: &webdriver::Browser) -> (f64, f64) {
    let r = b.script(
        "const r = document.getElementById('overlay').getBoundingClientRect(); return [r.left, r.top];",
        json!([]),
    );
    (r[0].as_f64().unwrap(), r[1].as_f64().unwrap())
}

/// Clicks the viewport points at `offsets` from the overlay's corner and returns their image
/// coordinates at `zoom` (pixel centres at whole numbers).
fn click_points(b: &webdriver::Browser, offsets: &[(i64, i64)], zoom: f64) -> Vec<(f64, f64)> {
    let (left, top) = overlay_origin(b);
    offsets
        .iter()
        .map(|&(dx, dy)| {
            let (x, y) = (
                (left + dx as f64).round() as i64,
                (top + dy as f64).round() as i64,
            );
            b.click_at(x, y);
            (
                (x as f64 - left) / zoom - 0.5,
                (y as f64 - top) / zoom - 0.5,
            )
        })
        .collect()
}

fn frame_shown(b: &webdriver::Browser, k: usize) {
    b.wait_for(
        &format!("const f = document.getElementById('frame'); return f.dataset.frame === '{k}' && f.complete;"),
        20,
        "frame shown",
    );
}

#[test]
fn polygons_clicked_on_a_frame_are_saved_in_image_pixels_at_two_zooms() {
    let Some(b) = webdriver::browser() else {
        return;
    };
    let (_dir, project) = project_dir(3);
    let s = Server::start(&project);
    b.goto(&s.url);
    frame_shown(&b, 0);

    b.click("#tool-mask");
    let mask = click_points(&b, &[(40, 30), (300, 45), (260, 200), (70, 170)], 1.0);
    b.click("#finish");
    b.click("#zoom-in");
    b.wait_for(
        "return document.getElementById('zoom').textContent === '200 %'",
        5,
        "zoom 2",
    );
    b.click("#tool-roi-rect");
    let roi = click_points(&b, &[(101, 81), (843, 513)], 2.0);
    b.click("#save");
    b.wait_for(
        "return document.getElementById('status').textContent.startsWith('saved')",
        20,
        "saved",
    );

    let saved = Project::load(&project).unwrap();
    let polygon = saved
        .mask
        .as_ref()
        .and_then(|m| m.polygon.as_ref())
        .expect("a mask polygon");
    assert_eq!(polygon.vertices(), mask.as_slice());
    let [(ax, ay), (bx, by)] = [roi[0], roi[1]];
    assert_eq!(saved.roi, Some(FollowRegion::Rectangle([ax, ay, bx, by])));
    // At 200 % a screen pixel is half an image pixel.
    assert_eq!((roi[1].0 - roi[0].0, roi[1].1 - roi[0].1), (371.0, 216.0));
    let text = std::fs::read_to_string(&project).unwrap();
    for line in PROJECT.lines().filter(|l| !l.is_empty()) {
        assert!(
            text.contains(line),
            "`{line}` lost from the saved file:\n{text}"
        );
    }

    // Moving a vertex with the mouse moves the saved one.
    b.click("#tool-edit");
    b.click("#zoom-out");
    b.wait_for(
        "return document.getElementById('zoom').textContent === '100 %'",
        5,
        "zoom 1",
    );
    let (left, top) = overlay_origin(&b);
    let (x0, y0) = ((left + 40.0) as i64, (top + 30.0) as i64);
    let grabbed = b.script(
        "const [x, y, tx, ty] = arguments; const h = document.elementFromPoint(x, y);\
         const at = (t, cx, cy) => h.dispatchEvent(new MouseEvent(t, {clientX: cx, clientY: cy, bubbles: true}));\
         at('mousedown', x, y);         for (const t of ['mousemove', 'mouseup']) document.dispatchEvent(new MouseEvent(t, {clientX: tx, clientY: ty, bubbles: true}));\
         return [h.tagName, h.getAttribute('class') || '', h.dataset.shape || '', h.dataset.index || ''];",
        json!([x0, y0, x0 + 12, y0 + 7]),
    );
    assert_eq!(
        grabbed,
        json!(["circle", "handle", "mask", "0"]),
        "the pointer is not on the mask's first vertex"
    );
    b.script(
        "document.getElementById('status').textContent = '';",
        json!([]),
    );
    b.click("#save");
    b.wait_for(
        "return document.getElementById('status').textContent.startsWith('saved')",
        20,
        "saved again",
    );
    let moved = Project::load(&project)
        .unwrap()
        .mask
        .unwrap()
        .polygon
        .unwrap();
    let want = ((x0 + 12) as f64 - left - 0.5, (y0 + 7) as f64 - top - 0.5);
    assert_eq!(moved.vertices()[0], want);
    assert_eq!(&moved.vertices()[1..], &mask[1..]);
    if let Ok(dir) = std::env::var("TECPIV_VIEW_SCREENSHOTS") {
        b.click("#try");
        b.wait_for(
            "return document.getElementById('status').textContent.includes('valid of')",
            30,
            "trial",
        );
        std::fs::write(Path::new(&dir).join("view_setup.png"), b.screenshot()).unwrap();
    }
}

/// The bytes of the figure the page shows, fetched as the browser has it.
fn shown_figure(b: &webdriver::Browser) -> Vec<u8> {
    let v = b.script_async(
        "const done = arguments[arguments.length - 1];\
         fetch(document.getElementById('figure').src).then(r => r.arrayBuffer()).then(a => {\
           const bytes = new Uint8Array(a); let s = '';\
           for (let i = 0; i < bytes.length; i++) s += String.fromCharCode(bytes[i]);\
           done(btoa(s)); });",
        json!([]),
    );
    http::base64(v.as_str().unwrap())
}

fn pixels(png: &[u8]) -> (u32, u32, Vec<u8>) {
    let mut reader = png::Decoder::new(std::io::Cursor::new(png))
        .read_info()
        .unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    buf.truncate(info.line_size * info.height as usize);
    (info.width, info.height, buf)
}

fn same_fields(a: &Path, b: &Path) {
    let (fa, fb) = (
        tecpiv::output::read_fields(a).unwrap(),
        tecpiv::output::read_fields(b).unwrap(),
    );
    assert_eq!(fa.len(), fb.len(), "{}", a.display());
    for (x, y) in fa.iter().zip(&fb) {
        assert_eq!(x.grid, y.grid, "{}", a.display());
        let bits = |v: &[f32]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&x.u), bits(&y.u), "{}", a.display());
        assert_eq!(bits(&x.v), bits(&y.v), "{}", a.display());
        assert_eq!(x.status, y.status, "{}", a.display());
        assert_eq!(x.extra.len(), y.extra.len(), "{}", a.display());
        for (e, f) in x.extra.iter().zip(&y.extra) {
            assert_eq!(
                (&e.name, bits(&e.values)),
                (&f.name, bits(&f.values)),
                "{}",
                a.display()
            );
        }
    }
}

fn names(dir: &Path) -> Vec<String> {
    let mut n: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with('.'))
        .collect();
    n.sort();
    n
}

#[test]
fn a_series_run_from_the_page_equals_tecpiv_run_and_its_figures_tecpiv_render() {
    let Some(b) = webdriver::browser() else {
        return;
    };
    let (_dir, project) = project_dir(5);
    let (_other, reference) = project_dir(5);
    bin::tecpiv_ok(&[
        "run",
        reference.to_str().unwrap(),
        "--backend",
        "cpu",
        "--threads",
        "2",
        "-q",
    ]);

    let s = Server::start(&project);
    b.goto(&s.url);
    frame_shown(&b, 0);
    b.click("#run");
    b.wait_for(
        "return document.getElementById('run-state').dataset.done === '1'",
        60,
        "the run",
    );
    let (ours, theirs) = (
        project.parent().unwrap().join("results"),
        reference.parent().unwrap().join("results"),
    );
    assert_eq!(names(&ours.join("pairs")), names(&theirs.join("pairs")));
    let pairs = names(&ours.join("pairs"))
        .into_iter()
        .filter(|n| n.ends_with(".nc"))
        .count();
    assert_eq!(pairs, 4, "four pairs of five frames");
    for name in names(&ours.join("pairs"))
        .iter()
        .filter(|n| n.ends_with(".nc"))
    {
        same_fields(
            &ours.join("pairs").join(name),
            &theirs.join("pairs").join(name),
        );
    }
    same_fields(&ours.join("series.nc"), &theirs.join("series.nc"));

    // The slider moved by the mouse, then by the keyboard: each figure is `tecpiv render`'s.
    b.wait_for(
        "const f = document.getElementById('figure'); return f.dataset.frame === '0' && f.complete",
        30,
        "figure 0",
    );
    b.click("#slider");
    let first = b
        .script(
            "return Number(document.getElementById('slider').value)",
            json!([]),
        )
        .as_u64()
        .unwrap() as usize;
    // Then arrow left, or right from the first step.
    let (key, second) = if first > 0 {
        ("\u{E012}", first - 1)
    } else {
        ("\u{E014}", 1)
    };
    for k in [first, second] {
        if k == second {
            b.press(key);
            let at = b.script("return document.getElementById('slider').value", json!([]));
            assert_eq!(at, json!(k.to_string()));
        }
        b.wait_for(
            &format!(
                "const f = document.getElementById('figure'); \
                 return f.dataset.frame === '{k}' && f.complete"
            ),
            30,
            "the figure of the slider's step",
        );
        let shown = shown_figure(&b);
        let expected = project.parent().unwrap().join(format!("expected_{k}.png"));
        let frame = project
            .parent()
            .unwrap()
            .join(format!("frames/Fuerteventura_{k:06}.jpeg"));
        bin::tecpiv_ok(&[
            "render",
            ours.join("series.nc").to_str().unwrap(),
            "--frame",
            &k.to_string(),
            "--show",
            "mag",
            "--image",
            frame.to_str().unwrap(),
            "-o",
            expected.to_str().unwrap(),
        ]);
        let (want, got) = (pixels(&std::fs::read(&expected).unwrap()), pixels(&shown));
        assert_eq!((got.0, got.1), (want.0, want.1), "figure size at step {k}");
        assert!(
            got.2 == want.2,
            "the page's figure of step {k} differs from tecpiv render's"
        );
    }

    // Values under the cursor and a profile come back from the series.
    b.script(
        "const f = document.getElementById('figure'); const r = f.getBoundingClientRect();\
         f.dispatchEvent(new MouseEvent('mousemove', {clientX: r.left + r.width / 2, clientY: r.top + r.height / 2}));",
        json!([]),
    );
    b.wait_for(
        "return document.getElementById('hover').textContent.includes('mag')",
        10,
        "hover values",
    );
    if let Ok(dir) = std::env::var("TECPIV_VIEW_SCREENSHOTS") {
        std::fs::write(Path::new(&dir).join("view_results.png"), b.screenshot()).unwrap();
    }
}
