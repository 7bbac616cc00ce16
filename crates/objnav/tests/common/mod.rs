//! What the binary's end-to-end tests share (`cli.rs`, `sweep.rs`).
#![allow(clippy::unwrap_used, reason = "a failed setup is a failed test")]

use std::process::{Command, Output};

/// Runs the `objnav` binary with `args`, on the shipped data, without a backtrace.
pub(crate) fn objnav(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_objnav"))
        .args(args)
        .env("RUST_BACKTRACE", "0")
        .env_remove("OBJNAV_DATA_DIR")
        .output()
        .unwrap()
}

/// A command's standard error as text.
pub(crate) fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}
