//! Every command in README.md and docs/*.md runs as written.
//!
//! The documentation is Markdown; its commands are the fenced blocks whose
//! info string starts with `sh` (the whole block is a script) or `console`
//! (the lines starting with `$ `). Each page runs in a fresh temporary
//! folder holding a copy of the repository's `examples/`, its runnable
//! blocks in order, each with `bash -euo pipefail -c`, with the directory
//! of the built `beaconloc` first on PATH (so `beaconloc ...` is the binary
//! under test). A failing block stops its page (later blocks build on it)
//! and is reported with page, line, and the end of its stdout and stderr.
//!
//! A block that cannot run here says why in its info string:
//! ```` ```sh no-run (hardware: needs a BLE adapter) ````. For those, every
//! `beaconloc SUB` (or `cargo run ... -p beaconloc-cli -- SUB`) must still
//! name a subcommand: `beaconloc SUB --help` exits 0.
//!
//! Blocks that use `$DATASETS` need the public recordings (the test sets
//! DATASETS to `../shared/datasets` beside the checkout, or keeps the
//! caller's). Without them the rest of that page is skipped with a printed
//! reason, and under `CI=true` that is a failure.
//!
//! Why not trycmd: it compares each command's output with the page, and
//! these pages show no outputs (the numbers they quote come from long runs,
//! in tables); what must hold is that the commands run, in order, sharing
//! the files they write, and that needs a shell.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// One fenced block of a page.
#[derive(Debug, Clone)]
struct Block {
    /// 1-based line of the opening fence.
    line: usize,
    /// The info string after the backticks, trimmed.
    info: String,
    /// The lines between the fences.
    body: Vec<String>,
}

impl Block {
    /// The first word of the info string (`sh`, `console`, `text`, ...).
    fn lang(&self) -> &str {
        self.info.split_whitespace().next().unwrap_or("")
    }

    /// A shell block: `sh` or `console`.
    fn is_shell(&self) -> bool {
        matches!(self.lang(), "sh" | "console")
    }

    /// Marked as not runnable here.
    fn is_no_run(&self) -> bool {
        self.info.split_whitespace().nth(1) == Some("no-run")
    }

    /// The script to run: the whole body for `sh`, the `$ ` lines (and
    /// their `\` continuations) for `console`.
    fn script(&self) -> String {
        if self.lang() == "sh" {
            return self.body.join("\n") + "\n";
        }
        let mut out = String::new();
        let mut continuing = false;
        for l in &self.body {
            if let Some(cmd) = l.strip_prefix("$ ") {
                out.push_str(cmd);
                out.push('\n');
                continuing = cmd.trim_end().ends_with('\\');
            } else if continuing {
                out.push_str(l);
                out.push('\n');
                continuing = l.trim_end().ends_with('\\');
            }
        }
        out
    }

    /// Needs the public recordings.
    fn needs_datasets(&self) -> bool {
        let s = self.script();
        s.contains("$DATASETS") || s.contains("${DATASETS}")
    }
}

/// The fenced blocks of a Markdown text, in order.
fn blocks(text: &str) -> Vec<Block> {
    let mut out = Vec::new();
    let mut open: Option<Block> = None;
    for (i, line) in text.lines().enumerate() {
        let trimmed = line.trim_start();
        if let Some(rest) = trimmed.strip_prefix("```") {
            match open.take() {
                None => open = Some(Block { line: i + 1, info: rest.trim().to_string(), body: Vec::new() }),
                Some(b) => out.push(b),
            }
        } else if let Some(b) = open.as_mut() {
            b.body.push(line.to_string());
        }
    }
    assert!(open.is_none(), "a fenced block is never closed");
    out
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// README.md, then docs/*.md sorted by name.
fn pages() -> Vec<PathBuf> {
    let root = repo();
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root.join("docs"))
        .expect("read docs/")
        .map(|e| e.expect("docs/ entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    docs.sort();
    let mut all = vec![root.join("README.md")];
    all.extend(docs);
    all
}

fn read(page: &Path) -> String {
    std::fs::read_to_string(page).unwrap_or_else(|e| panic!("read {}: {e}", page.display()))
}

fn name(page: &Path) -> String {
    page.strip_prefix(repo()).unwrap_or(page).display().to_string()
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("create dir");
    for e in std::fs::read_dir(from).expect("read dir") {
        let e = e.expect("dir entry");
        let target = to.join(e.file_name());
        if e.file_type().expect("file type").is_dir() {
            copy_dir(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), &target).expect("copy file");
        }
    }
}

/// The public recordings, when present.
fn datasets() -> Option<PathBuf> {
    if let Some(d) = std::env::var_os("DATASETS") {
        return Some(PathBuf::from(d));
    }
    let d = repo().join("../shared/datasets");
    d.join("uji-ble-2018").is_dir().then(|| d.canonicalize().unwrap_or(d))
}

fn under_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v == "true")
}

