//! Every command the README and `docs/` show runs as written.
//!
//! The rules, which `docs/ARCHITECTURE.md` ("Documentation") states for writers of docs:
//! - A fenced block tagged `sh` is run with bash (`set -euo pipefail`), in order with the other
//!   `sh` blocks of its document, in one scratch folder per document (state carries from
//!   block to block, as in a notebook). `objnav` is the binary this test was built with;
//!   `cargo run [--release] -p objnav -- ARGS` runs it too, and the other cargo commands
//!   (`cargo test`, `cargo bench`, …) are left to `.ci/run`, which runs them. `configs/`,
//!   `results/` and `scripts/` are the repository's (read them, never write into them).
//! - A block tagged `sh no_run` holds study-scale commands (hours of work): each `objnav`
//!   line in it is checked, not run. `objnav train` lines (other than `--resume`) resolve
//!   their whole configuration with `--print-config`; the others are parsed with `--help`
//!   appended, which checks every flag and value. Lines that are not `objnav` commands are
//!   left to `.ci/run`.
//! - An inline code span that is a whole command (starts with `objnav `, and has no
//!   placeholder: no `[`, `<`, `|`, `…`, `...` or all-capitals word) is checked like a `no_run`
//!   line. Spans with placeholders show a command's shape, as `--help` does.
#![allow(clippy::unwrap_used, reason = "a failed setup is a failed test")]

use std::fmt::Write as _;
use std::os::unix::fs::{PermissionsExt, symlink};
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_objnav");

/// The repository's root.
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .and_then(Path::parent)
        .unwrap()
        .to_path_buf()
}

