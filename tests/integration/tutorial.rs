//! docs/tutorial.md runs as written: its `sh` blocks, in order, by bash in a scratch directory
//! that sees the shipped sand series at `tests/data/`, with this build's `tecpiv` first on the
//! PATH; the figures the page shows (`img/tutorial_*.png`) must be those the commands write.

use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The contents of every fenced block of `lang` in `markdown`, in order.
fn fenced_blocks(markdown: &str, lang: &str) -> Vec<String> {
    let open = format!("```{lang}");
    let (mut blocks, mut inside) = (Vec::<String>::new(), false);
    for line in markdown.lines() {
        if !inside && line.trim() == open {
            inside = true;
            blocks.push(String::new());
        } else if inside && line.trim() == "```" {
            inside = false;
        } else if inside {
            let block = blocks.last_mut().expect("opened");
            block.push_str(line);
            block.push('\n');
        }
    }
    assert!(!inside, "an unclosed {open} block");
    blocks
}

/// Every frame of a PNG or APNG, as RGB(A) bytes, with its size.
fn frames(path: &Path) -> Vec<(u32, u32, Vec<u8>)> {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .unwrap();
    let count = reader
        .info()
        .animation_control
        .map_or(1, |a| a.num_frames as usize);
    let mut out = Vec::new();
    for _ in 0..count {
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        buf.truncate(info.line_size * info.height as usize);
        out.push((info.width, info.height, buf));
    }
    out
}

/// The figures a markdown page shows from `img/`, named `tutorial_*.png`.
fn shown_figures(markdown: &str) -> Vec<String> {
    let mut names: Vec<String> = markdown
        .match_indices("](img/tutorial_")
        .map(|(at, _)| {
            let rest = &markdown[at + 2..];
            rest[..rest.find(')').unwrap()].to_string()
        })
        .collect();
    names.dedup();
    names
}

#[test]
fn tutorial_commands_run_and_write_the_committed_figures() {
    let page = std::fs::read_to_string(repo().join("docs/tutorial.md")).unwrap();
    let blocks = fenced_blocks(&page, "sh");
    assert!(blocks.len() >= 7, "{} sh blocks", blocks.len());
    let script = format!("set -euo pipefail\n{}", blocks.concat());
    for step in [
        "tecpiv init",
        "tecpiv run",
        "tecpiv render",
        "tecpiv animate",
    ] {
        assert!(script.contains(step), "the tutorial runs `{step}`");
    }
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("tests")).unwrap();
    std::os::unix::fs::symlink(repo().join("tests/data"), dir.path().join("tests/data")).unwrap();
    let bin = Path::new(env!("CARGO_BIN_EXE_tecpiv")).parent().unwrap();
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let out = std::process::Command::new("bash")
        .arg("-c")
        .arg(&script)
        .current_dir(dir.path())
        .env("PATH", path)
        .output()
        .expect("bash runs");
    assert!(
        out.status.success(),
        "the tutorial's commands failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let figures = shown_figures(&page);
    assert!(figures.len() >= 4, "{figures:?}");
    for name in &figures {
        let made = frames(&dir.path().join("docs").join(name));
        let committed = frames(&repo().join("docs").join(name));
        assert_eq!(made.len(), committed.len(), "{name}: frames");
        for (k, (a, b)) in made.iter().zip(&committed).enumerate() {
            assert_eq!((a.0, a.1), (b.0, b.1), "{name} frame {k}: size");
            // The same figure; a CPU with other vector units may round a few samples of
            // the correlation differently, which moves a colour or an arrow's edge by a
            // level or two at a few pixels, never more.
            let differ = a.2.iter().zip(&b.2).filter(|(x, y)| x != y).count();
            let far =
                a.2.iter()
                    .zip(&b.2)
                    .filter(|(x, y)| x.abs_diff(**y) > 2)
                    .count();
            assert!(
                differ * 1000 <= a.2.len() && far * 10_000 <= a.2.len(),
                "{name} frame {k}: {differ} bytes differ, {far} by more than 2 levels, of {}; \
                 run the tutorial's commands at the repository root to update docs/img/",
                a.2.len()
            );
        }
    }
}
