//! The viewer's tests, one binary: recordings, the renderer, the HTTP server and the page in
//! headless Chromium.

mod browser;
mod common;
mod recording;
mod render;
mod server;