/// The documents whose commands are checked: the README and every file of `docs/`.
fn documents() -> Vec<PathBuf> {
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root().join("docs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    docs.sort();
    docs.insert(0, root().join("README.md"));
    docs
}

/// How a fenced block's commands are checked.
#[derive(Debug, PartialEq)]
enum Mode {
    Run,
    Check,
}

#[derive(Debug)]
struct Block {
    /// 1-based line of the opening fence.
    line: usize,
    mode: Mode,
    text: String,
}

/// The `sh` blocks of a markdown text, and its inline code spans outside fences with their
/// lines.
fn parse(markdown: &str) -> (Vec<Block>, Vec<(usize, String)>) {
    let mut blocks = Vec::new();
    let mut spans = Vec::new();
    let mut open: Option<(usize, Option<Mode>, String)> = None;
    for (i, line) in markdown.lines().enumerate() {
        let trimmed = line.trim_start();
        if let Some(info) = trimmed.strip_prefix("```") {
            match open.take() {
                Some((start, mode, text)) => {
                    if let Some(mode) = mode {
                        blocks.push(Block {
                            line: start,
                            mode,
                            text,
                        });
                    }
                }
                None => {
                    let words: Vec<&str> = info.split_whitespace().collect();
                    let mode = match words.as_slice() {
                        ["sh"] | ["bash"] => Some(Mode::Run),
                        ["sh", "no_run"] | ["bash", "no_run"] => Some(Mode::Check),
                        _ => None,
                    };
                    open = Some((i + 1, mode, String::new()));
                }
            }
            continue;
        }
        if let Some((_, _, text)) = open.as_mut() {
            text.push_str(line);
            text.push('\n');
            continue;
        }
        for (k, part) in line.split('`').enumerate() {
            if k % 2 == 1 && part.starts_with("objnav ") {
                spans.push((i + 1, part.to_owned()));
            }
        }
    }
    assert!(open.is_none(), "a fence is not closed");
    (blocks, spans)
}

/// Whether an inline span is a whole command rather than the shape of one.
fn is_whole_command(span: &str) -> bool {
    let placeholder = |w: &str| {
        let letters: Vec<char> = w.chars().filter(|c| c.is_alphabetic()).collect();
        !letters.is_empty() && letters.iter().all(|c| c.is_uppercase())
    };
    !span.contains(['[', '<', '|', '…'])
        && !span.contains("...")
        && !span.split(' ').any(placeholder)
}

/// The arguments of a `no_run` line or span that invokes objnav, without the program name and
/// the trailing comment; `None` for other lines.
fn objnav_args(line: &str) -> Option<Vec<String>> {
    let line = match line.find(" #") {
        Some(k) => &line[..k],
        None => line,
    };
    let words: Vec<&str> = line.split_whitespace().collect();
    let args = match words.as_slice() {
        ["objnav", rest @ ..] => rest,
        ["cargo", "run", rest @ ..] => {
            let dash = rest.iter().position(|w| *w == "--")?;
            assert!(
                rest[..dash].windows(2).any(|w| w == ["-p", "objnav"]),
                "`{line}` runs another package"
            );
            &rest[dash + 1..]
        }
        _ => return None,
    };
    assert!(
        !line.contains(['$', '>', '<', '"', '\'', ';', '&']),
        "`{line}`: a checked line is a plain command, without shell syntax"
    );
    Some(args.iter().map(|w| (*w).to_owned()).collect())
}

/// Runs the binary on `args` so that it parses them and does nothing else; the error, if any.
fn check(args: &[String]) -> Option<String> {
    let train = args.first().is_some_and(|a| a == "train") && !args.iter().any(|a| a == "--resume");
    let extra = if train { "--print-config" } else { "--help" };
    let given = args.iter().any(|a| a == extra);
    let out = Command::new(BIN)
        .args(args)
        .args((!given).then_some(extra))
        .current_dir(root())
        .env("RUST_BACKTRACE", "0")
        .output()
        .unwrap();
    (!out.status.success()).then(|| {
        format!(
            "`objnav {}` (checked with {extra}) exit {}: {}",
            args.join(" "),
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        )
    })
}

/// A folder on `PATH` whose `objnav` is this test's binary and whose `cargo` runs
/// `cargo run -p objnav -- …` with it and leaves the other cargo commands to `.ci/run`.
fn shims(dir: &Path) -> PathBuf {
    let bin = dir.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    symlink(BIN, bin.join("objnav")).unwrap();
    let cargo = bin.join("cargo");
    std::fs::write(
        &cargo,
        r#"#!/usr/bin/env bash
# doc_commands.rs: `cargo run ... -p objnav -- ARGS` runs this test's objnav binary.
if [ "${1:-}" = run ]; then
    args=("$@")
    for i in "${!args[@]}"; do
        if [ "${args[$i]}" = -- ]; then
            case " ${args[*]:0:$i} " in
                *" -p objnav "*) exec objnav "${args[@]:$((i + 1))}" ;;
            esac
        fi
    done
    echo "doc test: cargo run of something other than -p objnav -- ...: cargo $*" >&2
    exit 1
fi
case "${1:-}" in
    test | bench | build | clippy | fmt | doc | install)
        echo "doc test: left to .ci/run: cargo $*" >&2
        exit 0 ;;
esac
echo "doc test: an unexpected cargo command: cargo $*" >&2
exit 1
"#,
    )
    .unwrap();
    std::fs::set_permissions(&cargo, std::fs::Permissions::from_mode(0o755)).unwrap();
    bin
}

/// Runs one document's `sh` blocks in order in `scratch`; the failures.
fn run_blocks(doc: &Path, blocks: &[Block], scratch: &Path, path: &str) -> Vec<String> {
    std::fs::create_dir_all(scratch).unwrap();
    for shared in ["configs", "results", "scripts"] {
        symlink(root().join(shared), scratch.join(shared)).unwrap();
    }
    let mut failures = Vec::new();
    for b in blocks.iter().filter(|b| b.mode == Mode::Run) {
        let t = std::time::Instant::now();
        let out = Command::new("bash")
            .arg("-c")
            .arg(format!("set -euo pipefail\n{}", b.text))
            .current_dir(scratch)
            .env("PATH", path)
            .env("RUST_BACKTRACE", "0")
            .env_remove("OBJNAV_DATA_DIR")
            .output()
            .unwrap();
        eprintln!(
            "{}:{}: ran in {:.1} s",
            doc.display(),
            b.line,
            t.elapsed().as_secs_f64()
        );
        if !out.status.success() {
            failures.push(format!(
                "{}:{}: the block failed ({}):\n{}\n--- stderr (end) ---\n{}",
                doc.display(),
                b.line,
                out.status,
                b.text,
                tail(&String::from_utf8_lossy(&out.stderr), 3000)
            ));
        }
    }
    failures
}