fn bin_dir() -> PathBuf {
    Path::new(env!("CARGO_BIN_EXE_beaconloc")).parent().expect("binary's folder").to_path_buf()
}

fn tail(bytes: &[u8], lines: usize) -> String {
    let s = String::from_utf8_lossy(bytes);
    let all: Vec<&str> = s.lines().collect();
    all[all.len().saturating_sub(lines)..].join("\n")
}

fn bash(script: &str, dir: &Path) -> Output {
    let path = std::env::join_paths(
        std::iter::once(bin_dir()).chain(std::env::split_paths(&std::env::var_os("PATH").unwrap_or_default())),
    )
    .expect("PATH");
    let mut cmd = Command::new("bash");
    cmd.args(["-euo", "pipefail", "-c", script]).current_dir(dir).env("PATH", path);
    if let Some(d) = datasets() {
        cmd.env("DATASETS", d);
    }
    cmd.output().expect("run bash")
}

/// Runs one page's runnable blocks in a fresh folder; returns its failures.
fn run_page(page: &Path) -> Vec<String> {
    let text = read(page);
    let tmp = tempfile::tempdir().expect("temp dir");
    copy_dir(&repo().join("examples"), &tmp.path().join("examples"));
    let started = Instant::now();
    let mut ran = 0;
    for b in blocks(&text).iter().filter(|b| b.is_shell() && !b.is_no_run()) {
        if b.needs_datasets() && !datasets().is_some_and(|d| d.is_dir()) {
            let why = format!("{} line {}: needs the public recordings ($DATASETS, ../shared/datasets)", name(page), b.line);
            if under_ci() {
                return vec![format!("{why}, missing under CI=true")];
            }
            eprintln!("skipped: {why}; the rest of the page is skipped too");
            break;
        }
        let t = Instant::now();
        let out = bash(&b.script(), tmp.path());
        ran += 1;
        if !out.status.success() {
            return vec![format!(
                "{} line {} ({}) failed with {}:\n--- script\n{}--- stdout (end)\n{}\n--- stderr (end)\n{}",
                name(page),
                b.line,
                b.info,
                out.status,
                b.script(),
                tail(&out.stdout, 20),
                tail(&out.stderr, 40)
            )];
        }
        eprintln!("  {} line {}: {:.1} s", name(page), b.line, t.elapsed().as_secs_f64());
    }
    eprintln!("{}: {ran} blocks ran in {:.1} s", name(page), started.elapsed().as_secs_f64());
    Vec::new()
}

#[test]
fn every_runnable_command_in_the_docs_runs_as_written() {
    let pages = pages();
    let next = AtomicUsize::new(0);
    let failures = Mutex::new(Vec::new());
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get()).min(4);
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                let Some(page) = pages.get(i) else { break };
                let f = run_page(page);
                failures.lock().expect("lock").extend(f);
            });
        }
    });
    let failures = failures.into_inner().expect("lock");
    assert!(failures.is_empty(), "{} page(s) failed:\n\n{}", failures.len(), failures.join("\n\n"));
}

/// The subcommands a line of shell invokes: the word after `beaconloc`
/// (or after `--` in `cargo run ... -p beaconloc-cli -- SUB`).
fn subcommands(script: &str) -> Vec<String> {
    let mut subs = Vec::new();
    for line in script.lines() {
        let code = line.split(" #").next().unwrap_or("");
        for seg in code.split(['|', ';', '&', '(', ')']) {
            let words: Vec<&str> = seg.split_whitespace().collect();
            let Some(first) = words.first() else { continue };
            if *first == "beaconloc" || first.ends_with("/beaconloc") {
                if let Some(sub) = words.get(1).filter(|w| !w.starts_with('-')) {
                    subs.push(sub.to_string());
                }
            } else if *first == "cargo" && words.get(1) == Some(&"run") && words.contains(&"beaconloc-cli") {
                if let Some(i) = words.iter().position(|w| *w == "--") {
                    if let Some(sub) = words.get(i + 1) {
                        subs.push(sub.to_string());
                    }
                }
            }
        }
    }
    subs
}

/// Subcommands behind a cargo feature the default build leaves out.
const FEATURE_GATED: &[(&str, &str)] = &[("ros", "ros")];

