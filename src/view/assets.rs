//! The page: plain HTML, JavaScript and CSS compiled into the binary (no build step, nothing
//! fetched from elsewhere).

use super::Reply;

const PAGE: &str = include_str!("assets/index.html");
pub const SCRIPT: &str = include_str!("assets/app.js");
pub const STYLE: &str = include_str!("assets/app.css");

/// The page with the token in its asset links (every request must carry it).
pub fn page(token: &str) -> Reply {
    Reply::Bytes(
        PAGE.replace("{{TOKEN}}", token).into_bytes(),
        "text/html; charset=utf-8",
    )
}