fn tail(s: &str, n: usize) -> &str {
    let k = s.len().saturating_sub(n);
    let k = (k..s.len()).find(|k| s.is_char_boundary(*k)).unwrap_or(0);
    &s[k..]
}

#[test]
fn every_command_in_the_readme_and_docs_runs_as_written() {
    let tmp = tempfile::tempdir().unwrap();
    let bin = shims(tmp.path());
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let mut failures = Vec::new();
    let (mut ran, mut checked) = (0, 0);
    for (n, path_of_doc) in documents().iter().enumerate() {
        let text = std::fs::read_to_string(path_of_doc).unwrap();
        let doc = path_of_doc.strip_prefix(root()).unwrap();
        let (blocks, spans) = parse(&text);
        ran += blocks.iter().filter(|b| b.mode == Mode::Run).count();
        failures.extend(run_blocks(
            doc,
            &blocks,
            &tmp.path().join(format!("doc{n}")),
            &path,
        ));
        let lines = blocks
            .iter()
            .filter(|b| b.mode == Mode::Check)
            .flat_map(|b| b.text.lines().enumerate().map(|(k, l)| (b.line + 1 + k, l)));
        let spans = spans
            .iter()
            .filter(|(_, s)| is_whole_command(s))
            .map(|(k, s)| (*k, s.as_str()));
        for (line, command) in lines.chain(spans) {
            if let Some(args) = objnav_args(command) {
                checked += 1;
                if let Some(e) = check(&args) {
                    failures.push(format!("{}:{line}: {e}", doc.display()));
                }
            }
        }
    }
    assert!(
        ran >= 5 && checked >= 5,
        "the docs hold {ran} runnable blocks and {checked} checked commands: the scan is broken"
    );
    let mut report = String::new();
    for f in &failures {
        let _ = writeln!(report, "{f}\n");
    }
    assert!(failures.is_empty(), "{report}");
}

#[test]
fn the_scanner_reads_fences_tags_and_spans() {
    let md = "intro `objnav scenes --json` and `objnav eval RUN`\n\
              ```sh\nobjnav scenes\n```\n\
              ```sh no_run\nobjnav prepare   # slow\ncargo bench\n```\n\
              ```toml\n[a]\n```\n";
    let (blocks, spans) = parse(md);
    assert_eq!(blocks.len(), 2);
    assert_eq!((blocks[0].line, &blocks[0].mode), (2, &Mode::Run));
    assert_eq!(blocks[1].mode, Mode::Check);
    assert_eq!(spans.len(), 2);
    assert!(is_whole_command(&spans[0].1));
    assert!(!is_whole_command(&spans[1].1));
    assert!(!is_whole_command("objnav eval --policy random|oracle"));
    assert_eq!(
        objnav_args("objnav prepare   # slow"),
        Some(vec!["prepare".to_owned()])
    );
    assert_eq!(objnav_args("cargo bench"), None);
    assert_eq!(
        objnav_args("cargo run --release -p objnav -- train --eval"),
        Some(vec!["train".to_owned(), "--eval".to_owned()])
    );
    // A command that does not parse is reported with its error.
    assert!(check(&["train".to_owned(), "--model".to_owned(), "nope".to_owned()]).is_some());
    assert!(check(&["scenes".to_owned(), "--json".to_owned()]).is_none());
}