#[test]
fn no_run_blocks_say_why_and_name_real_subcommands() {
    let mut problems = Vec::new();
    let mut checked = std::collections::BTreeSet::new();
    for page in pages() {
        for b in blocks(&read(&page)).iter().filter(|b| b.is_shell() && b.is_no_run()) {
            let reason = b.info.split_once("no-run").map(|(_, r)| r.trim()).unwrap_or("");
            if !(reason.starts_with('(') && reason.ends_with(')') && reason.len() > 2) {
                problems.push(format!("{} line {}: `no-run` without a reason in parentheses", name(&page), b.line));
            }
            for sub in subcommands(&b.script()) {
                checked.insert(sub.clone());
                if let Some((_, feature)) = FEATURE_GATED.iter().find(|(s, _)| *s == sub) {
                    if !cfg!(feature = "ros") {
                        eprintln!("{} line {}: `{sub}` needs the `{feature}` feature, not in this build", name(&page), b.line);
                        continue;
                    }
                }
                let out = Command::new(env!("CARGO_BIN_EXE_beaconloc")).args([sub.as_str(), "--help"]).output().expect("run beaconloc");
                if !out.status.success() {
                    problems.push(format!("{} line {}: `beaconloc {sub} --help` failed: {}", name(&page), b.line, tail(&out.stderr, 5)));
                }
            }
        }
    }
    assert!(!checked.is_empty(), "no `beaconloc SUB` found in any no-run block");
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn docs_use_one_way_to_invoke_and_never_point_at_shared() {
    let mut problems = Vec::new();
    for page in pages() {
        let text = read(&page);
        let is_readme = page.ends_with("README.md");
        if text.contains("../shared") {
            problems.push(format!("{}: points at ../shared", name(&page)));
        }
        for (k, b) in blocks(&text).iter().enumerate().filter(|(_, b)| b.is_shell()) {
            let first_block_of_readme = is_readme && k == 0;
            let s = b.script();
            if !first_block_of_readme && (s.contains("cargo run") || s.contains("target/release/beaconloc")) {
                problems.push(format!("{} line {}: invoke the binary as `beaconloc ...`", name(&page), b.line));
            }
            if !b.is_no_run() {
                // Only the lines that invoke the binary: a heredoc may hold YAML.
                for l in s.lines().filter(|l| !subcommands(l).is_empty()) {
                    let code = l.split(" #").next().unwrap_or("");
                    if code.contains(" [") || code.contains("SCENARIO") || has_choice_template(code) {
                        problems.push(format!("{} line {}: a template in a runnable block: `{}`", name(&page), b.line, l.trim()));
                    }
                }
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn relative_links_point_at_files_that_exist() {
    let mut problems = Vec::new();
    for page in pages().into_iter().chain([repo().join("examples/README.md")]) {
        let text = read(&page);
        for (_, rest) in text.match_indices("](").map(|(i, _)| ((), &text[i + 2..])) {
            let Some(end) = rest.find(')') else { continue };
            let target = &rest[..end];
            if target.starts_with("http") || target.starts_with('#') || target.is_empty() {
                continue;
            }
            let file = target.split('#').next().unwrap_or(target);
            let dir = page.parent().expect("page folder");
            if !dir.join(file).exists() {
                problems.push(format!("{}: link to {target}, which does not exist", name(&page)));
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// `a|b` with no spaces around the bar: a choice template, not a pipe.
fn has_choice_template(code: &str) -> bool {
    let c: Vec<char> = code.chars().collect();
    c.windows(3).any(|w| w[1] == '|' && w[0].is_alphanumeric() && (w[2].is_alphanumeric() || w[2] == '-'))
}

#[test]
fn the_block_reader_reads_sh_and_console_blocks() {
    let md = "text\n```sh\nbeaconloc demo\n```\n\n```console no-run (needs X)\n$ beaconloc scan \\\n  --duration 1\nout\n```\n```text\nbeaconloc nope\n```\n";
    let b = blocks(md);
    assert_eq!(b.len(), 3);
    assert_eq!((b[0].line, b[0].lang(), b[0].is_no_run()), (2, "sh", false));
    assert_eq!(b[0].script(), "beaconloc demo\n");
    assert!(b[1].is_no_run() && b[1].is_shell());
    assert_eq!(b[1].script(), "beaconloc scan \\\n  --duration 1\n");
    assert!(!b[2].is_shell());
    assert!(has_choice_template("beaconloc locate x --method pf|trilat"));
    assert!(!has_choice_template("beaconloc locate x || code=$?; beaconloc demo | head"));
    assert_eq!(subcommands("mkdir -p out && beaconloc locate x --out y # c\ncargo run --release -p beaconloc-cli -- demo"), ["locate", "demo"]);
}
